"""Text files looked at before they are read, text made safe to print, and the package's own
small tables.

>>> checked_size(path, TEXT_MAX_BYTES)  # a regular file of at most that size, or why not
>>> data = read_bytes(path)             # its content
>>> read_commented_csv(text)           # toolsub's own tables: '#' lines are comments
>>> printable(name)                    # control bytes and undecodable bytes escaped
>>> spreadsheet_safe("=1+2.ply")       # a CSV cell a spreadsheet shows as text

A path that is not a regular file (a folder, a device such as /dev/zero, a FIFO, a link to
nothing) is refused before it is opened for reading, so nothing blocks or reads without end;
files larger than the limit are refused by their size. Reading CSV files is
:mod:`toolsub.io.tables`'s.
"""

from __future__ import annotations

import csv
import io
import os
import stat

from toolsub.errors import DataFormatError
from toolsub.io.limits import CSV_MAX_CELL_CHARS, TEXT_MAX_BYTES

csv.field_size_limit(CSV_MAX_CELL_CHARS)


def checked_size(path: str, max_bytes: int, kind: str = "file", holder: str = "a table"
                 ) -> int:
    """The size of the regular file ``path``, or a DataFormatError saying why it is not one
    that may be read (``kind``: what it should be; ``holder``: what the size limit is of)."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        if os.path.islink(path):
            raise DataFormatError(path, f"a link to nothing (to {printable(os.readlink(path))})"
                                        f": link it to the file, or put the file here") \
                from None
        raise DataFormatError(path, "no such file") from None
    except OSError as exc:
        raise DataFormatError(path, f"cannot read the file ({exc.strerror or exc})") from None
    if stat.S_ISDIR(info.st_mode):
        raise DataFormatError(path, f"is a folder, not a {kind}")
    if not stat.S_ISREG(info.st_mode):
        raise DataFormatError(path, "not a regular file (a device, pipe or socket)")
    if info.st_size > max_bytes:
        raise DataFormatError(path, f"{info.st_size:,} bytes: larger than the {max_bytes:,} "
                                    f"bytes {holder} may have")
    return info.st_size


def read_bytes(path: str | os.PathLike, max_bytes: int = TEXT_MAX_BYTES) -> bytes:
    """The content of a regular file of at most ``max_bytes``, or a DataFormatError."""
    path = os.fspath(path)
    checked_size(path, max_bytes)
    try:
        with open(path, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise DataFormatError(path, f"cannot read the file ({exc.strerror or exc})") from None
    if len(data) > max_bytes:   # grew since it was looked at
        raise DataFormatError(path, f"larger than the {max_bytes:,} bytes a table may have")
    return data


def uncommented_lines(text: str) -> list[tuple[int, str]]:
    """``(line number, line)`` of each line of ``text`` that is neither blank nor a comment
    (a line whose first non-blank character is ``#``): the rule of toolsub's own tables."""
    return [(n, line) for n, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith("#")]


def read_commented_csv(text: str) -> list[dict[str, str]]:
    """The rows of a CSV table whose ``#`` lines are comments, as dicts keyed by its header.

    >>> read_commented_csv("# made by hand\\nname,value\\nx,1\\n")
    [{'name': 'x', 'value': '1'}]
    """
    return list(csv.DictReader(line for _, line in uncommented_lines(text)))


def read_commented_frame(text: str):
    """:func:`read_commented_csv` as a pandas DataFrame, its columns typed as pandas reads
    them (numbers as numbers)."""
    import pandas as pd

    return pd.read_csv(io.StringIO("\n".join(line for _, line in uncommented_lines(text))))


def printable(text: str) -> str:
    """``text`` safe to print on a terminal or in a one-line message: control characters
    (newlines, escapes), and bytes of a file name that are not UTF-8 (surrogate escapes) are
    written as ``\\n``, ``\\x1b``, ``\\xff``; everything else is kept."""
    if text.isprintable():
        return text
    out = []
    for char in text:
        code = ord(char)
        if char.isprintable():
            out.append(char)
        elif 0xDC80 <= code <= 0xDCFF:            # a byte that was not UTF-8
            out.append(f"\\x{code - 0xDC00:02x}")
        elif char == "\n":
            out.append("\\n")
        elif char == "\t":
            out.append("\\t")
        elif char == "\r":
            out.append("\\r")
        elif code < 0x100:
            out.append(f"\\x{code:02x}")
        else:
            out.append(f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}")
    return "".join(out)


#: A cell starting with one of these is a formula to a spreadsheet (``=1+2.ply``).
_FORMULA_LEADS = ("=", "+", "-", "@", "\t", "\r")


def spreadsheet_safe(name: str) -> str:
    """``name`` as a CSV cell that a spreadsheet shows as text, never runs as a formula: a
    leading ``'`` is added where the name starts like a formula (read back by
    :func:`from_spreadsheet_safe`)."""
    return "'" + name if name.startswith(_FORMULA_LEADS) else name


def from_spreadsheet_safe(cell: str) -> str:
    """The name written by :func:`spreadsheet_safe`."""
    return cell[1:] if cell.startswith("'") and cell[1:].startswith(_FORMULA_LEADS) else cell
