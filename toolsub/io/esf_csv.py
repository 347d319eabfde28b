"""Read and write ESF feature tables in the authors' CSV layout.

>>> table = read_esf_csv("data/shape_data/cut/esf_cut_train.csv")
>>> table.features.shape, table.labels[:3]            # (121, 640), [1, 1, 1]

The layout is a header ``Object[,Label],Feature1..Feature640`` and one row per object. One of the
released files, ``shape_real_world_test.csv``, went through a spreadsheet that wrote it UTF-7
escaped (``Blue+AF8-tin.ply``, ``2.13534E+AC0-05``). With ``encoding="auto"`` (the default) a file
is decoded as UTF-7 only when it holds such escape runs and decodes to plain ASCII; files with
real ``+`` signs (``1.5e+05``) are left alone.
"""

from __future__ import annotations

import codecs
import csv
import io
import os
import re
from dataclasses import dataclass

import numpy as np

from toolsub.errors import DataFormatError
from toolsub.io.files import write_atomically
from toolsub.io.tables import csv_records, csv_rows
from toolsub.io.text import from_spreadsheet_safe, read_bytes, spreadsheet_safe

#: Values in one ESF descriptor (PCL's 10 histograms of 64 bins); defined here, the lowest
#: layer that needs it, and imported by the features and the tool models.
ESF_LENGTH = 640
# A UTF-7 shifted run: '+', base64 letters, '-' (or '+-', the escape of '+' itself).
_UTF7_RUN = re.compile(r"\+[A-Za-z0-9/]*-")
_UTF7_RUN_BYTES = re.compile(rb"\+[A-Za-z0-9/]*-")


@dataclass(frozen=True)
class EsfTable:
    """Rows of an ESF table: ``features[i]`` describes ``objects[i]``."""

    objects: list[str]
    features: np.ndarray              # (n, 640) float64
    labels: np.ndarray | None = None  # (n,) int64 of 0/1, when the file has a Label column

    def __len__(self) -> int:
        return len(self.objects)

    def subset(self, rows) -> EsfTable:
        """The table of ``rows`` only (positions, or a mask over the rows), in their order."""
        rows = np.asarray(rows)
        if rows.dtype == bool:
            rows = np.flatnonzero(rows)
        rows = rows.astype(np.int64)
        return EsfTable([self.objects[i] for i in rows], self.features[rows],
                        None if self.labels is None else np.asarray(self.labels)[rows])


def read_esf_csv(path: str | os.PathLike, *, encoding: str = "auto",
                 n_features: int | None = ESF_LENGTH) -> EsfTable:
    """Read an ESF table; ``encoding`` is ``"auto"``, ``"utf-8"`` or ``"utf-7"``.

    ``n_features`` is the descriptor length to insist on (``None`` accepts any). Raises
    :class:`DataFormatError` naming the file, line and column of anything malformed. A UTF-8
    file is read a row at a time (memory of its numbers, not of its text).
    """
    path = os.fspath(path)
    if encoding not in ("auto", "utf-8", "utf-7"):
        raise ValueError(f"encoding must be 'auto', 'utf-8' or 'utf-7', not {encoding!r}")
    if encoding == "utf-7" or (encoding == "auto" and _is_utf7(read_bytes(path))):
        return parse_esf_csv(_decode(read_bytes(path), encoding, path), path,
                             n_features=n_features)
    return _parse_records(csv_records(path), path, n_features)


def _is_utf7(raw: bytes) -> bool:
    """Whether ``raw`` is the released UTF-7-escaped layout (see the module docstring)."""
    if raw.startswith(codecs.BOM_UTF8) or not _UTF7_RUN_BYTES.search(raw):
        return False
    try:
        return codecs.decode(raw, "utf-7").isascii()
    except UnicodeDecodeError:
        return False


def parse_esf_csv(text: str, path: str | None = None, *,
                  n_features: int | None = ESF_LENGTH) -> EsfTable:
    """Like :func:`read_esf_csv`, for already decoded text; ``path`` names it in errors."""
    return _parse_records(enumerate(csv_rows(text, path), start=1), path, n_features)


def _parse_records(records, path: str | None, n_features: int | None) -> EsfTable:
    records = iter(records)
    first = next(records, None)
    if first is None:
        raise DataFormatError(path, "the file is empty")
    header = [c.strip() for c in first[1]]
    if not header or header[0] != "Object":
        raise DataFormatError(path, "the first column must be 'Object'", line=1)
    has_label = len(header) > 1 and header[1] == "Label"
    first_feature = 2 if has_label else 1
    feature_names = header[first_feature:]
    for i, name in enumerate(feature_names):
        if name != f"Feature{i + 1}":
            raise DataFormatError(path, f"column {first_feature + i + 1} is {name[:40]!r}, "
                                        f"expected 'Feature{i + 1}'", line=1)
    if n_features is not None and len(feature_names) != n_features:
        raise DataFormatError(path, f"{len(feature_names)} feature columns, expected "
                                    f"{n_features}", line=1)

    objects: list[str] = []
    labels: list[int] = []
    features: list[np.ndarray] = []
    for lineno, row in records:
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            raise DataFormatError(path, f"the row has {len(row)} columns, the header "
                                        f"{len(header)}", line=lineno)
        name = from_spreadsheet_safe(row[0].strip())
        if not name:
            raise DataFormatError(path, "empty object name", line=lineno, field="Object")
        objects.append(name)
        if has_label:
            if row[1].strip() not in ("0", "1"):
                raise DataFormatError(path, f"label must be 0 or 1, not {row[1][:20]!r}",
                                      line=lineno, field="Label")
            labels.append(int(row[1]))
        cells = row[first_feature:]
        try:
            values = np.array([float(v) for v in cells], dtype=np.float64)
        except ValueError:
            col = next(i for i, v in enumerate(cells) if not _is_float(v))
            raise DataFormatError(path, f"not a number: {cells[col][:40]!r}",
                                  line=lineno, field=f"Feature{col + 1}") from None
        if not np.isfinite(values).all():
            col = int(np.flatnonzero(~np.isfinite(values))[0])
            raise DataFormatError(path, "non-finite value", line=lineno,
                                  field=f"Feature{col + 1}")
        features.append(values)
    if not objects:
        raise DataFormatError(path, "the table has no rows")
    return EsfTable(
        objects=objects,
        features=np.vstack(features).reshape(len(objects), -1),
        labels=np.asarray(labels, dtype=np.int64) if has_label else None,
    )


def write_esf_csv(path: str | os.PathLike, objects: list[str], features: np.ndarray,
                  labels: np.ndarray | None = None) -> None:
    """Write an ESF table in the authors' layout, atomically (a temporary file, then rename)."""
    features = np.asarray(features)
    if features.ndim != 2 or features.shape[0] != len(objects):
        raise ValueError(f"features must be (len(objects), d), got {features.shape}")
    path = os.fspath(path)
    header = ["Object"] + (["Label"] if labels is not None else []) + \
        [f"Feature{i}" for i in range(1, features.shape[1] + 1)]
    buffer = io.StringIO(newline="")
    writer = csv.writer(buffer)
    writer.writerow(header)
    for i, name in enumerate(objects):
        label = [int(labels[i])] if labels is not None else []
        # str of a numpy scalar is the shortest text that reads back to the same value
        # in the array's own precision (float32 ESF: '0.00178106').
        writer.writerow([spreadsheet_safe(name), *label, *(str(v) for v in features[i])])
    text = buffer.getvalue()
    # A name that looks like a UTF-7 escape run ("+AF8-") would make the reader's "auto"
    # decoding take the file for UTF-7: a byte-order mark says it is UTF-8.
    mark = codecs.BOM_UTF8 if any(_UTF7_RUN.search(name) for name in objects) else b""
    write_atomically(path, mark + text.encode("utf-8"))


def _decode(raw: bytes, encoding: str, path: str) -> str:
    if encoding not in ("auto", "utf-8", "utf-7"):
        raise ValueError(f"encoding must be 'auto', 'utf-8' or 'utf-7', not {encoding!r}")
    if encoding == "utf-7":
        try:
            return codecs.decode(raw, "utf-7")
        except UnicodeDecodeError as exc:
            raise DataFormatError(path, f"not valid UTF-7 ({exc.reason})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataFormatError(path, f"not UTF-8 text (byte {exc.start})") from None
    if raw.startswith(codecs.BOM_UTF8):
        return text                       # marked as UTF-8: never taken for UTF-7
    if encoding == "auto" and _UTF7_RUN.search(text):
        try:
            decoded = codecs.decode(raw, "utf-7")
        except UnicodeDecodeError:
            return text
        if decoded.isascii():
            return decoded
    return text


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
