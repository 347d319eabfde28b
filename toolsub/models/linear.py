"""A linear scorer: L2-regularised logistic regression on standardised features.

>>> scorer = LinearScorer(C=1.0).fit(X, y, groups=objects)   # rows of objects and their views
>>> scorer.score(X_new)                                      # (n,) in [0, 1]
>>> scorer.weights()                                         # {feature index: weight}

Meant for a few interpretable features (the functional cues of
:mod:`toolsub.features.cues`): its weights say which cue speaks for an action. The objects of
a label weigh alike, however many rows (views) each has, and the two labels weigh the same in
all; the standardisation uses the same weights (:mod:`toolsub.models.weights`). Fitted by scikit-learn (lbfgs, deterministic); saved as its coefficients, so
no pickle.
"""

from __future__ import annotations

import numpy as np

from toolsub.models.base import Scorer
from toolsub.models.validation import check_C
from toolsub.models.weights import object_weights, weighted_standardiser


class LinearScorer(Scorer):
    kind = "linear"

    def __init__(self, C: float = 1.0, random_state: int = 0, feature_kind: str | None = None):
        self.C = C
        self.random_state = random_state  # unused: lbfgs is deterministic; kept for clones
        self.feature_kind = feature_kind

    def fit(self, X, y, groups=None) -> LinearScorer:
        from sklearn.linear_model import LogisticRegression

        check_C(self.C)
        X, y = self._training_data(X, y)
        if len(set(y)) < 2:
            raise ValueError("a linear scorer needs suitable and unsuitable examples")
        weight, objects = object_weights(y, groups, len(X))
        self.scaler_ = weighted_standardiser(X, weight)
        model = LogisticRegression(C=float(self.C), max_iter=1000)
        # The weights sum to the number of objects, so that C means the same whatever the
        # number of views (a row repeated counts once).
        model.fit(self.scaler_.transform(X), y, sample_weight=weight * objects / 2)
        self.coef_ = model.coef_[0].astype(np.float64)
        self.intercept_ = float(model.intercept_[0])
        return self

    def suitability(self, X) -> np.ndarray:
        X = self.scaler_.transform(self._check_input(X))
        # A sum per row, not a matrix product: the same row scores the same in any batch.
        from scipy.special import expit

        return expit((X * self.coef_).sum(axis=1) + self.intercept_)

    def weights(self) -> dict[int, float]:
        """The weight of each (standardised) feature, by column index."""
        self._check_fitted()
        return {i: float(w) for i, w in enumerate(self.coef_)}

    def _arrays(self):
        return {"coef": self.coef_, "intercept": np.array([self.intercept_])}, {}

    def _restore(self, arrays, meta) -> None:
        check_C(self.C)
        coef, intercept = arrays["coef"], arrays["intercept"]
        if coef.shape != self.scaler_.mean.shape or intercept.shape != (1,):
            raise ValueError("the stored coefficients do not match the scaler")
        self.coef_, self.intercept_ = coef.astype(np.float64), float(intercept[0])
