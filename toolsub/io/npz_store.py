"""The project's own file format for arrays: one ``.npz`` with a JSON metadata entry, no pickle.

>>> save_npz("model.npz", {"kernel_0": w, "bias_0": b}, {"modality": "shape"})
>>> arrays, meta = load_npz("model.npz")

Files are written atomically (a temporary file in the same folder, then a rename), so a reader
never sees half a file, and read with ``allow_pickle=False``.
"""

from __future__ import annotations

import json
import os
import zipfile

import numpy as np

from toolsub.errors import DataFormatError
from toolsub.io.files import atomic_writer

_META_KEY = "__meta__"


def save_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray], meta: dict) -> None:
    """Write ``arrays`` and the JSON-serialisable ``meta`` to ``path`` atomically."""
    path = os.fspath(path)
    if _META_KEY in arrays:
        raise ValueError(f"{_META_KEY!r} is reserved for the metadata")
    payload = {k: np.asarray(v) for k, v in arrays.items()}
    for key, value in payload.items():
        if value.dtype.hasobject:
            raise ValueError(f"array {key!r} has object dtype: it would need pickle")
    payload[_META_KEY] = np.array(json.dumps(meta, sort_keys=True))
    with atomic_writer(path) as fh:
        np.savez(fh, **payload)


#: A toolsub .npz (a scorer, a converted model) holds a few MB; a member announcing more than
#: this once decompressed is refused before it is inflated.
MAX_MEMBER_BYTES = 256 << 20


def load_npz(path: str | os.PathLike, max_member_bytes: int = MAX_MEMBER_BYTES
             ) -> tuple[dict[str, np.ndarray], dict]:
    """Read a file written by :func:`save_npz`: ``(arrays, meta)``. Never unpickles; refuses
    members that would inflate beyond ``max_member_bytes``."""
    path = os.fspath(path)
    try:
        with zipfile.ZipFile(path) as archive:
            for info in archive.infolist():
                if info.file_size > max_member_bytes:
                    raise DataFormatError(path, f"member {info.filename!r} would take "
                                                f"{info.file_size:,} bytes once inflated: refused")
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except FileNotFoundError:
        raise DataFormatError(path, "no such file") from None
    except IsADirectoryError:
        raise DataFormatError(path, "is a folder, not a .npz file") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError, MemoryError,
            NotImplementedError, RuntimeError) as exc:
        raise DataFormatError(path, f"not a readable .npz file ({exc})") from None
    if _META_KEY not in arrays:
        raise DataFormatError(path, "no metadata entry: not written by toolsub")
    try:
        meta = json.loads(str(arrays.pop(_META_KEY)))
    except ValueError as exc:
        raise DataFormatError(path, f"corrupt metadata ({exc})") from None
    if not isinstance(meta, dict):
        raise DataFormatError(path, "corrupt metadata (not a JSON object)")
    return arrays, meta
