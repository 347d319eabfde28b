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

from toolsub.errors import DataFormatError, DataProblems, UnknownActionError
from toolsub.io.names import name_problem
from toolsub.io.text import uncommented_lines


@dataclass(frozen=True)
class ActionTable:
    """Actions (rows) x materials (columns): ``suits[action]`` is the set of suitable materials."""

    actions: tuple[str, ...]
    materials: tuple[str, ...]
    suits: dict[str, frozenset[str]]
    #: Actions whose row could not be read whole (the data check's table of a file with
    #: problems): known by name, their suitable materials not.
    uncertain: frozenset[str] = frozenset()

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
    """Read an action x material table (CSV, ``#`` comment lines, 0/1 cells; None: the
    paper's): a :class:`~toolsub.errors.DataProblems` lists every problem of the file."""
    if path is None:
        text = resources.files("toolsub.resources").joinpath("action_materials.csv").read_text()
        return _table_of(list(csv.reader(line for _, line in uncommented_lines(text))),
                         "toolsub/resources/action_materials.csv", strict=True)
    table, problems = read_action_table(path)
    if problems:
        raise DataProblems(problems)
    return table


def read_action_table(path: str | os.PathLike) -> tuple[ActionTable | None,
                                                        list[DataFormatError]]:
    """``(table, problems)`` of the action table at ``path``, read by the data set's one
    table reader (:func:`toolsub.io.tables.table_rows`): every problem of every line, and
    the table of what could be read (None when the header itself is wrong), in which an
    action whose row has a bad cell still appears (suited by its good cells), so that the
    other tables of a data set are checked against the names the user meant."""
    from toolsub.io.tables import table_rows

    source, problems, unread = os.fspath(path), [], set()
    rows = list(table_rows(source, problems, skipped_names=unread))
    table = _table_of(rows, source, problems=problems, unread=unread) if rows else None
    if not rows and not problems:
        problems.append(DataFormatError(source, "the table is empty: it needs a header "
                                                "action,<material>,... and a row per action"))
    return table, problems


def _table_of(rows, source: str, problems: list | None = None, strict: bool = False,
              unread: set[str] = frozenset()) -> ActionTable | None:
    """The table of ``rows`` (``(line, cells)``, or cells alone for the package's own file),
    every problem appended to ``problems`` (``strict``: raised, for the package's table);
    ``unread``: the first cells of lines that could not be read, taken as uncertain actions."""
    problems = [] if problems is None else problems
    numbered = [row if isinstance(row, tuple) else (n, row) for n, row in
                enumerate(rows, start=1)]
    (header_line, header), body = numbered[0], numbered[1:]
    columns = [c.strip().lower() for c in header]
    if columns[0] != "action" or len(columns) < 2:
        problems.append(DataFormatError(source, "the header must be 'action,<material>,...'",
                                        line=header_line))
        return _raised(problems) if strict else None
    materials = []
    for column, material in enumerate(columns[1:], start=2):
        problem = name_problem(material, "material")
        if problem is None and material in materials:
            problem = f"material {material!r} heads two columns: each material once"
        if problem:
            problems.append(DataFormatError(source, f"column {column} of the header: "
                                                    f"{problem}", line=header_line))
        materials.append(material)
    suits: dict[str, frozenset[str]] = {}
    first: dict[str, int] = {}
    uncertain = {a.lower() for a in unread if name_problem(a.lower(), "action") is None}
    for lineno, row in body:
        cells = [c.strip() for c in row]
        action = cells[0].lower()
        problem = name_problem(action, "action")
        if problem is None and action in first:
            problem = f"action {action!r} appears twice (also line {first[action]})"
        cells_right = len(cells) == len(columns) and all(c in ("0", "1") for c in cells[1:])
        if len(cells) != len(columns):
            problems.append(DataFormatError(source, f"{len(cells)} cells, the header has "
                                                    f"{len(columns)}", line=lineno))
        elif not cells_right:
            shown = ", ".join(f"{m}: {c!r}" for m, c in zip(materials, cells[1:])
                              if c not in ("0", "1"))
            problems.append(DataFormatError(source, f"cells must be 0 or 1 ({shown})",
                                            line=lineno))
        if problem:
            problems.append(DataFormatError(source, problem, line=lineno, field="action"))
            continue
        if cells_right:
            uncertain.discard(action)
        else:
            uncertain.add(action)
        first[action] = lineno
        suits[action] = frozenset(m for m, c in zip(materials, cells[1:]) if c == "1")
    if not suits and not problems:
        problems.append(DataFormatError(source, "the table names no action: add a row "
                                                "<action>,<0 or 1 per material>"))
    if strict and problems:
        _raised(problems)
    for action in sorted(uncertain - set(suits)):
        suits[action] = frozenset()
    return ActionTable(actions=tuple(suits), materials=tuple(materials), suits=suits,
                       uncertain=frozenset(uncertain & set(suits)))


def _raised(problems):
    raise DataProblems(problems)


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
