"""Read a data set's own CSV tables row by row, collecting every problem instead of stopping
at the first.

>>> records, problems = read_records(path, needed=("name", "action"), optional=("material",))
>>> for record in records:        # the rows whose cell count matches the header
...     record.line, record["name"], record.get("material")

A table has a header row naming its columns (any order, any case, more columns allowed), then
one row per record; blank lines and lines starting with ``#`` are skipped. ``problems`` holds a
:class:`~toolsub.errors.DataFormatError` for each thing wrong with the file itself (not UTF-8,
not CSV, columns missing from the header: then there are no records) or with a row (too many
or too few cells), each naming the file and line. The readers of ``shape_labels.csv``,
``material_labels.csv`` and ``real_objects.csv`` check their cells on top of this.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

from toolsub.errors import DataFormatError
from toolsub.io.text import csv_numbered_rows, read_bytes


#: A comment line: blanks, then ``#`` and the rest of the line (not its line break).
COMMENT_LINE = re.compile(r"(?m)^[ \t]*#[^\r\n]*")


@dataclass(frozen=True)
class Record:
    """One row of a table: its ``line`` in the file and its cells by (lower-case) column."""

    line: int
    cells: dict[str, str]

    def __getitem__(self, column: str) -> str:
        return self.cells[column]

    def get(self, column: str, default: str = "") -> str:
        return self.cells.get(column, default)


def decode_table(path: str | os.PathLike
                 ) -> tuple[list[tuple[int, list[str]]], list[DataFormatError]]:
    """``(rows, problems)`` of a CSV file: ``(line, cells)`` of each row that is not blank or a
    comment, or no rows and the problem that kept the file from being read (not UTF-8, a
    malformed CSV)."""
    raw = read_bytes(path)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        return [], [DataFormatError(path, f"not UTF-8 text ({exc.reason} at byte "
                                          f"{exc.start}): save it as UTF-8")]
    # Comment lines are blanked in place (their line breaks kept, whatever they are), so that
    # line numbers stay the file's and the CSV reader still sees every stray carriage return.
    text = COMMENT_LINE.sub("", text)
    try:
        rows = csv_numbered_rows(text, os.fspath(path))
    except DataFormatError as exc:
        return [], [exc]
    return [(n, row) for n, row in rows if any(c.strip() for c in row)], []


def read_records(path: str | os.PathLike, needed: tuple[str, ...],
                 optional: tuple[str, ...] = ()) -> tuple[list[Record], list[DataFormatError]]:
    """``(records, problems)`` of the table at ``path`` (see the module text): ``needed``
    columns must be in the header; ``needed`` and ``optional`` ones that are there are in
    each record's cells, stripped of blanks."""
    numbered, problems = decode_table(path)
    if problems:
        return [], problems
    if not numbered:
        return [], [DataFormatError(path, f"the table is empty: it needs a header with the "
                                          f"columns {','.join(needed)} and a row per record")]
    header_line, header = numbered[0]
    header = [c.strip().lower() for c in header]
    absent = [c for c in needed if c not in header]
    if absent:
        return [], [DataFormatError(path, f"the header needs the columns {','.join(needed)}; "
                                          f"{', '.join(absent)} missing", line=header_line)]
    column = {c: header.index(c) for c in needed + optional if c in header}
    records = []
    for line, row in numbered[1:]:
        if len(row) != len(header):
            problems.append(DataFormatError(path, f"the row has {len(row)} columns, the "
                                                  f"header {len(header)}", line=line))
            continue
        records.append(Record(line, {c: row[i].strip() for c, i in column.items()}))
    if not records and not problems:
        problems.append(DataFormatError(path, "the table has no rows"))
    return records, problems
