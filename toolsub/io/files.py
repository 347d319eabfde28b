"""Writing files so that no reader ever sees half of one, and checksumming them.

>>> output = check_output("out.csv", inputs=files)   # before any work: can it be written?
>>> with atomic_writer(output) as fh:        # a temporary file beside the target ...
...     fh.write(b"...")                       # ... renamed over it only when the block ends
>>> write_atomically("out.bin", data)
>>> with staged_files("results/exp1", last=["run.json"]) as tables:
...     write_frame(scores, tables / "scores.csv")   # moved into results/exp1 at the end
>>> sha256_file("out.bin")
>>> ply_files(["clouds/", "one.ply"])         # files and the *.ply of folders, checked
"""

from __future__ import annotations

import errno
import functools
import hashlib
import os
import stat
import tempfile
from collections.abc import Iterable
from contextlib import contextmanager
from pathlib import Path


#: What a write that runs out of room or rights fails with (a full disk, a file-size limit, a
#: quota, a read-only or failing file system).
_WRITE_ERRNOS = {errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EROFS, errno.EIO,
                 errno.EACCES, errno.EPERM}


def write_failure(path: str | os.PathLike, exc: OSError):
    """The one-line ToolsubError of an output that could not be written (nothing of it was
    left: the callers remove what they had begun)."""
    from toolsub.errors import ToolsubError

    return ToolsubError(f"{printable_path(path)}: cannot be written ({exc.strerror or exc}); "
                        f"nothing was written there: free some space or choose another place")


@contextmanager
def atomic_writer(path: str | os.PathLike):
    """A binary file handle whose content replaces ``path`` when the block ends without an
    error; on an error the temporary file is removed and ``path`` is untouched (a full disk
    is a ToolsubError naming ``path``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # The temporary name stays short: a target name near the file system's limit still works.
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name[:32]}.", suffix=".part")
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
        os.chmod(tmp, 0o644)  # mkstemp makes files private; these are ordinary data files
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.errno in _WRITE_ERRNOS:
            raise write_failure(path, exc) from None
        raise


@contextmanager
def _sibling_folder(target: Path):
    """A fresh temporary folder beside ``target``, removed with everything in it when the
    block ends in an error (a full disk: a ToolsubError naming ``target``)."""
    import shutil

    parent = target.parent if str(target.parent) else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{target.name[:32]}.", suffix=".part"))
    try:
        yield tmp
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError) and exc.errno in _WRITE_ERRNOS:
            raise write_failure(target, exc) from None
        raise


@contextmanager
def atomic_folder(target: str | os.PathLike):
    """A fresh temporary folder beside ``target`` to write a whole folder into, moved into
    place as ``target`` when the block ends without an error (``target`` must not exist, or
    be an empty folder); on an error it is removed with everything in it, so ``target`` is
    never left half-written (a full disk is a ToolsubError naming ``target``)."""
    target = Path(target)
    with _sibling_folder(target) as tmp:
        yield tmp
        os.chmod(tmp, 0o755)   # mkdtemp makes folders private; this is an ordinary folder
        if target.is_dir():
            target.rmdir()     # empty (checked by the caller): the new folder takes its place
        os.replace(tmp, target)


@contextmanager
def staged_files(target: str | os.PathLike, last: Iterable[str] = ()):
    """A fresh temporary folder beside the folder ``target``, for the files a run writes into
    ``target`` beside what stays there (its caches of cells and models). When the block ends
    without an error, every file written into it is moved into ``target``, those named in
    ``last`` (a run's record) after the others; on an error the temporary folder is removed
    with everything in it, so that a run that fails midway (a full disk: a ToolsubError naming
    ``target``) leaves ``target``'s files as they were."""
    target = Path(target)
    with _sibling_folder(target) as tmp:
        yield tmp
        target.mkdir(exist_ok=True)
        for path in sorted(tmp.iterdir(), key=lambda p: (p.name in set(last), p.name)):
            if not path.is_file():
                raise ValueError(f"{path}: only files are staged, not folders")
            os.replace(path, target / path.name)
        tmp.rmdir()


def check_output(path: str | os.PathLike, inputs: Iterable[str | os.PathLike] = ()) -> Path:
    """``path`` as a file that can be written, or a ToolsubError saying why not: checked
    before any work whose result would go there. The folder must exist and take a new file
    (tried, not guessed), the name must fit the file system, an existing target must be a
    regular file, and it must not be one of ``inputs`` (also through links). A symbolic link
    is followed: its target is written, the link stays."""
    from toolsub.errors import ToolsubError

    text = os.fspath(path)
    if not str(text).strip():
        raise ToolsubError("the output file name is empty; give a file name with -o")
    path = Path(text)
    shown = printable_path(path)
    if path.is_dir():
        raise ToolsubError(f"{shown}: is a folder; give a file name")
    if path.is_symlink():
        path = Path(os.path.realpath(path))
    parent = path.parent if str(path.parent) else Path(".")
    try:
        name_max = os.pathconf(parent if parent.is_dir() else ".", "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    if len(os.fsencode(path.name)) > name_max:
        raise ToolsubError(f"{shown}: the file name is {len(os.fsencode(path.name))} bytes "
                           f"long, more than the {name_max} this file system allows; give a "
                           f"shorter name")
    if not parent.is_dir():
        raise ToolsubError(f"{shown}: the folder {printable_path(parent)} does not exist")
    try:
        info = os.stat(path)
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise ToolsubError(f"{shown}: cannot be written ({exc.strerror or exc})") from None
    if info is not None and not stat.S_ISREG(info.st_mode):
        raise ToolsubError(f"{shown}: exists and is not a regular file (a device, pipe or "
                           f"socket); give a file name")
    if info is not None:
        for item in inputs:
            try:
                same = os.path.samefile(item, path)
            except OSError:
                same = False
            if same:
                raise ToolsubError(f"{shown}: is also an input ({printable_path(item)}); "
                                   f"writing it would overwrite that input: give another "
                                   f"output name")
    try:
        fd, probe = tempfile.mkstemp(dir=parent, prefix=".toolsub-probe-", suffix=".part")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ToolsubError(f"{shown}: the folder {printable_path(parent)} does not take new "
                           f"files ({exc.strerror or exc}); choose another folder") from None
    return path


def inside(folder: str | os.PathLike, name: str) -> Path:
    """``folder / name`` where ``name`` is one file name (no folder part, not ``.`` or ``..``),
    or a ToolsubError: a name made of a data set's names never writes outside ``folder``."""
    from toolsub.errors import ToolsubError

    if not name or name in (".", "..") or "/" in name or "\\" in name or "\0" in name:
        raise ToolsubError(f"{printable_path(name)}: not a file name (it would be written "
                           f"outside {printable_path(folder)}); rename what it is made of")
    return Path(folder) / name


def printable_path(path: str | os.PathLike) -> str:
    """A path as text that is safe to print (see :func:`toolsub.io.text.printable`)."""
    from toolsub.io.text import printable

    return printable(os.fspath(path) if not isinstance(path, bytes) else os.fsdecode(path))


def ply_files(inputs: Iterable[str | os.PathLike]) -> list[Path]:
    """Expand files and folders (their ``*.ply``, sorted) into a list of files; a folder that
    cannot be read, holds no .ply file, or an input that does not exist is a ToolsubError."""
    from toolsub.errors import ToolsubError

    files: list[Path] = []
    for item in map(Path, inputs):
        if item.is_dir():
            try:
                with os.scandir(item):
                    pass
            except OSError as exc:
                raise ToolsubError(f"{printable_path(item)}: cannot read the folder "
                                   f"({exc.strerror or exc}); check its permissions") from None
            found = sorted(item.glob("*.ply"))
            if not found:
                raise ToolsubError(f"{printable_path(item)}: no .ply files in this folder")
            files.extend(found)
        elif item.exists() or item.is_symlink():
            files.append(item)     # a dangling link is reported by the reader, with the rest
        else:
            raise ToolsubError(f"{printable_path(item)}: no such file or folder")
    return files


def write_atomically(path: str | os.PathLike, data: bytes) -> None:
    with atomic_writer(path) as fh:
        fh.write(data)


def file_version(path: str | os.PathLike) -> tuple[str, int, int, int, int]:
    """What tells one version of a file from another without reading it: its resolved path,
    inode, size, and modification and change times (a memo keyed by it follows a file that is
    rewritten, even to the same size within a second, or replaced by another)."""
    stat = os.stat(path)
    return (os.path.realpath(path), stat.st_ino, stat.st_size, stat.st_mtime_ns,
            stat.st_ctime_ns)


def file_digest(path: str | os.PathLike) -> str:
    """:func:`sha256_file` of ``path``, computed once per :func:`file_version` in this
    process: a study keys hundreds of cells by the content of the same few hundred clouds."""
    return _file_digest(file_version(path))


@functools.lru_cache(maxsize=8192)
def _file_digest(version: tuple) -> str:
    return sha256_file(version[0])


def sha256_file(path: str | os.PathLike) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(1 << 20):
            digest.update(chunk)
    return digest.hexdigest()
