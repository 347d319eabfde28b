"""The project's own file format for arrays: one ``.npz`` with a JSON metadata entry, no pickle.

>>> save_npz("model.npz", {"kernel_0": w, "bias_0": b}, {"modality": "shape"})
>>> arrays, meta = load_npz("model.npz")

Files are written atomically (a temporary file in the same folder, then a rename), so a reader
never sees half a file, and read with ``allow_pickle=False``.
"""

from __future__ import annotations

import io
import json
import os
import stat
import zipfile

import numpy as np

from toolsub.errors import DataFormatError
from toolsub.io.files import atomic_writer
from toolsub.io.jsonfile import loads_bounded
from toolsub.io.limits import NPZ_MAX_MEMBER_BYTES, NPZ_MAX_MEMBERS, NPZ_MAX_TOTAL_BYTES

_META_KEY = "__meta__"


def npz_bytes(arrays: dict[str, np.ndarray], compress: bool = True) -> bytes:
    """``arrays`` as the bytes of a .npz file (members ``<key>.npy``; no pickle), any key a
    file name can be (``np.savez`` takes ``file`` for its own argument), and the same bytes
    for the same arrays (every member dated 1980-01-01)."""
    buffer = io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(buffer, "w", method, allowZip64=True) as archive:
        for key, value in arrays.items():
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = method
            with archive.open(info, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)
    return buffer.getvalue()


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


def load_npz(path: str | os.PathLike, max_member_bytes: int = NPZ_MAX_MEMBER_BYTES
             ) -> tuple[dict[str, np.ndarray], dict]:
    """Read a file written by :func:`save_npz`: ``(arrays, meta)``. Never unpickles; refuses,
    before inflating anything, a file of more than ``NPZ_MAX_MEMBERS`` members, a member that
    would inflate beyond ``max_member_bytes``, members that together would inflate beyond
    ``NPZ_MAX_TOTAL_BYTES``, and an array whose header announces more data than its member
    holds. The metadata is read as bounded JSON (:mod:`toolsub.io.jsonfile`)."""
    path = os.fspath(path)
    try:
        info = os.stat(path)
        if stat.S_ISDIR(info.st_mode):
            raise DataFormatError(path, "is a folder, not a .npz file")
        if not stat.S_ISREG(info.st_mode):
            raise DataFormatError(path, "not a regular file (a device, pipe or socket)")
        with open(path, "rb") as fh, zipfile.ZipFile(fh) as archive:
            members = archive.infolist()
            if len(members) > NPZ_MAX_MEMBERS:
                raise DataFormatError(path, f"{len(members):,} members: more than the "
                                            f"{NPZ_MAX_MEMBERS:,} a toolsub .npz may have")
            total = 0
            for member in members:
                if member.file_size > max_member_bytes:
                    raise DataFormatError(path, f"member {member.filename[:60]!r} would take "
                                                f"{member.file_size:,} bytes once inflated "
                                                f"(at most {max_member_bytes:,}): refused")
                total += member.file_size
            if total > NPZ_MAX_TOTAL_BYTES:
                raise DataFormatError(path, f"its members would take {total:,} bytes once "
                                            f"inflated, more than the {NPZ_MAX_TOTAL_BYTES:,} "
                                            f"a toolsub .npz may: refused")
            for member in members:
                _check_array_header(archive, member, path)
            fh.seek(0)
            with np.load(fh, allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
    except FileNotFoundError:
        raise DataFormatError(path, "no such file") from None
    except IsADirectoryError:
        raise DataFormatError(path, "is a folder, not a .npz file") from None
    except DataFormatError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError, MemoryError,
            NotImplementedError, RuntimeError, OverflowError) as exc:
        raise DataFormatError(path, f"not a readable .npz file ({str(exc)[:200]})") from None
    if _META_KEY not in arrays:
        raise DataFormatError(path, "no metadata entry: not written by toolsub")
    meta_array = arrays.pop(_META_KEY)
    if meta_array.dtype.kind != "U" or meta_array.ndim != 0:
        raise DataFormatError(path, "corrupt metadata (not one JSON text)")
    try:
        meta = loads_bounded(str(meta_array), path)
    except DataFormatError as exc:
        raise DataFormatError(path, f"corrupt metadata ({exc.problem})") from None
    if not isinstance(meta, dict):
        raise DataFormatError(path, "corrupt metadata (not a JSON object)")
    return arrays, meta


def _check_array_header(archive: zipfile.ZipFile, member: zipfile.ZipInfo, path: str) -> None:
    """Refuse a ``.npy`` member whose header announces more bytes than the member holds
    (numpy would allocate the announced size before reading)."""
    if not member.filename.endswith(".npy"):
        return
    with archive.open(member) as fh:
        try:
            version = np.lib.format.read_magic(fh)
            shape, _, dtype = (np.lib.format.read_array_header_1_0(fh) if version == (1, 0)
                               else np.lib.format.read_array_header_2_0(fh))
        except (ValueError, SyntaxError, TypeError) as exc:
            raise DataFormatError(path, f"member {member.filename[:60]!r} is not a numpy "
                                        f"array ({str(exc)[:120]})") from None
        announced = int(np.prod(shape, dtype=object)) * dtype.itemsize
        if dtype.hasobject:
            raise DataFormatError(path, f"member {member.filename[:60]!r} holds Python "
                                        f"objects (it would need pickle): refused")
        if announced > member.file_size - fh.tell():
            raise DataFormatError(path, f"member {member.filename[:60]!r} announces "
                                        f"{announced:,} bytes of data but holds "
                                        f"{max(member.file_size - fh.tell(), 0):,}")
