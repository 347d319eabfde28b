"""ESF descriptors cached on disk by the content of the cloud file.

>>> rows = cached_esf(paths, EsfStep(seed=0), cache_dir, progress=True)   # (n, 640)

A cloud's descriptor is stored as ``<cache>/<sha256 of the file>-<seed>-<draws>.npy``; the
same file (wherever it lies, under whatever name) is never described twice. The cache lives
in ``$TOOLSUB_CACHE`` or ``~/.cache/toolsub``; deleting it only costs time.
"""

from __future__ import annotations

import io
import os
import stat
from pathlib import Path

import numpy as np

from toolsub.features.steps import EsfStep
from toolsub.io.files import sha256_file, write_atomically
from toolsub.progress import progress_bar


def default_cache() -> Path:
    if os.environ.get("TOOLSUB_CACHE"):
        return Path(os.environ["TOOLSUB_CACHE"]) / "esf"
    return Path.home() / ".cache" / "toolsub" / "esf"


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
            buffer = io.BytesIO()
            np.save(buffer, row, allow_pickle=False)
            try:
                write_atomically(keys[i], buffer.getvalue())
            except OSError:  # a read-only cache only costs time
                pass
        bar.update(len(chunk))
    bar.close()
    return np.vstack(rows) if rows else np.empty((0, 640))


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


def _read(path: Path) -> np.ndarray | None:
    try:
        row = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError):
        return None
    return row if row.shape == (640,) and np.isfinite(row).all() else None
