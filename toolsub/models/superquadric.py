"""The superquadric baseline's scorer: a vote of nearest neighbours among two-part SQ models.

>>> from toolsub.features.superquadrics import fit_tool
>>> X = np.stack([fit_tool(points).features for points in clouds])
>>> scorer = SuperquadricNeighbourVoteScorer().fit(X, y)
>>> scorer.score(X_new)

Why nearest neighbours: a few dozen to a few hundred tools per action, a 14-dimensional
parameter vector, and classes that are unions of tool families (a spatula and a pan both flip)
rule out one Gaussian per class, and leave too little data to train a network. A k-nearest
neighbour vote on standardised vectors needs no training, follows any class shape, and its
smoothed vote ``(suitable neighbours + 1/2) / (k + 1)`` is a probability-like score in (0, 1)
that ranks candidates. Abelha et al. matched candidate SQ parameters to the canonical tools' ones;
this is the same idea with the labelled training tools as the canonical set.
"""

from __future__ import annotations

import numpy as np

from toolsub.models.base import Scorer
from toolsub.models.scaler import fit_standardiser


class SuperquadricNeighbourVoteScorer(Scorer):
    """The smoothed vote of the ``k`` nearest training tools (standardised parameters):
    ``(suitable neighbours + 1/2) / (k + 1)``. Saved as kind ``"superquadric"``."""

    kind = "superquadric"

    def __init__(self, k: int = 5, random_state: int = 0, feature_kind: str | None = None):
        self.k = k
        self.random_state = random_state  # unused: the vote is deterministic; kept for clones
        self.feature_kind = feature_kind

    def fit(self, X, y, groups=None) -> SuperquadricNeighbourVoteScorer:
        X, y = self._training_data(X, y)
        self.scaler_ = fit_standardiser(X)
        self.examples_ = self.scaler_.transform(X)
        self.labels_ = np.asarray(y).astype(int)
        return self

    def suitability(self, X) -> np.ndarray:
        X = self.scaler_.transform(self._check_input(X))
        k = max(1, min(int(self.k), len(self.labels_)))
        distances = ((X[:, None, :] - self.examples_[None, :, :]) ** 2).sum(axis=2)
        nearest = np.argsort(distances, axis=1, kind="stable")[:, :k]
        votes = self.labels_[nearest].sum(axis=1)
        return (votes + 0.5) / (k + 1)

    def _arrays(self):
        return {"examples": self.examples_, "labels": self.labels_}, {}

    def _restore(self, arrays, meta) -> None:
        self.examples_ = arrays["examples"]
        self.labels_ = arrays["labels"]
        if self.examples_.ndim != 2 or self.examples_.shape[1] != len(self.scaler_.mean) or \
                self.labels_.shape != (len(self.examples_),) or len(self.labels_) == 0:
            raise ValueError("the stored examples do not match the scaler or the labels")
