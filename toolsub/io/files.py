"""Writing files so that no reader ever sees half of one, and checksumming them.

>>> with atomic_writer("out.csv") as fh:      # a temporary file beside the target ...
...     fh.write(b"...")                       # ... renamed over it only when the block ends
>>> write_atomically("out.bin", data)
>>> sha256_file("out.bin")
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_writer(path: str | os.PathLike):
    """A binary file handle whose content replaces ``path`` when the block ends without an
    error; on an error the temporary file is removed and ``path`` is untouched."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
        os.chmod(tmp, 0o644)  # mkstemp makes files private; these are ordinary data files
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def check_output(path: str | os.PathLike) -> Path:
    """``path`` as a file that can be written (its folder exists, it is not a folder), or a
    ToolsubError saying why not: checked before any work whose result would go there."""
    from toolsub.errors import ToolsubError

    text = os.fspath(path)
    if not text.strip():
        raise ToolsubError("the output file name is empty")
    path = Path(text)
    if path.is_dir():
        raise ToolsubError(f"{path}: is a folder; give a file name")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ToolsubError(f"{path}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ToolsubError(f"{path}: the folder {parent} is not writable")
    return path


def write_atomically(path: str | os.PathLike, data: bytes) -> None:
    with atomic_writer(path) as fh:
        fh.write(data)


def sha256_file(path: str | os.PathLike) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(1 << 20):
            digest.update(chunk)
    return digest.hexdigest()
