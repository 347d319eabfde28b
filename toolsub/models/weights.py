"""Row weights that count objects, not rows: for scorers fitted on objects and their views.

>>> weight, objects = object_weights(y, groups, len(X))
>>> scaler = weighted_standardiser(X, weight)

A training object may come with many simulated views and another with none; fitted on rows,
the first would weigh many times more. Here each object's rows share one weight, the objects
of a label weigh alike, and each label holds half of the total (an action's suitable tools
are a minority, so each of them weighs more than an unsuitable one).
"""

from __future__ import annotations

import numpy as np

from toolsub.models.scaler import Standardiser


def object_weights(y, groups, rows: int) -> tuple[np.ndarray, int]:
    """``(weight per row, number of objects)``: see the module text. ``groups`` names each
    row's object (None: every row its own); the weights of each label sum to 1."""
    y = np.asarray(y)
    groups = np.arange(rows) if groups is None else np.asarray(groups).astype(str)
    if len(groups) != rows:
        raise ValueError(f"{len(groups)} groups for {rows} rows")
    _, owner, rows_of = np.unique(groups, return_inverse=True, return_counts=True)
    weight = 1.0 / rows_of[owner]
    for label in (0, 1):
        weight[y == label] /= weight[y == label].sum()
    return weight, len(rows_of)


def weighted_standardiser(X: np.ndarray, weight: np.ndarray) -> Standardiser:
    """The standardiser of ``X`` under row weights (so an object's number of views moves
    nothing); features of no spread keep scale 1."""
    mean = weight @ X / weight.sum()
    scale = np.sqrt(weight @ (X - mean) ** 2 / weight.sum())
    scale[scale == 0] = 1.0
    return Standardiser(mean=mean, scale=scale)
