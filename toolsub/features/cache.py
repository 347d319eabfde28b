"""ESF descriptors cached on disk by the content of the cloud file.

>>> rows = cached_esf(paths, EsfStep(seed=0), cache_dir, progress=True)   # (n, 640)

A cloud's descriptor is stored as ``<cache>/<sha256 of the file>-<seed>-<draws>.npy``; the
same file (wherever it lies, under whatever name) is never described twice. The cache lives
in ``$TOOLSUB_CACHE`` or ``~/.cache/toolsub``; deleting it only costs time.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from toolsub.features.steps import EsfStep
from toolsub.io.files import sha256_file, write_atomically
from toolsub.progress import progress_bar


def default_cache() -> Path:
    if os.environ.get("TOOLSUB_CACHE"):
        return Path(os.environ["TOOLSUB_CACHE"]) / "esf"
    return Path.home() / ".cache" / "toolsub" / "esf"


def cached_esf(paths, step: EsfStep, cache: Path | None = None, progress: bool = False
               ) -> np.ndarray:
    """ESF (``step``) of each PLY file, computing only those not in the cache."""
    from toolsub.io.ply import read_points

    cache = default_cache() if cache is None else Path(cache)
    rows = []
    bar = progress_bar(len(paths), show=progress, unit="cloud", desc="ESF")
    for path in paths:
        key = cache / f"{sha256_file(path)}-{step.seed}-{step.draws}.npy"
        row = _read(key)
        if row is None:
            row = step([read_points(path)], names=[str(path)]).values[0]
            buffer = io.BytesIO()
            np.save(buffer, row, allow_pickle=False)
            try:
                write_atomically(key, buffer.getvalue())
            except OSError:  # a read-only cache only costs time
                pass
        rows.append(row)
        bar.update(1)
    bar.close()
    return np.vstack(rows) if rows else np.empty((0, 640))


def _read(path: Path) -> np.ndarray | None:
    try:
        row = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError):
        return None
    return row if row.shape == (640,) and np.isfinite(row).all() else None
