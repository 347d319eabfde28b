"""The actions and which materials suit each, loaded from one data file.

>>> from toolsub import actions
>>> actions.ACTIONS
('cut', 'flip', 'hit', 'poke', 'rake', 'scoop')
>>> actions.suitable_materials("hit")
frozenset({'metal', 'wood'})
>>> actions.MODALITIES
('shape', 'material')

The table lives in ``toolsub/resources/action_materials.csv`` (the paper's Fig. 4). A user with
other actions or materials passes their own file to :func:`load_action_table`.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Collection, Iterable
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from toolsub.errors import DataFormatError, UnknownActionError
from toolsub.io.text import uncommented_lines


@dataclass(frozen=True)
class ActionTable:
    """Actions (rows) x materials (columns): ``suits[action]`` is the set of suitable materials."""

    actions: tuple[str, ...]
    materials: tuple[str, ...]
    suits: dict[str, frozenset[str]]

    def check(self, action: str) -> str:
        """Return ``action`` normalised (stripped, lower case), or raise UnknownActionError."""
        name = action.strip().lower()
        if name not in self.suits:
            raise UnknownActionError(
                f"unknown action {action!r}: the known actions are {', '.join(self.actions)}")
        return name

    def suitable(self, action: str, material: str) -> bool:
        """Whether ``material`` suits ``action`` (an unknown action is an UnknownActionError).

        >>> default_table().suitable("hit", "wood")
        True
        """
        return material in self.suits[self.check(action)]

    def labels(self, action: str, materials: Iterable[str]) -> np.ndarray:
        """The 0/1 suitability of each of ``materials`` for ``action``: the ``y`` a scorer of
        ``action`` is fitted on (``labels(...).astype(bool)`` is a mask of the suitable ones).

        >>> default_table().labels("hit", ["wood", "foam", "metal"])
        array([1, 0, 1])
        """
        return suitability_labels(materials, self.suits[self.check(action)])

    def to_meta(self) -> dict:
        """The table as JSON-ready values (a fitted classifier's manifest keeps its table)."""
        return {"actions": list(self.actions), "materials": list(self.materials),
                "suits": {a: sorted(self.suits[a]) for a in self.actions}}

    @classmethod
    def from_meta(cls, meta: dict) -> ActionTable:
        """The table :meth:`to_meta` wrote."""
        return cls(actions=tuple(meta["actions"]), materials=tuple(meta["materials"]),
                   suits={a: frozenset(meta["suits"][a]) for a in meta["actions"]})


def suitability_labels(materials: Iterable[str], suitable: Collection[str]) -> np.ndarray:
    """1 for each of ``materials`` in ``suitable``, else 0 (ints). For an action of a table use
    :meth:`ActionTable.labels`; this is for a set of suitable materials given directly
    (``toolsub train --materials``).

    >>> suitability_labels(["wood", "glass"], {"glass"})
    array([0, 1])
    """
    return np.isin(np.asarray(list(materials), dtype=str), list(suitable)).astype(int)


def load_action_table(path: str | os.PathLike | None = None) -> ActionTable:
    """Read an action x material table (CSV, ``#`` comment lines, 0/1 cells)."""
    if path is None:
        text = resources.files("toolsub.resources").joinpath("action_materials.csv").read_text()
        source = "toolsub/resources/action_materials.csv"
    else:
        source = os.fspath(path)
        try:
            with open(source, encoding="utf-8") as fh:
                text = fh.read()
        except OSError as exc:
            raise DataFormatError(source, f"cannot read the file ({exc.strerror or exc})") \
                from None
    lines = uncommented_lines(text)
    if not lines:
        raise DataFormatError(source, "the table is empty")
    header_line, header = lines[0]
    columns = [c.strip().lower() for c in next(csv.reader([header]))]
    if columns[0] != "action" or len(columns) < 2:
        raise DataFormatError(source, "the header must be 'action,<material>,...'",
                              line=header_line)
    materials = tuple(columns[1:])
    suits: dict[str, frozenset[str]] = {}
    for lineno, line in lines[1:]:
        cells = [c.strip() for c in next(csv.reader([line]))]
        if len(cells) != len(columns):
            raise DataFormatError(source, f"{len(cells)} cells, the header has {len(columns)}",
                                  line=lineno)
        if any(c not in ("0", "1") for c in cells[1:]):
            raise DataFormatError(source, "cells must be 0 or 1", line=lineno)
        action = cells[0].lower()
        if action in suits:
            raise DataFormatError(source, f"action {action!r} appears twice", line=lineno)
        suits[action] = frozenset(m for m, c in zip(materials, cells[1:]) if c == "1")
    return ActionTable(actions=tuple(suits), materials=materials, suits=suits)


@lru_cache(maxsize=1)
def default_table() -> ActionTable:
    """The paper's table, read once."""
    return load_action_table()


def suitable_materials(action: str) -> frozenset[str]:
    """The materials that suit ``action`` in the paper's table."""
    table = default_table()
    return table.suits[table.check(action)]


def check_action(action: str) -> str:
    """Normalise ``action`` or raise :class:`UnknownActionError` listing the known ones."""
    return default_table().check(action)


ACTIONS: tuple[str, ...] = default_table().actions
MATERIALS: tuple[str, ...] = default_table().materials
#: What a candidate is judged on; each action has a scorer per modality.
MODALITIES: tuple[str, ...] = ("shape", "material")
