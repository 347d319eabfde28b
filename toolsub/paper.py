"""The paper's numbers, read from ``toolsub/resources/paper_numbers.csv`` (the only place
they are typed).

>>> paper_number("exp1", "dual", "accuracy")        # 0.81
>>> paper_number("exp3", "combined", "rank")        # 3.0
>>> paper_number("exp2", "simple", "accuracy")      # None: the paper gives no number
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources

from toolsub.io.text import read_commented_csv

PAPER_FILE = "paper_numbers.csv"


@lru_cache(maxsize=1)
def paper_numbers() -> dict[tuple[str, str, str], float]:
    """Every number: ``(experiment, what, metric) -> value``."""
    rows = read_commented_csv(_text())
    return {(r["experiment"], r["what"], r["metric"]): float(r["value"]) for r in rows}


def paper_number(experiment: str, what: str, metric: str) -> float | None:
    """The paper's value, or None when its text gives none."""
    return paper_numbers().get((experiment, what, metric))


@lru_cache(maxsize=1)
def paper_names() -> dict[tuple[str, str], str]:
    """The paper's own name for each thing it gives a number for: ``(experiment, what)``."""
    return {(r["experiment"], r["what"]): r["name"] for r in read_commented_csv(_text())}


def _text() -> str:
    return resources.files("toolsub.resources").joinpath(PAPER_FILE).read_text(encoding="utf-8")
