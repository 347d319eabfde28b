"""Read spectra from a plain table: one row per reading, one column per wavelength.

>>> table, problems = read_spectra_table("mine/spectra.csv")
>>> table.names[0], table.spectra.shape, table.wavelengths[[0, -1]]   # 'sponge_a_1', (n, bands)

The format (any spectrometer; ``#`` lines are comments)::

    reading,900,910,920,...,1700
    sponge_a_1,0.412,0.415,0.419,...,0.388
    sponge_a_2,0.409,0.414,0.420,...,0.391

The first column names each reading (unique); the header of every other column is its
wavelength in nm, increasing. Every cell is a finite number. ``problems`` lists each thing
wrong (a header cell that is not a wavelength, wavelengths out of order, a row of the wrong
length, a cell that is not a finite number, a repeated name), each with its line and column;
the readings that are right are in ``table``. The SCiO exports of the authors' release are
read by :mod:`toolsub.io.scio`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from toolsub.errors import DataFormatError
from toolsub.io.limits import SPECTRUM_MAX_ABS
from toolsub.io.names import name_problem
from toolsub.io.tables import table_rows

NAME_COLUMN = "reading"
#: Bad cells named per row before the rest are counted (a row of 331 bands may be all wrong).
SHOWN_CELLS = 3


@dataclass(frozen=True)
class SpectraTable:
    """Readings of a spectra table, row-aligned: ``spectra[i]`` is reading ``names[i]``
    (line ``lines[i]`` of the file) on the grid ``wavelengths``."""

    names: list[str]
    wavelengths: np.ndarray      # (bands,) float64, nm
    spectra: np.ndarray          # (n, bands) float64
    lines: list[int]
    #: Names of rows that could not be read (their problems say why): a table naming one is
    #: not told that it is missing.
    unread: frozenset[str] = frozenset()

    def index(self) -> dict[str, int]:
        """Row of each reading by name."""
        return {name: i for i, name in enumerate(self.names)}

    def rows(self, names) -> np.ndarray:
        """The spectra of the readings ``names``, in that order."""
        where = self.index()
        return self.spectra[[where[n] for n in names]].reshape(len(names), len(self.wavelengths))


def read_spectra_table(path: str | os.PathLike) -> tuple[SpectraTable | None,
                                                         list[DataFormatError]]:
    """``(table, problems)`` of the spectra table at ``path`` (see the module text); ``table``
    is None when the header itself is wrong."""
    problems: list[DataFormatError] = []
    unread: set[str] = set()
    rows = table_rows(path, problems, skipped_names=unread, joined_rows=True)
    first = next(rows, None)
    if first is None:
        return None, problems or [DataFormatError(path, f"the table is empty: it needs a "
                                                        f"header {NAME_COLUMN},<wavelength>,"
                                                        f"... and a row per reading")]
    header_line, header = first
    wavelengths, header_problems = _wavelengths(path, header_line, header)
    if wavelengths is None:
        return None, problems + header_problems
    names, spectra, lines, first_line = [], [], [], {}
    for line, row in rows:
        if not _read_row(path, line, row, header, wavelengths, problems, names, spectra, lines,
                         first_line):
            unread.add(row[0].strip())
    if not names and not problems:
        problems.append(DataFormatError(path, "the table has no readings"))
    table = SpectraTable(names, wavelengths,
                         np.vstack(spectra) if spectra else np.empty((0, len(wavelengths))),
                         lines, frozenset(unread - set(names)))
    return table, problems


def _read_row(path, line, row, header, wavelengths, problems, names, spectra, lines,
              first_line) -> bool:
    """One reading's row: appended to ``names``, ``spectra``, ``lines`` if right (True), else
    its problems to ``problems``."""
    if len(row) != len(header):
        problems.append(DataFormatError(
            path, f"the row has {len(row)} columns, the header {len(header)} (a name and "
                  f"{len(wavelengths)} bands)", line=line))
        return False
    name = row[0].strip()
    values, bad = _numbers(row[1:], SPECTRUM_MAX_ABS)
    problem = name_problem(name, "reading")
    if problem:
        problems.append(DataFormatError(path, problem, line=line, field=NAME_COLUMN))
    elif name in first_line:
        problems.append(DataFormatError(path, f"reading {name} is here twice (also line "
                                              f"{first_line[name]}): names must be unique",
                                        line=line, field=NAME_COLUMN))
    if bad:
        shown = ", ".join(f"{header[i + 1].strip()} nm: {row[i + 1].strip()!r}"
                          for i in bad[:SHOWN_CELLS])
        more = f" and {len(bad) - SHOWN_CELLS} more" if len(bad) > SHOWN_CELLS else ""
        problems.append(DataFormatError(path, f"reading {name or '(unnamed)'}: cells that "
                                              f"are not finite numbers ({shown}{more}): each is "
                                              f"a number of at most {SPECTRUM_MAX_ABS:g} in "
                                              f"size",
                                        line=line))
    if problem or name in first_line or bad:
        return False
    first_line[name] = line
    names.append(name)
    spectra.append(np.array(values, dtype=np.float64))   # 8 bytes a number, not a float object
    lines.append(line)
    return True


def _wavelengths(path, line: int, header: list[str]):
    cells = [c.strip() for c in header]
    if cells[0].lower() != NAME_COLUMN:
        return None, [DataFormatError(path, f"the first column must be {NAME_COLUMN!r} (the "
                                            f"readings' names), not {cells[0]!r}", line=line)]
    values, bad = _numbers(cells[1:])
    if bad:
        shown = ", ".join(repr(cells[i + 1]) for i in bad[:SHOWN_CELLS])
        return None, [DataFormatError(path, f"every column after {NAME_COLUMN!r} is headed by "
                                            f"its wavelength in nm; these are not numbers: "
                                            f"{shown}", line=line)]
    if len(values) < 2:
        return None, [DataFormatError(path, "a spectrum needs at least two wavelengths "
                                            "(columns after the name)", line=line)]
    w = np.array(values)
    if not (np.diff(w) > 0).all():
        i = int(np.argmax(np.diff(w) <= 0))
        return None, [DataFormatError(path, f"the wavelengths must increase from column to "
                                            f"column ({w[i]:g} nm, then {w[i + 1]:g} nm)",
                                      line=line)]
    return w, []


def _numbers(cells: list[str], bound: float = math.inf) -> tuple[list[float], list[int]]:
    """The cells as floats, and the positions of those that are not finite numbers of at
    most ``bound`` in size (a reading of 1e308 overflows the networks' arithmetic)."""
    values, bad = [], []
    for i, cell in enumerate(cells):
        try:
            value = float(cell)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and abs(value) <= bound):
            bad.append(i)
        values.append(value)
    return values, bad
