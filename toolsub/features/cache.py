"""Feature rows cached on disk by the content of the cloud file.

>>> rows = cached_esf(paths, EsfStep(seed=0), cache_dir, progress=True)   # (n, 640)
>>> blocks = cached_cloud_rows(paths, DescriptorStep(...))                 # [(1, width), ...]
>>> blocks = cached_cloud_rows(paths, step, clouds_of=views, settings=asdict(view_settings))

A cloud's ESF is stored as ``<cache>/esf/<sha256 of the file>-<seed>-<draws>.npy``; the
same file (wherever it lies, under whatever name) is never described twice. The rows of any
other step (:func:`cached_cloud_rows`: descriptor blocks, of a cloud alone or of the cloud and
its simulated views) are stored as ``<cache>/rows/<sha256 of the file>-<what>.npy``, ``what``
a digest of the step, the settings the caller names, the file's name where the rows depend on
it (views are seeded by it) and the code of :mod:`toolsub.features` (so a change of a
descriptor's code never serves rows it did not make). The cache lives in ``$TOOLSUB_CACHE``
or ``~/.cache/toolsub``; deleting it only costs time.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import stat
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

import numpy as np

from toolsub.features.steps import EsfStep
from toolsub.io.files import sha256_file, write_atomically
from toolsub.progress import progress_bar


def cache_root() -> Path:
    """Where toolsub caches features: ``$TOOLSUB_CACHE``, else ``~/.cache/toolsub``."""
    if os.environ.get("TOOLSUB_CACHE"):
        return Path(os.environ["TOOLSUB_CACHE"])
    return Path.home() / ".cache" / "toolsub"


def default_cache() -> Path:
    """The folder of the cached ESF rows (:func:`cached_esf`)."""
    return cache_root() / "esf"


def rows_cache() -> Path:
    """The folder of the other cached rows (:func:`cached_cloud_rows`)."""
    return cache_root() / "rows"


#: Clouds described together (on ``n_jobs`` threads) between two cache writes.
CHUNK = 16


def cached_esf(paths, step: EsfStep, cache: Path | None = None, progress: bool = False,
               n_jobs: int = -1) -> np.ndarray:
    """ESF (``step``) of each PLY file, computing only those not in the cache, a chunk of
    clouds at a time on ``n_jobs`` threads (-1: every core; the ESF is thread-safe)."""
    from toolsub.io.ply import read_points

    cache = default_cache() if cache is None else Path(cache)
    paths = list(paths)
    keys = [cache / f"{_content_key(path)}-{step.seed}-{step.draws}.npy" for path in paths]
    rows = [_read(key) for key in keys]
    missing = [i for i, row in enumerate(rows) if row is None]
    bar = progress_bar(len(paths), show=progress, unit="cloud", desc="ESF")
    bar.update(len(paths) - len(missing))
    for start in range(0, len(missing), CHUNK):
        chunk = missing[start:start + CHUNK]
        computed = step([read_points(paths[i]) for i in chunk],
                        names=[str(paths[i]) for i in chunk], n_jobs=n_jobs).values
        for i, row in zip(chunk, computed):
            rows[i] = row
            _write(keys[i], row)
        bar.update(len(chunk))
    bar.close()
    return np.vstack(rows) if rows else np.empty((0, 640))


def cached_cloud_rows(paths, step, clouds_of: Callable | None = None,
                      settings: dict | None = None, cache: Path | None = None,
                      progress: bool = False, n_jobs: int = -1) -> list[np.ndarray]:
    """``step``'s rows (any shape step: a ``to_meta()``, a ``width()``, called on clouds) of
    each PLY file, one ``(k, width)`` block per file, computing only the blocks not in the
    cache (chunks of :data:`CHUNK` clouds, on ``n_jobs`` threads; the step gives the same
    rows on any number).

    ``clouds_of(points, path)``: the clouds a file's rows are computed from, in row order
    (default: the cloud alone, one row); with it the file's name is part of the key (views
    are seeded by it), and ``settings`` (JSON-safe) must name whatever else decides the
    clouds it makes (the view settings)."""
    from toolsub.io.ply import read_points

    cache = rows_cache() if cache is None else Path(cache)
    paths = list(paths)
    what = {"step": step.to_meta(), "settings": settings, "views": clouds_of is not None,
            "code": code_digest("features")}
    keys = [cache / f"{_content_key(path)}-{_digest(what, Path(path).name if clouds_of else '')}"
                    f".npy" for path in paths]
    blocks = [_read_block(key, step.width()) for key in keys]
    missing = [i for i, block in enumerate(blocks) if block is None]
    bar = progress_bar(len(paths), show=progress, unit="cloud", desc="features")
    bar.update(len(paths) - len(missing))
    for start in range(0, len(missing), CHUNK):
        chunk = missing[start:start + CHUNK]
        clouds, names, counts = [], [], []
        for i in chunk:
            made = [read_points(paths[i])]
            if clouds_of is not None:
                made = list(clouds_of(made[0], paths[i]))
            clouds += made
            names += [str(paths[i])] * len(made)
            counts.append(len(made))
        rows = step(clouds, names=names, n_jobs=n_jobs).values
        for i, block in zip(chunk, np.split(rows, np.cumsum(counts)[:-1])):
            blocks[i] = block
            _write(keys[i], block)
        bar.update(len(chunk))
    bar.close()
    return blocks


@lru_cache(maxsize=8)
def code_digest(*packages: str) -> str:
    """A digest of the code that computes what a cache holds: every module of the named
    subpackages of toolsub (``"features"``, ``"models"``) and the native ESF module."""
    import importlib.util

    digest = hashlib.sha256()
    root = Path(__file__).resolve().parent.parent
    files = [path for package in packages for path in sorted((root / package).glob("*.py"))]
    spec = importlib.util.find_spec("toolsub._esf")
    if spec is not None and spec.origin:
        files.append(Path(spec.origin))
    for path in files:
        digest.update(f"{path.parent.name}/{path.name}\n".encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _digest(what: dict, name: str) -> str:
    """16 hex digits naming what computed a block (and the file name, where it counts)."""
    text = json.dumps({**what, "name": name}, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _write(path: Path, array: np.ndarray) -> None:
    """Store one row or block; a cache that cannot be written only costs time."""
    buffer = io.BytesIO()
    np.save(buffer, array, allow_pickle=False)
    try:
        write_atomically(path, buffer.getvalue())
    except OSError:
        pass


def _content_key(path) -> str:
    """The SHA-256 of a cloud file; a path that is not a readable regular file (a FIFO would
    block the hash forever, a device never end) is a DataFormatError, looked at first."""
    from toolsub.errors import DataFormatError

    try:
        info = os.stat(path)
    except OSError as exc:
        raise DataFormatError(path, f"cannot read the file ({exc.strerror or exc})") from None
    if not stat.S_ISREG(info.st_mode):
        raise DataFormatError(path, "is a folder, not a PLY file" if stat.S_ISDIR(info.st_mode)
                              else "not a regular file (a device, pipe or socket)")
    try:
        return sha256_file(path)
    except OSError as exc:
        raise DataFormatError(path, f"cannot read the file ({exc.strerror or exc})") from None


def _read_block(path: Path, width: int) -> np.ndarray | None:
    """A cached ``(k, width)`` block of finite rows (k >= 1), or None."""
    try:
        block = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError):
        return None
    ok = block.ndim == 2 and block.shape[0] >= 1 and block.shape[1] == width and \
        block.dtype == np.float64 and np.isfinite(block).all()
    return block if ok else None


def _read(path: Path) -> np.ndarray | None:
    try:
        row = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError):
        return None
    return row if row.shape == (640,) and np.isfinite(row).all() else None
