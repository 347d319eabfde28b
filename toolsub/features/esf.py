"""ESF shape descriptors (PCL's Ensemble of Shape Functions): 640 floats per point cloud.

>>> from toolsub.features.esf import esf, esf_many
>>> descriptor = esf(points)                    # (640,) float32; the same for the same seed
>>> table = esf_many(clouds, seed=0, n_jobs=2)  # (n, 640), one row per cloud, all cores

The descriptor is PCL 1.13's ``ESFEstimation`` (10 histograms of 64 bins over 20000 random
point triples in a 64^3 voxel grid), computed by the native module ``toolsub._esf``. Stock PCL
seeds the C library's ``rand()`` from the wall clock inside every call, so its output changes
from one second to the next and calls from several threads corrupt each other. Here the random
triples come from a copy of glibc's generator owned by each call: ``esf(points, seed=s)`` is
bit-identical to stock PCL after ``srand(s)``, in any process and thread. ``seed=None`` seeds
from the clock, as stock PCL does.

Bad clouds (empty, NaN, collinear, fewer than 3 distinct points, wrong shape) raise
:class:`~toolsub.errors.CloudError` before any native code runs
(:func:`~toolsub.features.clouds.validate_cloud`, importable from here). A cloud whose points
all lie on one line (which includes clouds of one or two distinct points) has no triangles,
and stock PCL would loop forever looking for one.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from toolsub.errors import CloudError
from toolsub.features.clouds import validate_cloud
from toolsub.io.esf_csv import ESF_LENGTH
from toolsub.io.limits import MAX_SEED, check_seed

_stock_lock = threading.Lock()


def _native():
    try:
        from toolsub import _esf
    except ImportError as exc:  # pragma: no cover - only on a broken install
        raise ImportError("toolsub's native ESF module is not built: run `make setup` "
                          f"(pip install -e .) with libpcl-dev installed ({exc})") from None
    return _esf


def esf(points: np.ndarray, seed: int | None = 0, *, name: str | None = None) -> np.ndarray:
    """The ESF descriptor of an ``(N, 3)`` cloud, as ``(640,)`` float32 summing to 1.

    ``seed`` (0 to 2**32 - 1) picks the random point triples; ``None`` uses the current time in
    seconds, like stock PCL. As in glibc, seeds 0 and 1 give the same sequence. ``name`` (e.g.
    the file) is used in error messages.
    """
    cloud = validate_cloud(points, name)
    seed = _seed_or_clock(seed)
    out = np.empty(ESF_LENGTH, dtype=np.float32)
    try:
        _native().seeded_into(cloud, seed, out)
    except ValueError as exc:  # the native DegenerateCloud
        raise CloudError(f"{name or 'cloud'}: {exc}") from None
    return out


def stock_esf(points: np.ndarray) -> np.ndarray:
    """Stock PCL's ESF (libpcl_features, seeded from the clock): for comparisons and benchmarks.

    Calls are serialised, since stock PCL shares the C library's global random state. Unlike
    :func:`esf` it can loop forever on a nearly degenerate cloud that passes validation.
    """
    cloud = validate_cloud(points)
    out = np.empty(ESF_LENGTH, dtype=np.float32)
    with _stock_lock:
        _native().stock_into(cloud, out)
    return out


def esf_many(clouds: Iterable[np.ndarray], seed: int | None = 0, n_jobs: int = 1, *,
             names: Sequence[str] | None = None,
             on_done: Callable[[int], None] | None = None) -> np.ndarray:
    """ESF of every cloud, ``(n, 640)`` float32, computed on ``n_jobs`` threads (-1: all cores).

    Every cloud uses the same ``seed``, so a row does not depend on the order or the number of
    jobs. ``on_done(i)`` is called as each cloud finishes (for progress bars).
    """
    clouds = list(clouds)
    seed = _seed_or_clock(seed)
    labels = list(names) if names is not None else [f"cloud {i}" for i in range(len(clouds))]

    def one(i: int) -> np.ndarray:
        row = esf(clouds[i], seed, name=labels[i])
        if on_done is not None:
            on_done(i)
        return row

    jobs = resolve_jobs(n_jobs)
    if jobs == 1 or len(clouds) < 2:
        rows = [one(i) for i in range(len(clouds))]
    else:
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            rows = list(pool.map(one, range(len(clouds))))
    return np.stack(rows) if rows else np.empty((0, ESF_LENGTH), dtype=np.float32)


def resolve_jobs(n_jobs: int) -> int:
    """``n_jobs`` as a thread count: -1 (or 0) means every core."""
    if n_jobs is None or n_jobs <= 0:
        return os.cpu_count() or 1
    return int(n_jobs)


def _seed_or_clock(seed: int | None) -> int:
    """``seed``, checked, or the current time in seconds when it is None (as stock PCL)."""
    return int(time.time()) & MAX_SEED if seed is None else check_seed(seed)
