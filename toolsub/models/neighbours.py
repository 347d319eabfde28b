"""Nearest-neighbour voting over training objects and their views: a scorer with no training.

>>> scorer = NeighbourScorer(k=3).fit(X, y, groups=objects)   # rows of objects and their views
>>> scorer.score(X_new)                                      # (n,) in (0, 1)

Each training object is represented by all its rows (the complete cloud and its simulated
views, standardised); a query's distance to an object is its distance to the object's nearest
row, so a single real view is matched against the training view that looks most like it. The
score compares the ``k`` nearest suitable objects with the ``k`` nearest unsuitable ones:
``d_unsuitable / (d_suitable + d_unsuitable)`` (mean Euclidean distances), 0.5 where both are
as near, towards 1 where suitable objects are nearer. Unlike a vote count it is continuous, so
ten candidates seldom tie. Without ``groups`` every row is an object of its own.
"""

from __future__ import annotations

import numpy as np

from toolsub.models.base import Scorer
from toolsub.models.scaler import fit_standardiser


class NeighbourScorer(Scorer):
    kind = "neighbours"

    def __init__(self, k: int = 3, random_state: int = 0, feature_kind: str | None = None):
        self.k = k
        self.random_state = random_state  # unused: the score is deterministic; kept for clones
        self.feature_kind = feature_kind

    def fit(self, X, y, groups=None) -> NeighbourScorer:
        _check_k(self.k)
        X, y = self._training_data(X, y)
        groups = np.arange(len(X)) if groups is None else np.asarray(groups)
        if len(groups) != len(X):
            raise ValueError(f"{len(groups)} groups for {len(X)} rows")
        _, owner = np.unique(groups.astype(str), return_inverse=True)
        labels = np.zeros(owner.max() + 1, dtype=int)
        labels[owner] = np.asarray(y).astype(int)
        if not np.array_equal(labels[owner], np.asarray(y).astype(int)):
            raise ValueError("the rows of one object carry different labels")
        if len(set(labels)) < 2:
            raise ValueError("nearest-neighbour voting needs suitable and unsuitable objects")
        self.scaler_ = fit_standardiser(X)
        self.examples_ = self.scaler_.transform(X)
        self.owner_ = owner.astype(np.int64)
        self.labels_ = labels
        return self

    def suitability(self, X) -> np.ndarray:
        X = self.scaler_.transform(self._check_input(X))
        n_objects = len(self.labels_)
        out = np.empty(len(X))
        for start in range(0, len(X), 64):  # bounded memory: 64 queries x all rows at once
            block = X[start:start + 64]
            rows = np.sqrt(np.maximum(
                (block ** 2).sum(1)[:, None] - 2 * block @ self.examples_.T +
                (self.examples_ ** 2).sum(1)[None, :], 0.0))
            nearest = np.full((len(block), n_objects), np.inf)
            np.minimum.at(nearest, (slice(None), self.owner_), rows)
            out[start:start + 64] = self._ratio(nearest)
        return out

    def _ratio(self, distances: np.ndarray) -> np.ndarray:
        k = int(self.k)

        def mean_nearest(columns):
            part = np.sort(distances[:, columns], axis=1)
            return part[:, :min(k, part.shape[1])].mean(axis=1)

        good = mean_nearest(self.labels_ == 1)
        bad = mean_nearest(self.labels_ == 0)
        total = good + bad
        return np.where(total > 0, bad / np.where(total > 0, total, 1.0), 0.5)

    def _arrays(self):
        return {"examples": self.examples_, "owner": self.owner_, "labels": self.labels_}, {}

    def _restore(self, arrays, meta) -> None:
        _check_k(self.k)
        examples, owner, labels = arrays["examples"], arrays["owner"], arrays["labels"]
        if owner.dtype.kind not in "iu" or labels.dtype.kind not in "iu":
            raise ValueError("the stored owners and labels must be whole numbers")
        if examples.ndim != 2 or examples.shape[1] != len(self.scaler_.mean) or \
                owner.shape != (len(examples),) or labels.ndim != 1 or len(labels) == 0 or \
                owner.min(initial=0) < 0 or owner.max(initial=0) >= len(labels):
            raise ValueError("the stored examples do not match the scaler, owners or labels")
        if set(np.unique(labels)) != {0, 1}:
            raise ValueError("the stored labels must hold suitable (1) and unsuitable (0) "
                             "objects, and nothing else")
        if np.bincount(owner, minlength=len(labels)).min() == 0:
            raise ValueError("a stored object owns no example row")
        self.examples_, self.owner_, self.labels_ = examples, owner.astype(np.int64), \
            labels.astype(int)


def _check_k(k) -> None:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= 1000:
        raise ValueError(f"k must be a whole number from 1 to 1000, not {k!r}")
