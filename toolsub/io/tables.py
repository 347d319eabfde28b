"""The one reader of a data set's own tables: ``actions.csv``, ``shape_labels.csv``,
``spectra.csv``, ``material_labels.csv`` and ``real_objects.csv``.

>>> problems = []
>>> for line, cells in table_rows(path, problems):   # a row at a time, comments skipped
...     ...
>>> problems                                          # every line that could not be read
>>> for line, cells in csv_records(path): ...         # the released formats: the first raised

The file is looked at before it is opened: a folder, a FIFO, a device, a link to nothing or
a file over ``max_bytes`` is one problem and no row. Then it is read a physical line at a
time (the memory of one line, whatever the file's size): a byte-order mark, CRLF line ends
and an old spreadsheet's bare carriage returns are accepted; blank lines and lines whose first
non-blank character is ``#`` are skipped without being parsed. A line that cannot be a row
(not UTF-8, a NUL byte, a stray carriage return, an unterminated quote, a cell over
:data:`~toolsub.io.limits.CSV_MAX_CELL_CHARS` characters, more than
:data:`~toolsub.io.limits.CSV_MAX_COLUMNS` cells, longer than
:data:`~toolsub.io.limits.TABLE_MAX_LINE_BYTES`) is a problem naming the file and line, and
reading goes on with the next line, so that one run lists every bad line. A row is one line:
a quoted cell may not run over lines. After :data:`MAX_LINE_PROBLEMS` such lines the file is
taken for something that is not a table and reading stops, with one line saying so.

``skipped_names`` collects the first cell of every line that could not be read, so that a
table naming a reading of such a line is not told it is missing (the line's own problem says
what is wrong).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterator

from toolsub.errors import DataFormatError
from toolsub.io.limits import (CSV_MAX_CELL_CHARS, CSV_MAX_COLUMNS, TABLE_MAX_LINE_BYTES,
                               TEXT_MAX_BYTES)
from toolsub.io.text import checked_size, printable

csv.field_size_limit(CSV_MAX_CELL_CHARS)

#: Lines of one file that cannot be rows before the file is taken for no table at all.
MAX_LINE_PROBLEMS = 50
_BOM = b"\xef\xbb\xbf"
_CHUNK = 1 << 16


def table_rows(path: str | os.PathLike, problems: list[DataFormatError],
               max_bytes: int = TEXT_MAX_BYTES, skipped_names: set[str] | None = None,
               comments: bool = True, joined_rows: bool = False
               ) -> Iterator[tuple[int, list[str]]]:
    """``(line, cells)`` of each row of the table at ``path`` that is neither blank nor (with
    ``comments``) a comment; every problem is appended to ``problems`` (see the module text),
    none raised. ``joined_rows``: a line holding stray carriage returns adds the first cell of
    each of its parts to ``skipped_names`` (rows of names, such as a spectra table's, that the
    carriage return joined), not only the line's own first cell."""
    path = os.fspath(path)
    try:
        checked_size(path, max_bytes)
        raw = open(path, "rb")
    except DataFormatError as exc:
        problems.append(exc)
        return
    except OSError as exc:
        problems.append(DataFormatError(path, f"cannot read the file ({exc.strerror or exc})"))
        return
    bad = 0
    with raw:
        try:
            for number, data in _physical_lines(raw):
                if number == 1 and data.startswith(_BOM):
                    data = data[len(_BOM):]
                row, problem = _row(data, comments)
                if problem is None:
                    if row is not None:
                        yield number, row
                    continue
                problems.append(DataFormatError(path, problem, line=number))
                if skipped_names is not None:
                    skipped_names.update(_first_cells(data, joined_rows))
                bad += 1
                if bad >= MAX_LINE_PROBLEMS:
                    problems.append(DataFormatError(
                        path, f"reading stopped after {bad} lines that are no CSV rows: is "
                              f"this a CSV table saved as UTF-8 text?", line=number))
                    return
        except OSError as exc:
            problems.append(DataFormatError(path, f"cannot read the file "
                                                  f"({exc.strerror or exc})"))


def _physical_lines(raw) -> Iterator[tuple[int, bytes]]:
    """``(number, bytes)`` of each line without its line end (LF, CRLF, or CR in a file of
    bare carriage returns); a line over the limit stands as a :class:`_LongLine` of its head."""
    head = raw.read(_CHUNK)
    raw.seek(0)
    mac = b"\r" in head and b"\n" not in head
    number = 0
    if mac:
        # Bare carriage returns end the lines (an old spreadsheet's export): read in chunks.
        rest = b""
        while chunk := raw.read(_CHUNK):
            parts = (rest + chunk).split(b"\r")
            rest = parts.pop()
            for part in parts:
                number += 1
                yield number, part if len(part) <= TABLE_MAX_LINE_BYTES else \
                    _LongLine(part[:_KEPT])
            if len(rest) > TABLE_MAX_LINE_BYTES:
                number += 1
                yield number, _LongLine(rest[:_KEPT])
                rest = b""
        if rest:
            number += 1
            yield number, rest
        return
    while True:
        line = raw.readline(TABLE_MAX_LINE_BYTES + 1)
        if not line:
            return
        number += 1
        if len(line) > TABLE_MAX_LINE_BYTES and not line.endswith(b"\n"):
            while (more := raw.readline(_CHUNK)) and not more.endswith(b"\n"):
                pass
            yield number, _LongLine(line[:_KEPT])
            continue
        if line.endswith(b"\n"):
            line = line[:-1]
            if line.endswith(b"\r"):
                line = line[:-1]
        yield number, line


class _LongLine(bytes):
    """The first :data:`_KEPT` bytes of a line over the length limit (enough to name it)."""


_KEPT = 4096


def _row(data: bytes, comments: bool = True) -> tuple[list[str] | None, str | None]:
    """``(cells, None)`` of a row, ``(None, None)`` for a blank or comment line, or
    ``(None, problem)`` for a line that cannot be a row."""
    if isinstance(data, _LongLine):
        return None, (f"the line is longer than {TABLE_MAX_LINE_BYTES:,} bytes (a row is one "
                      f"line)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        if _skipped(data.decode("utf-8", "replace"), comments):
            return None, None
        return None, (f"not UTF-8 text (byte 0x{data[exc.start]:02x} at column "
                      f"{exc.start + 1}): save the file as UTF-8")
    return _text_row(text, comments)


def _skipped(text: str, comments: bool) -> bool:
    stripped = text.lstrip(" \t")
    return not stripped.strip() or (comments and stripped.startswith("#"))


def _text_row(text: str, comments: bool = True) -> tuple[list[str] | None, str | None]:
    """:func:`_row` of a line already decoded."""
    if _skipped(text, comments):
        return None, None
    if "\x00" in text:
        return None, "a NUL byte (a binary file, or one saved as UTF-16?): save it as UTF-8"
    if "\r" in text:
        return None, ("a stray carriage return inside the line (a row split in two?): one "
                      "row per line")
    try:
        cells = next(csv.reader([text], strict=True))
    except csv.Error as exc:
        if "unexpected end of data" in str(exc):
            return None, "an unterminated quote (a quoted cell may not run over lines: a " \
                         "row is one line): close the quote"
        if "field larger than field limit" in str(exc):
            return None, f"a cell is longer than {CSV_MAX_CELL_CHARS:,} characters"
        try:        # a quote inside an unquoted cell (5" long) is read as the csv module does
            cells = next(csv.reader([text]))
        except csv.Error as again:
            return None, f"not a readable CSV row ({printable(str(again))})"
    if len(cells) > CSV_MAX_COLUMNS:
        return None, f"the row has {len(cells):,} cells, more than the {CSV_MAX_COLUMNS:,} a " \
                     f"table may have"
    return cells, None


def _first_cells(data: bytes, joined_rows: bool) -> set[str]:
    """The first cell of a line that could not be read, and with ``joined_rows`` of each part
    of it between stray carriage returns: what it may have named."""
    text = data.decode("utf-8", "replace")
    parts = text.split("\r") if joined_rows else text.split("\r")[:1]
    return {part.split(",", 1)[0].strip().strip('"') for part in parts} - {""}


def csv_records(path: str | os.PathLike, max_bytes: int = TEXT_MAX_BYTES
                ) -> Iterator[tuple[int, list[str]]]:
    """``(line, row)`` of each row of the CSV file at ``path`` that is not blank, read a line at
    a time, by the same rules as :func:`table_rows` (no comment lines) but stopping at the
    first problem, raised: for the released formats (SCiO exports, ESF tables), whose readers
    stop at the first thing wrong."""
    problems: list[DataFormatError] = []
    for row in table_rows(path, problems, max_bytes, comments=False):
        if problems:
            break
        yield row
    if problems:
        raise problems[0]


def csv_numbered_rows(text: str, path: str | None) -> list[tuple[int, list[str]]]:
    """``(line, row)`` of each row of CSV ``text`` that is not blank, by the rules of
    :func:`csv_records` (the first problem raised)."""
    rows = []
    lines = text.split("\r") if "\r" in text and "\n" not in text else text.split("\n")
    for number, line in enumerate(lines, start=1):
        row, problem = _text_row(line[:-1] if line.endswith("\r") else line, comments=False)
        if problem:
            raise DataFormatError(path, problem, line=number)
        if row is not None:
            rows.append((number, row))
    return rows


def csv_rows(text: str, path: str | None) -> list[list[str]]:
    """The rows of CSV ``text`` (:func:`csv_numbered_rows` without the line numbers)."""
    return [row for _, row in csv_numbered_rows(text, path)]
