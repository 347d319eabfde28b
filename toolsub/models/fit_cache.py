"""Fitted scorers cached on disk by what they were fitted on.

>>> scorer = cached_fit(DualScorer(MATERIAL_DUAL, schedule="fast"), X, y, groups)

A fit that takes a minute of one core is done once: ``toolsub train``'s material network (the
same readings and materials give the same network, whatever the clouds) is read back by every
later training on them. The fitted scorer is saved as a scorer file (:meth:`Scorer.save`: no
pickle, read back by the restricted reader) named by a digest of its class and parameters, the
rows (their kind and values), the labels and the groups, and the code of
:mod:`toolsub.models` and :mod:`toolsub.features` (a change of either never serves a fit it did
not make): ``<cache>/fits/<digest>.npz``. Read back, it is the scorer the fit made, weights and
training record bit for bit. The cache lives beside the features' (``$TOOLSUB_CACHE`` or
``~/.cache/toolsub``); a file that cannot be read, or a cache that cannot be written, only
costs the fit.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from toolsub.errors import ToolsubError
from toolsub.features.cache import cache_root, code_digest


def fits_cache() -> Path:
    """The folder of the cached fits."""
    return cache_root() / "fits"


def cached_fit(scorer, X, y, groups=None, cache: Path | None = None):
    """``scorer`` fitted on ``X`` (a ``Features`` matrix or an array), ``y`` and ``groups``,
    or the scorer an earlier identical fit saved (a new object; ``scorer`` is then left
    unfitted)."""
    path = (fits_cache() if cache is None else Path(cache)) / f"{fit_key(scorer, X, y, groups)}.npz"
    try:
        return type(scorer).load(path)
    except (OSError, ToolsubError):
        pass
    scorer.fit(X, y, groups=groups)
    try:
        scorer.save(path)
    except (OSError, ToolsubError):
        pass
    return scorer


def fit_key(scorer, X, y, groups=None) -> str:
    """32 hex digits naming a fit: the scorer's class and parameters, the data, the code."""
    digest = hashlib.sha256()
    facts = {"class": f"{type(scorer).__module__}.{type(scorer).__qualname__}",
             "params": scorer._params_meta(), "kind": getattr(X, "kind", None),
             "code": code_digest("features", "models")}
    digest.update(json.dumps(facts, sort_keys=True, default=str).encode())
    for array in (getattr(X, "values", X), y):
        array = np.ascontiguousarray(array)
        digest.update(f"{array.dtype.str}{array.shape}".encode())
        digest.update(array.tobytes())
    digest.update(json.dumps(None if groups is None else [str(g) for g in groups]).encode())
    return digest.hexdigest()[:32]
