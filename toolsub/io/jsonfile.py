"""Reading JSON that someone else may have written: bounded in size, depth and numbers.

>>> manifest = read_json("models/manifest.json")     # dict, list, str, int, float, ...
>>> meta = loads_bounded(text, "model.npz")

A document larger than ``JSON_MAX_BYTES`` or nested deeper than ``JSON_MAX_DEPTH`` is refused
before it is parsed (Python's parser would recurse until RecursionError); ``NaN``,
``Infinity`` and numbers beyond float range (``1e400``) or whole numbers of more than
``JSON_MAX_INT_DIGITS`` digits (``10**400``, which float() cannot take) are refused while it is
parsed. A path that is not a regular file (a FIFO, a link to ``/dev/zero``) is refused before
it is opened. Every refusal is a :class:`~toolsub.errors.DataFormatError` naming the source.
"""

from __future__ import annotations

import json
import os
import re

import numpy as np

from toolsub.errors import DataFormatError
from toolsub.io.limits import JSON_MAX_BYTES, JSON_MAX_DEPTH
from toolsub.io.text import checked_size

#: Whole numbers in a document may have at most this many digits (int64 has 19).
JSON_MAX_INT_DIGITS = 19


class _Refused(ValueError):
    pass


def _no_constant(name: str):
    raise _Refused(f"{name} is not a number a toolsub file may hold")


def depth(text: str) -> int:
    """How deep ``text``'s arrays and objects nest (brackets inside strings skipped), found
    without parsing it (vectorised: a quote is a string's edge unless an odd run of
    backslashes precedes it)."""
    if text.count("[") + text.count("{") <= JSON_MAX_DEPTH:
        return text.count("[") + text.count("{")      # an upper bound, and small
    codes = np.frombuffer(text.encode("utf-8", "surrogatepass"), np.uint8)
    quotes = np.flatnonzero(codes == ord('"')).astype(np.int32)
    if "\\" in text and len(quotes):
        backslash = codes == ord("\\")
        index = np.arange(len(codes), dtype=np.int32)
        last_other = np.maximum.accumulate(np.where(backslash, -1, index).astype(np.int32))
        before = np.maximum(quotes - 1, 0)
        run = np.where(quotes > 0, before - last_other[before], 0)
        quotes = quotes[run % 2 == 0]
    steps = np.zeros(len(codes), np.int8)
    steps[(codes == ord("[")) | (codes == ord("{"))] = 1
    steps[(codes == ord("]")) | (codes == ord("}"))] = -1
    edges = np.zeros(len(codes) + 1, np.int8)
    edges[quotes] = 1
    inside = (np.cumsum(edges[:-1], dtype=np.int32) & 1).astype(bool)
    steps[inside] = 0
    return int(np.cumsum(steps, dtype=np.int32).max(initial=0))


_SUSPECT_NUMBER = re.compile(r"\d{%d,}|[eE][+-]?0*\d{3,}" % (JSON_MAX_INT_DIGITS + 1))


def _check_numbers(value, where: str = "") -> None:
    """Refuse floats beyond double range (``1e400`` parses as inf) and whole numbers of more
    than ``JSON_MAX_INT_DIGITS`` digits (``10**400``, which float() cannot take)."""
    stack = [value]
    while stack:
        item = stack.pop()
        if isinstance(item, dict):
            stack.extend(item.values())
        elif isinstance(item, list):
            stack.extend(item)
        elif isinstance(item, float):
            if not np.isfinite(item):
                raise _Refused("a number beyond double precision's range")
        elif isinstance(item, int) and not isinstance(item, bool):
            if abs(item) >= 10 ** JSON_MAX_INT_DIGITS:
                raise _Refused(f"a whole number of more than {JSON_MAX_INT_DIGITS} digits")


def loads_bounded(text: str | bytes, source: str | os.PathLike | None = None):
    """``json.loads`` within this module's bounds; a DataFormatError naming ``source``."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise DataFormatError(source, f"not UTF-8 JSON (byte {exc.start})") from None
    if len(text) > JSON_MAX_BYTES:
        raise DataFormatError(source, f"{len(text):,} characters of JSON: more than the "
                                      f"{JSON_MAX_BYTES:,} a toolsub file may hold")
    levels = depth(text)
    if levels > JSON_MAX_DEPTH:
        raise DataFormatError(source, f"JSON nested {levels:,} levels deep: more than the "
                                      f"{JSON_MAX_DEPTH} a toolsub file may have")
    try:
        value = json.loads(text, parse_constant=_no_constant)
        if _SUSPECT_NUMBER.search(text):     # only then can a number be out of range
            _check_numbers(value)
        return value
    except _Refused as exc:
        raise DataFormatError(source, f"corrupt JSON ({exc})") from None
    except (ValueError, RecursionError) as exc:
        raise DataFormatError(source, f"not valid JSON ({str(exc)[:200]})") from None


def read_json(path: str | os.PathLike, max_bytes: int = JSON_MAX_BYTES):
    """The JSON document in the regular file ``path``, within this module's bounds."""
    path = os.fspath(path)
    checked_size(path, max_bytes, kind="JSON file", holder="a JSON file")
    try:
        with open(path, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise DataFormatError(path, f"cannot read the file ({exc.strerror or exc})") from None
    if len(data) > max_bytes:
        raise DataFormatError(path, f"more than the {max_bytes:,} bytes a JSON file may have")
    return loads_bounded(data, path)
