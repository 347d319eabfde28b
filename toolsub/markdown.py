"""Markdown tables as the report, the results page and the studies write them: text columns
first, left-aligned, then number columns, right-aligned.

>>> table_head(["source"], ["cut", "scoop"])
['| source | cut | scoop |', '|---|---:|---:|']
>>> table_row(["dual", "50.0 %", "25.0 %"])
'| dual | 50.0 % | 25.0 % |'
>>> percent(0.5), percent(None)
('50.0 %', '-')
"""

from __future__ import annotations

from typing import Iterable, Sequence

import pandas as pd


def percent(value) -> str:
    """A share as a table shows it (``0.5`` -> ``50.0 %``); ``-`` for a missing value."""
    return "-" if value is None or pd.isna(value) else f"{100 * float(value):.1f} %"


def table_row(cells: Iterable[object]) -> str:
    """One row of a table: its cells between bars."""
    return "| " + " | ".join(str(c) for c in cells) + " |"


def table_head(text: Sequence[str], numbers: Sequence[str]) -> list[str]:
    """A table's header and alignment lines: ``text`` columns left, ``numbers`` right."""
    return [table_row([*text, *numbers]), "|" + "---|" * len(text) + "---:|" * len(numbers)]
