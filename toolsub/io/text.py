"""Reading text tables safely: one place for the checks every CSV reader needs.

>>> text = read_text(path, encodings=("utf-8-sig",))
>>> rows = csv_rows(text, path)        # list of rows; csv errors become DataFormatError

A path that is not a regular file (a folder, a device such as /dev/zero, a FIFO) is refused
before it is opened for reading, so nothing blocks or reads without end; files larger than
``MAX_TEXT_BYTES`` are refused by their size. CSV problems (an unterminated quote, a cell over
the csv module's limit, a carriage return inside a cell) are reported with the file and line.
A file whose lines end in a bare carriage return (old spreadsheets) is read as such.
"""

from __future__ import annotations

import csv
import io
import os
import re
import stat

from toolsub.errors import DataFormatError

#: Text tables larger than this are refused (the largest released table is about 4 MB).
MAX_TEXT_BYTES = 512 << 20


def read_bytes(path: str | os.PathLike, max_bytes: int = MAX_TEXT_BYTES) -> bytes:
    """The content of a regular file of at most ``max_bytes``, or a DataFormatError."""
    path = os.fspath(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise DataFormatError(path, "no such file") from None
    except OSError as exc:
        raise DataFormatError(path, f"cannot read the file ({exc.strerror or exc})") from None
    if stat.S_ISDIR(info.st_mode):
        raise DataFormatError(path, "is a folder, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise DataFormatError(path, "not a regular file (a device, pipe or socket)")
    if info.st_size > max_bytes:
        raise DataFormatError(path, f"{info.st_size:,} bytes: larger than the {max_bytes:,} "
                                    f"bytes a table may have")
    try:
        with open(path, "rb") as fh:
            return fh.read(max_bytes + 1)
    except OSError as exc:
        raise DataFormatError(path, f"cannot read the file ({exc.strerror or exc})") from None


def csv_rows(text: str, path: str | None) -> list[list[str]]:
    """Rows of CSV ``text``; a malformed file raises DataFormatError with the line."""
    if "\r" in text and "\n" not in text:
        text = text.replace("\r", "\n")     # classic Mac line endings
    stray = re.search(r"\r(?!\n)", text)
    if stray:  # a bare CR among LF lines would silently split a row in two
        raise DataFormatError(path, "a stray carriage return inside a row",
                              line=text.count("\n", 0, stray.start()) + 1)
    reader = csv.reader(io.StringIO(text, newline=""))
    rows = []
    try:
        for row in reader:
            rows.append(row)
    except csv.Error as exc:
        problem = str(exc)
        if "field larger than field limit" in problem:
            problem = f"a cell is longer than {csv.field_size_limit():,} characters"
        elif "new-line character" in problem:
            problem = "a carriage return inside a cell"
        raise DataFormatError(path, f"not a readable CSV table ({problem})",
                              line=reader.line_num) from None
    return rows
