"""Read a data set's own CSV tables row by row, collecting every problem instead of stopping
at the first.

>>> records, problems = read_records(path, needed=("name", "action"), optional=("material",))
>>> for record in records:        # the rows whose cell count matches the header
...     record.line, record["name"], record.get("material")

A table has a header row naming its columns (any order, any case, more columns allowed), then
one row per record; blank lines and lines starting with ``#`` are skipped. The file is read by
the data set's one table reader (:func:`toolsub.io.tables.table_rows`). ``problems`` holds a
:class:`~toolsub.errors.DataFormatError` for each thing wrong with the file itself (not a
regular file, too large, columns missing from the header: then there are no records), with a
line (not UTF-8, not a CSV row) or with a row (too many or too few cells), each naming the file
and line; the records are the rows that could be read. The readers of ``shape_labels.csv``,
``material_labels.csv`` and ``real_objects.csv`` check their cells on top of this.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from toolsub.errors import DataFormatError
from toolsub.io.tables import table_rows


@dataclass(frozen=True)
class Record:
    """One row of a table: its ``line`` in the file and its cells by (lower-case) column."""

    line: int
    cells: dict[str, str]

    def __getitem__(self, column: str) -> str:
        return self.cells[column]

    def get(self, column: str, default: str = "") -> str:
        return self.cells.get(column, default)


def read_records(path: str | os.PathLike, needed: tuple[str, ...],
                 optional: tuple[str, ...] = ()) -> tuple[list[Record], list[DataFormatError]]:
    """``(records, problems)`` of the table at ``path`` (see the module text): ``needed``
    columns must be in the header; ``needed`` and ``optional`` ones that are there are in
    each record's cells, stripped of blanks."""
    problems: list[DataFormatError] = []
    numbered = list(table_rows(path, problems))
    if not numbered and problems:
        return [], problems
    if not numbered:
        return [], [DataFormatError(path, f"the table is empty: it needs a header with the "
                                          f"columns {','.join(needed)} and a row per record")]
    header_line, header = numbered[0]
    header = [c.strip().lower() for c in header]
    absent = [c for c in needed if c not in header]
    if absent:
        return [], problems + [DataFormatError(
            path, f"the header needs the columns {','.join(needed)}; {', '.join(absent)} "
                  f"missing", line=header_line)]
    twice = sorted({c for c in header if c in needed + optional and header.count(c) > 1})
    if twice:
        return [], problems + [DataFormatError(
            path, f"the header names {', '.join(twice)} twice: each column once",
            line=header_line)]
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
