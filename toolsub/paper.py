"""The paper's numbers, read from ``toolsub/resources/paper_numbers.csv`` (the only place
they are typed).

>>> paper_number("exp1", "dual", "accuracy")        # 0.81
>>> paper_number("exp3", "combined", "rank")        # 3.0
>>> paper_number("exp2", "simple", "accuracy")      # None: the paper gives no number
"""

from __future__ import annotations

import csv
from functools import lru_cache
from importlib import resources

PAPER_FILE = "paper_numbers.csv"


@lru_cache(maxsize=1)
def paper_numbers() -> dict[tuple[str, str, str], float]:
    """Every number: ``(experiment, what, metric) -> value``."""
    with resources.files("toolsub.resources").joinpath(PAPER_FILE).open(encoding="utf-8") as fh:
        rows = csv.DictReader(line for line in fh if not line.startswith("#"))
        return {(r["experiment"], r["what"], r["metric"]): float(r["value"]) for r in rows}


def paper_number(experiment: str, what: str, metric: str) -> float | None:
    """The paper's value, or None when its text gives none."""
    return paper_numbers().get((experiment, what, metric))


@lru_cache(maxsize=1)
def paper_names() -> dict[tuple[str, str], str]:
    """The paper's own name for each thing it gives a number for: ``(experiment, what)``."""
    with resources.files("toolsub.resources").joinpath(PAPER_FILE).open(encoding="utf-8") as fh:
        rows = csv.DictReader(line for line in fh if not line.startswith("#"))
        return {(r["experiment"], r["what"]): r["name"] for r in rows}
