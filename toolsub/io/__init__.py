"""Readers that turn files into arrays: PLY clouds, SCiO exports, ESF tables, released models.

Each reader raises :class:`toolsub.errors.DataFormatError` (a ``ValueError``) naming the file and
the line or field at fault.
"""

from toolsub.io.esf_csv import EsfTable, read_esf_csv, write_esf_csv
from toolsub.io.ply import read_points
from toolsub.io.scio import ScioReadings, read_scio

__all__ = ["EsfTable", "ScioReadings", "read_esf_csv", "read_points", "read_scio",
           "write_esf_csv"]
