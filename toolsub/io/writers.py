"""The results' writers: a table as CSV and a record as JSON, each written atomically.

>>> write_frame(frame, out / "scores.csv")     # floats with 6 significant digits
>>> write_json({"seed": 0}, out / "run.json")  # sorted keys, one space of indent

Both write the same bytes for the same content, so the same seed gives the same files.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import pandas as pd

from toolsub.io.files import write_atomically
from toolsub.io.text import spreadsheet_safe


def write_frame(frame: pd.DataFrame, path: Path) -> None:
    """A results CSV, written atomically, floats with 6 significant digits (so the same seed
    gives the same file byte for byte); a text cell that a spreadsheet would run as a formula
    (a name starting with ``=``) is written as text (:func:`~toolsub.io.text.spreadsheet_safe`)."""
    text = [c for c in frame.columns if pd.api.types.is_object_dtype(frame[c])
            or pd.api.types.is_string_dtype(frame[c])]
    if text:
        frame = frame.assign(**{c: frame[c].map(_safe_cell) for c in text})
    buffer = io.StringIO()
    frame.to_csv(buffer, index=False, float_format="%.6g")
    write_atomically(path, buffer.getvalue().encode())


def _safe_cell(value):
    return spreadsheet_safe(value) if isinstance(value, str) else value


def write_json(data: dict, path: Path) -> None:
    """``data`` as JSON (sorted keys; anything JSON cannot hold written as its text)."""
    write_atomically(path, (json.dumps(data, indent=1, sort_keys=True, default=str) + "\n")
                     .encode())
