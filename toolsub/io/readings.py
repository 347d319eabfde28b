"""Read a file of spectrometer readings in either format toolsub knows.

>>> scans = read_readings("scans.csv")     # ScioReadings: objects, spectra, wavelengths

A SCiO export (:mod:`toolsub.io.scio`: the authors' release, ``toolsub rank --spectra``) or a
plain spectra table (:mod:`toolsub.io.spectra_table`: a header ``reading,<nm>,<nm>,...`` and a
row per reading, any wavelength grid). A plain table names its readings and nothing else: its
``objects`` are the reading names, its materials empty.
"""

from __future__ import annotations

import os

from toolsub.errors import DataFormatError, DataProblems
from toolsub.io.scio import ScioReadings, read_scio
from toolsub.io.spectra_table import NAME_COLUMN, read_spectra_table
from toolsub.io.tables import table_rows


def is_spectra_table(path: str | os.PathLike) -> bool:
    """Whether the file's first line that is not blank or a comment starts a plain spectra
    table (its first cell is ``reading``); a SCiO export starts with its metadata rows."""
    problems: list[DataFormatError] = []
    first = next(table_rows(path, problems), None)
    if first is None and problems:
        raise problems[0]
    return first is not None and first[1][0].strip().lower() == NAME_COLUMN


def read_readings(path: str | os.PathLike) -> ScioReadings:
    """The readings of a SCiO export or a plain spectra table (every problem of a plain table
    at once, as a :class:`~toolsub.errors.DataProblems`)."""
    if not is_spectra_table(path):
        return read_scio(path)
    table, problems = read_spectra_table(path)
    if problems:
        raise DataProblems(problems)
    if table is None:  # pragma: no cover - a table without a header always has a problem
        raise DataFormatError(path, "not a spectra table")
    return ScioReadings(objects=list(table.names), materials=[""] * len(table.names),
                        spectra=table.spectra, wavelengths=table.wavelengths)
