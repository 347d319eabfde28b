"""What a material classifier turned into an action score shares, whatever it is built on.

A subclass has ``action`` and ``table`` parameters, checks its fit's rows with
``_material_rows``, and provides ``probabilities(X)`` (columns in ``materials_`` order),
``materials_`` and ``suits_`` (which of ``materials_`` suit ``action_``); this mixin
turns them into the scorer's decisions, and retargets one fit to another action:

>>> clf.for_action("hit").score(X)    # the same fit, scored for "hit"

A ``table`` of None means the paper's table, here and in the functions that score material
predictions (:func:`table_or_default`).
"""

from __future__ import annotations

import copy

import numpy as np


def table_or_default(table):
    """``table``, or the paper's action table when it is None.

    The one place where a material classifier, or a function scoring its predictions
    (:func:`toolsub.models.chemometric.choose_chemometric`, ``accuracies``), falls back to the
    paper's table. A saved scorer's parameters leave the table out, so a scorer loaded from a
    file that records none (every chemometric scorer) is read under the paper's table; a
    multiclass scorer records the table it was fitted under and is read under that one.
    """
    from toolsub.actions import default_table

    return table if table is not None else default_table()


class MaterialClassifierMixin:
    def _table(self):
        return table_or_default(self.table)

    def _material_rows(self, X, y, materials):
        """``(X, materials)`` of a fit, checked against each other and the action table (``y``,
        if given, must be the materials' suitability); sets ``action_``."""
        table = self._table()
        self.action_ = table.check(self.action)
        materials = np.asarray(materials, dtype=str)
        suits = table.labels(self.action_, materials)
        if y is not None and not np.array_equal(np.asarray(y).astype(int), suits):
            raise ValueError(f"y disagrees with the suitability of the materials for "
                             f"{self.action_!r} in the action table")
        X, _ = self._training_data(X, suits)
        if len(materials) != len(X):
            raise ValueError(f"{len(materials)} materials for {len(X)} rows")
        unknown = sorted(set(materials) - set(table.materials))
        if unknown:
            raise ValueError(f"materials not in the action table: {unknown}")
        return X, materials

    def for_action(self, action: str):
        """The same fitted classifier scoring ``action`` (one fit serves every action)."""
        self._check_fitted()
        table = self._table()
        other = copy.copy(self)
        other.action = action
        other.action_ = table.check(action)
        other.suits_ = table.labels(other.action_, self.materials_).astype(bool)
        return other

    def predict_material(self, X) -> list[str]:
        """The most probable material of each row."""
        return [self.materials_[i] for i in self.probabilities(X).argmax(axis=1)]

    def suitability(self, X) -> np.ndarray:
        """The probability mass of the materials that suit the action."""
        return self.probabilities(X)[:, self.suits_].sum(axis=1)

    def predict(self, X, threshold: float | None = None) -> np.ndarray:
        """Whether the most probable material suits the action (``threshold``: use the score
        instead)."""
        if threshold is not None:
            return (self.suitability(X) >= threshold).astype(int)
        return self.suits_[self.probabilities(X).argmax(axis=1)].astype(int)
