"""Read SCiO spectrometer CSV exports.

>>> scans = read_scio("data/material_synthetic_test.csv")
>>> scans.spectra.shape, scans.wavelengths[[0, -1]]      # (58, 331), [740., 1070.]

An export has 10 ``key, value`` metadata rows (``num_wavelengths``, ``wavelengths_start``, ...),
a header row, a row of column types, then one row per reading. The object column is called
``Object``, ``Object_name`` or ``Object Name`` depending on the export; a ground-truth export adds
an ``Action`` column (``flip`` or a list such as ``[hit, scoop]``). Each reading carries three
spectra of 331 bands: ``spectrum_*`` (the calibrated reflectance the paper uses, the default),
``wr_raw_*`` and ``sample_raw_*``; ``kind`` picks one.

Material and action names are stripped and lower-cased (the exports spell ``metal `` and
``Plastic``); object names are kept as written.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

import numpy as np

from toolsub.errors import DataFormatError
from toolsub.io.tables import csv_records

OBJECT_COLUMNS = ("Object", "Object_name", "Object Name")
SPECTRUM_KINDS = ("spectrum", "wr_raw", "sample_raw")
METADATA_ROWS = 10
#: Bands of the SCiO (740-1070 nm at 1 nm): the length every spectrum must have by default.
SCIO_BANDS = 331

_BAND_COLUMN = re.compile(r"^(?P<kind>[a-z_]+?)_(?P<index>\d+) \+ (?P<offset>\d+(?:\.\d+)?)$")


@dataclass(frozen=True)
class ScioReadings:
    """Readings of one export, row-aligned: ``spectra[i]`` is a scan of ``objects[i]``."""

    objects: list[str]
    materials: list[str]
    spectra: np.ndarray            # (n, bands) float64
    wavelengths: np.ndarray        # (bands,) float64, in nm
    # Per reading, when the export has an Action column.
    actions: list[tuple[str, ...]] | None = None
    metadata: dict[str, str] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.objects)

    def select(self, rows) -> ScioReadings:
        """The readings at ``rows`` (indices, in that order)."""
        rows = [int(i) for i in rows]
        return ScioReadings(objects=[self.objects[i] for i in rows],
                            materials=[self.materials[i] for i in rows],
                            spectra=self.spectra[rows], wavelengths=self.wavelengths,
                            actions=None if self.actions is None
                            else [self.actions[i] for i in rows])

    @staticmethod
    def concatenate(parts: list[ScioReadings]) -> ScioReadings:
        """Readings of several sets in one; they must share their wavelengths."""
        first = parts[0]
        for part in parts[1:]:
            if part.wavelengths.shape != first.wavelengths.shape or \
                    not np.allclose(part.wavelengths, first.wavelengths):
                raise ValueError("cannot concatenate readings with different wavelengths")
        return ScioReadings(objects=[o for p in parts for o in p.objects],
                            materials=[m for p in parts for m in p.materials],
                            spectra=np.vstack([p.spectra for p in parts]),
                            wavelengths=first.wavelengths)


def read_scio(path: str | os.PathLike, *, kind: str = "spectrum",
              expected_bands: int | None = SCIO_BANDS) -> ScioReadings:
    """Read a SCiO CSV export; see the module docstring for the layout.

    ``expected_bands`` is the spectrum length to insist on (``None`` accepts any length that
    agrees with the file's own ``num_wavelengths``). Raises :class:`DataFormatError` naming the
    file and line for anything malformed. The file is read a row at a time: memory holds the
    chosen spectra, not the text.
    """
    path = os.fspath(path)
    return _parse_records(csv_records(path), path, kind=kind, expected_bands=expected_bands)


def _parse_records(records, path: str | None, *, kind: str,
                   expected_bands: int | None) -> ScioReadings:
    if kind not in SPECTRUM_KINDS:
        raise ValueError(f"kind must be one of {SPECTRUM_KINDS}, not {kind!r}")
    records = iter(records)
    head = []
    for _, row in records:
        head.append(row)
        if len(head) == METADATA_ROWS + 2:
            break
    if len(head) < METADATA_ROWS + 2:
        raise DataFormatError(path, f"too short for a SCiO export: {len(head)} rows, expected "
                                    f"{METADATA_ROWS} metadata rows, a header and a type row")
    metadata = _parse_metadata(head[:METADATA_ROWS], path)
    header = [c.strip() for c in head[METADATA_ROWS]]
    header_line = METADATA_ROWS + 1

    object_col = next((header.index(c) for c in OBJECT_COLUMNS if c in header), None)
    if object_col is None:
        raise DataFormatError(path, f"no object column (one of {', '.join(OBJECT_COLUMNS)}) "
                                    f"in the header", line=header_line)
    if "Material" not in header:
        raise DataFormatError(path, "no 'Material' column in the header", line=header_line)
    material_col = header.index("Material")
    action_col = header.index("Action") if "Action" in header else None
    band_cols, wavelengths = _band_columns(header, kind, metadata, path, header_line)
    if expected_bands is not None and len(band_cols) != expected_bands:
        raise DataFormatError(path, f"the {kind} has {len(band_cols)} bands, expected "
                                    f"{expected_bands}", line=header_line)
    types = head[METADATA_ROWS + 1]
    if len(types) > band_cols[0] and _is_number(types[band_cols[0]]):
        raise DataFormatError(path, "the row after the header is a reading, not the export's "
                                    "type row (int, unicode, ..., float): restore the type row "
                                    "(or add one) so that no reading is lost",
                              line=header_line + 1)

    objects: list[str] = []
    materials: list[str] = []
    actions: list[tuple[str, ...]] = []
    spectra: list[np.ndarray] = []
    width = len(header)
    for lineno, row in records:
        if not any(cell.strip() for cell in row):
            continue  # spreadsheets pad exports with empty rows
        if len(row) < width or any(cell.strip() for cell in row[width:]):
            # A longer row is two readings merged (a lost line break), never padding.
            raise DataFormatError(path, f"the row has {len(row)} columns, the header {width}",
                                  line=lineno)
        name = row[object_col].strip()
        if not name:
            raise DataFormatError(path, "empty object name", line=lineno,
                                  field=header[object_col])
        material = row[material_col].strip().lower()
        if not material:
            raise DataFormatError(path, "empty material", line=lineno, field="Material")
        objects.append(name)
        materials.append(material)
        if action_col is not None:
            actions.append(parse_action_list(row[action_col], path, lineno))
        cells = [row[col] for col in band_cols]
        try:
            values = np.array([float(c) for c in cells], dtype=np.float64)
        except ValueError:
            bad = next(i for i, c in enumerate(cells) if not _is_number(c))
            raise DataFormatError(path, f"not a number: {cells[bad][:40]!r}", line=lineno,
                                  field=header[band_cols[bad]]) from None
        if not np.isfinite(values).all():
            bad = int(np.flatnonzero(~np.isfinite(values))[0])
            raise DataFormatError(path, f"non-finite value {cells[bad]!r}", line=lineno,
                                  field=header[band_cols[bad]])
        spectra.append(values)
    if not objects:
        raise DataFormatError(path, "the export holds no readings")
    return ScioReadings(
        objects=objects,
        materials=materials,
        spectra=np.vstack(spectra),
        wavelengths=wavelengths,
        actions=actions if action_col is not None else None,
        metadata=metadata,
    )


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def parse_action_list(cell: str, path: str | None = None, line: int | None = None
                      ) -> tuple[str, ...]:
    """Parse an ``Action`` cell: ``flip`` or ``[rake, poke]`` -> ``("rake", "poke")``."""
    text = cell.strip()
    if text.startswith("[") != text.endswith("]"):
        raise DataFormatError(path, f"unbalanced brackets in action list {cell!r}", line=line,
                              field="Action")
    names = tuple(a.strip().strip("'\"").lower() for a in text.strip("[]").split(","))
    if not all(names):
        raise DataFormatError(path, f"empty action in {cell!r}", line=line, field="Action")
    return names


def _parse_metadata(rows: list[list[str]], path: str | None) -> dict[str, str]:
    metadata: dict[str, str] = {}
    for lineno, row in enumerate(rows, start=1):
        cells = [c.strip() for c in row]
        if not cells or not cells[0]:
            raise DataFormatError(path, "expected a 'key, value' metadata row", line=lineno)
        if cells[0] in ("id",) or any(c in cells for c in OBJECT_COLUMNS):
            raise DataFormatError(path, f"the header row comes after {lineno - 1} metadata rows, "
                                        f"expected {METADATA_ROWS}", line=lineno)
        metadata[cells[0]] = cells[1] if len(cells) > 1 else ""
    return metadata


def _band_columns(header: list[str], kind: str, metadata: dict[str, str], path: str | None,
                  line: int) -> tuple[list[int], np.ndarray]:
    """Column indexes of the ``kind`` bands, in band order, and their wavelengths in nm."""
    found: dict[int, tuple[int, float]] = {}
    for col, name in enumerate(header):
        match = _BAND_COLUMN.match(name)
        if match and match["kind"] == kind:
            found[int(match["index"])] = (col, float(match["offset"]))
    if not found:
        raise DataFormatError(path, f"no '{kind}_<i> + <nm>' columns in the header", line=line)
    if sorted(found) != list(range(len(found))):
        # The first missing index, found without building a range as large as the largest
        # index a header may claim.
        indexes = sorted(found)
        gap = next((i for i, k in enumerate(indexes) if k != i), len(indexes))
        raise DataFormatError(path, f"{kind} bands are not contiguous: band {gap} is missing",
                              line=line)
    declared = metadata.get("num_wavelengths")
    if declared:
        if not declared.isdigit():
            raise DataFormatError(path, f"num_wavelengths is {declared[:40]!r}, not a whole "
                                        f"number; correct the metadata row", field="num_wavelengths")
        if int(declared) != len(found):
            raise DataFormatError(path, f"num_wavelengths says {declared} but the header has "
                                        f"{len(found)} {kind} columns", line=line)
    resolution = _metadata_number(metadata, "wavelengths_resolution", 1.0, path)
    if not resolution > 0:
        raise DataFormatError(path, f"wavelengths_resolution is {resolution:g}: the bands must "
                                    f"be a positive number of nm apart; correct the metadata row",
                              field="wavelengths_resolution")
    indexes = sorted(found)
    wavelengths = np.array([found[i][1] + i * resolution for i in indexes], dtype=np.float64)
    if not np.isfinite(wavelengths).all():
        raise DataFormatError(path, "the band wavelengths are not finite numbers", line=line)
    return [found[i][0] for i in indexes], wavelengths


def _metadata_number(metadata: dict[str, str], key: str, default: float,
                     path: str | None) -> float:
    """The finite number a metadata row holds (``default`` when the row is absent or empty)."""
    text = metadata.get(key)
    if not text:
        return default
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not np.isfinite(value):
        raise DataFormatError(path, f"{key} is {text[:40]!r}, not a finite number; correct the "
                                    f"metadata row", field=key)
    return value
