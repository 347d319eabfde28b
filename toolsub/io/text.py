"""Reading text tables safely: one place for the checks every CSV reader needs.

>>> data = read_bytes(path)             # a regular file of at most TEXT_MAX_BYTES
>>> rows = csv_rows(text, path)        # list of rows; csv errors become DataFormatError
>>> for line, row in csv_records(path):  # a file row by row, in memory of one row
...     ...
>>> read_commented_csv(text)           # toolsub's own tables: '#' lines are comments

A path that is not a regular file (a folder, a device such as /dev/zero, a FIFO) is refused
before it is opened for reading, so nothing blocks or reads without end; files larger than
``TEXT_MAX_BYTES`` are refused by their size. CSV problems (an unterminated quote, a cell over
``CSV_MAX_CELL_CHARS``, a row of more than ``CSV_MAX_COLUMNS`` cells, a carriage return
inside a cell) are reported with the file and line. A file whose lines end in a bare carriage
return (old spreadsheets) is read as such.
"""

from __future__ import annotations

import codecs
import csv
import io
import os
import stat
from collections.abc import Iterator

from toolsub.errors import DataFormatError
from toolsub.io.limits import CSV_MAX_CELL_CHARS, CSV_MAX_COLUMNS, TEXT_MAX_BYTES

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


def csv_rows(text: str, path: str | None) -> list[list[str]]:
    """Rows of CSV ``text``; a malformed file raises DataFormatError with the line."""
    return [row for _, row in csv_numbered_rows(text, path)]


def csv_numbered_rows(text: str, path: str | None) -> list[tuple[int, list[str]]]:
    """``(line, row)`` of each row of CSV ``text`` (``line``: where the row begins)."""
    return list(_records(io.StringIO(text, newline=""), path,
                         mac="\r" in text and "\n" not in text))


def csv_records(path: str | os.PathLike, max_bytes: int = TEXT_MAX_BYTES,
                encoding: str = "utf-8-sig") -> Iterator[tuple[int, list[str]]]:
    """``(line, row)`` for each row of the CSV file at ``path``, read a line at a time (the
    memory of one row, whatever the file's size); ``line`` is the row's first line."""
    path = os.fspath(path)
    checked_size(path, max_bytes)
    try:
        raw = open(path, "rb")
    except OSError as exc:
        raise DataFormatError(path, f"cannot read the file ({exc.strerror or exc})") from None
    with raw:
        head = raw.read(1 << 16)
        raw.seek(0)
        mac = b"\r" in head and b"\n" not in head
        stream = io.TextIOWrapper(raw, encoding=encoding, newline=None if mac else "")
        try:
            yield from _records(stream, path, mac=mac)
        except UnicodeDecodeError as exc:
            name = "UTF-8" if codecs.lookup(encoding).name.startswith("utf-8") else encoding
            raise DataFormatError(path, f"not {name} text ({exc.reason})") from None
        except OSError as exc:
            raise DataFormatError(path, f"cannot read the file ({exc.strerror or exc})") \
                from None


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


class _Lines:
    """The physical lines of a text stream, checked for stray carriage returns; remembers
    where the current row began (for messages about unterminated quotes)."""

    def __init__(self, stream, path: str | None, mac: bool):
        self.stream, self.path, self.mac = stream, path, mac
        self.count = 0
        self.row_start_text = ""
        self._mark = False

    def mark_row(self) -> None:
        self._mark = True

    def __iter__(self):
        return self

    def __next__(self) -> str:
        line = self.stream.readline()
        if not line:
            raise StopIteration
        self.count += 1
        if not self.mac and line.endswith("\r"):
            # A bare CR among LF lines would silently split a row in two.
            raise DataFormatError(self.path, "a stray carriage return inside a row",
                                  line=self.count)
        if self._mark:
            self.row_start_text, self._mark = line[:1000], False
        return line


def _records(stream, path: str | None, mac: bool) -> Iterator[tuple[int, list[str]]]:
    lines = _Lines(stream, path, mac)
    reader = csv.reader(lines)
    while True:
        start = lines.count + 1
        lines.mark_row()
        try:
            row = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            problem = str(exc)
            if "field larger than field limit" in problem:
                if lines.count > start:
                    problem = (f"an unterminated quote: the row starting at line {start} opens a "
                               f"quoted cell that runs on for {CSV_MAX_CELL_CHARS:,} characters; "
                               f"close the quote")
                    raise DataFormatError(path, problem, line=start) from None
                problem = f"a cell is longer than {CSV_MAX_CELL_CHARS:,} characters"
            elif "new-line character" in problem:
                problem = "a carriage return inside a cell"
            raise DataFormatError(path, f"not a readable CSV table ({problem})",
                                  line=reader.line_num) from None
        if lines.count > start and row_has_newline(row):
            raise DataFormatError(path, f"a quoted cell in the row starting here runs on to "
                                        f"line {lines.count} (an unterminated quote?); close "
                                        f"the quote", line=start)
        if len(row) > CSV_MAX_COLUMNS:
            raise DataFormatError(path, f"the row has {len(row):,} cells, more than the "
                                        f"{CSV_MAX_COLUMNS:,} a table may have", line=start)
        yield start, row


def row_has_newline(row: list[str]) -> bool:
    return any("\n" in cell or "\r" in cell for cell in row)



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
