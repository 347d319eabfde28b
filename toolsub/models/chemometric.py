"""A chemometric material classifier turned into an action score, and the cross-validated
choice of its preprocessing chain and regularisation.

>>> step = ChemometricStep(SCIO_WAVELENGTHS, chain=("snv", "sg1"))
>>> X = step(readings.spectra, readings.wavelengths)
>>> clf = ChemometricScorer("hit", C=1.0).fit(X, materials=readings.materials)
>>> clf.predict_material(X_new)   # the most probable material of each reading
>>> clf.score(X_new)              # probability mass of the materials that suit "hit"
>>> clf.save("hit.npz")           # coefficients, intercepts and scaler as arrays; no pickle

>>> best, table = choose_chemometric(train, train.materials, groups, CHOICE_CHAINS, CHOICE_CS)

The classifier is scikit-learn's multinomial logistic regression on standardised features;
scoring is numpy only (a softmax of a linear map), so a saved scorer never needs scikit-learn.
"""

from __future__ import annotations

import time

import numpy as np

from toolsub.actions import ActionTable
from toolsub.features.chemometrics import ChemometricStep, chain_label
from toolsub.models.base import Scorer
from toolsub.models.classifier import MaterialClassifierMixin, table_or_default
from toolsub.models.dense import softmax
from toolsub.models.scaler import fit_standardiser
from toolsub.models.validation import check_C

#: The grid :func:`choose_chemometric` is run on (``benchmarks/chemometric_choice.py``): the
#: paper's derivative alone first, then the chemotools chains; ties go to the earlier entry.
CHOICE_CHAINS = (("derivative",), ("snv",), ("sg1",), ("snv", "sg1"), ("snv", "sg2"))
CHOICE_CS = (0.1, 1.0, 10.0)
# lbfgs on a few hundred standardised spectra converges in well under this; a generous cap
# keeps a weakly regularised fit (C = 10) from stopping early.
_MAX_ITER = 10_000


class ChemometricScorer(MaterialClassifierMixin, Scorer):
    """Multinomial logistic regression over materials; suitability from the action table.

    Trained on material names, passed as ``fit(X, y, materials=...)`` as for
    :class:`~toolsub.models.simple.MulticlassScorer`; ``y`` (the 0/1 suitability for
    ``action``) may be None and, when given, must agree with ``materials`` and ``table``. The
    classes are the table's materials that the training data holds (at least two), in the
    table's order (``materials_``). ``score`` is the probability mass of the materials that
    suit ``action``, ``predict`` whether the most probable material suits it. ``C`` is the
    inverse L2 strength, as in scikit-learn.
    """

    kind = "chemometric"

    def __init__(self, action: str, C: float = 1.0, table: ActionTable | None = None,
                 random_state: int = 0, feature_kind: str | None = None):
        self.action = action
        self.C = C
        self.table = table
        self.random_state = random_state
        self.feature_kind = feature_kind

    def fit(self, X, y=None, groups=None, *, materials) -> ChemometricScorer:
        """Fit on features ``X`` and their ``materials``. ``groups`` is accepted for the
        scorer contract and unused: the fit has no validation split to keep objects apart."""
        from sklearn.linear_model import LogisticRegression

        check_C(self.C)
        X, materials = self._material_rows(X, y, materials)
        table = self._table()
        self.materials_ = tuple(m for m in table.materials if m in set(materials))
        if len(self.materials_) < 2:
            raise ValueError(f"a material classifier needs at least two materials, the "
                             f"training data holds {list(self.materials_)}")
        self.suits_ = table.labels(self.action_, self.materials_).astype(bool)
        self.scaler_ = fit_standardiser(X)
        codes = np.array([self.materials_.index(m) for m in materials])
        model = LogisticRegression(C=float(self.C), max_iter=_MAX_ITER,
                                   random_state=self.random_state)
        model.fit(self.scaler_.transform(X), codes)
        self.coef_, self.intercept_ = _softmax_form(model.coef_, model.intercept_)
        return self

    def probabilities(self, X) -> np.ndarray:
        """(n, materials) class probabilities, columns in ``materials_`` order."""
        X = self._check_input(X)       # first: it says "not fitted" before scaler_ is read
        z = self.scaler_.transform(X)
        # A sum per row and class, not a matrix product: BLAS sums a batch in another order
        # than one row, and a candidate must score the same alone as among others.
        logits = (z[:, None, :] * self.coef_[None, :, :]).sum(axis=2) + self.intercept_
        return softmax(logits)

    def _arrays(self):
        return ({"coef": self.coef_, "intercept": self.intercept_},
                {"action_": self.action_, "materials": list(self.materials_),
                 "suits": [bool(s) for s in self.suits_]})

    def _restore(self, arrays, meta) -> None:
        materials, suits, action = meta["materials"], meta["suits"], meta["action_"]
        if not isinstance(action, str) or not isinstance(materials, list) or \
                not all(isinstance(m, str) for m in materials) or \
                len(set(materials)) != len(materials) or len(materials) < 2:
            raise ValueError("the action or the material list is unusable")
        if not isinstance(suits, list) or len(suits) != len(materials) or \
                not all(isinstance(s, bool) for s in suits):
            raise ValueError("suits must be one true/false per material")
        coef = np.asarray(arrays["coef"], dtype=np.float64)
        intercept = np.asarray(arrays["intercept"], dtype=np.float64)
        width = self.scaler_.mean.shape[0]
        if coef.shape != (len(materials), width) or intercept.shape != (len(materials),):
            raise ValueError(f"coefficients {coef.shape} and intercepts {intercept.shape} do "
                             f"not fit {len(materials)} materials x {width} features")
        self.action_, self.materials_ = action, tuple(materials)
        self.suits_ = np.array(suits, dtype=bool)
        self.coef_, self.intercept_ = coef, intercept


def _softmax_form(coef: np.ndarray, intercept: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One row per class. scikit-learn keeps a single row for two classes (the logit of the
    second); softmax over ``[0, z]`` is exactly its sigmoid, so a zero row goes first."""
    coef, intercept = np.asarray(coef, np.float64), np.asarray(intercept, np.float64)
    if coef.shape[0] == 1:
        coef = np.vstack([np.zeros_like(coef), coef])
        intercept = np.concatenate([[0.0], intercept])
    return coef, intercept


# --- the choice of chain and C -------------------------------------------------------------

def choose_chemometric(readings, materials, groups, chains=CHOICE_CHAINS, Cs=CHOICE_CS,
                       folds: int = 5, seed: int = 0, table: ActionTable | None = None):
    """Cross-validate every chain x C on training readings and return ``(best, table)``.

    ``readings`` has ``spectra`` and ``wavelengths`` (a :class:`~toolsub.io.scio.ScioReadings`);
    ``materials`` and ``groups`` (the object of each reading, e.g.
    :func:`toolsub.experiments.material_cells.reading_groups`) are row-aligned with it. Folds are
    scikit-learn's ``StratifiedGroupKFold`` (shuffled with ``seed``): no object is on both
    sides, and each fold holds each material where there are enough objects of it; every
    candidate is scored on the same folds. ``table`` is a pandas DataFrame, one row per
    candidate in grid order: the out-of-fold material accuracy, the suitability accuracy of
    the most probable material per action and their mean (``suitability_accuracy``). ``best``
    is the row (a dict) with the highest mean suitability accuracy, then material accuracy,
    then the earlier grid entry. Give it training readings only: it fits on all of them.
    """
    import pandas as pd
    from sklearn.model_selection import StratifiedGroupKFold

    table_ = table_or_default(table)
    materials = np.asarray(materials, dtype=str)
    groups = np.asarray(groups, dtype=str)
    if not len(materials) == len(groups) == len(readings.spectra):
        raise ValueError("readings, materials and groups must be row-aligned")
    splitter = StratifiedGroupKFold(n_splits=folds, shuffle=True, random_state=seed)
    splits = list(splitter.split(readings.spectra, materials, groups))
    rows = []
    for chain in chains:
        step = ChemometricStep(readings.wavelengths, chain=chain)
        # Each transform works per spectrum and learns nothing, so transforming all readings
        # before splitting leaks nothing between folds.
        X = step(readings.spectra, readings.wavelengths)
        for C in Cs:
            start = time.perf_counter()
            predicted = _out_of_fold_materials(X, materials, splits, C, seed, table_)
            rows.append({"chain": chain_label(chain), "C": float(C),
                         **accuracies(predicted, materials, table_),
                         "seconds": time.perf_counter() - start})
    frame = pd.DataFrame(rows)
    order = sorted(range(len(rows)), key=lambda i: (-rows[i]["suitability_accuracy"],
                                                    -rows[i]["material_accuracy"], i))
    best = {**rows[order[0]], "chain_entries": tuple(chains[order[0] // len(Cs)])}
    return best, frame


def _out_of_fold_materials(X, materials, splits, C, seed, table) -> np.ndarray:
    """The material each reading is predicted as by the fold model that did not see it."""
    predicted = np.empty(len(materials), dtype=object)
    for train, test in splits:
        # The classifier is the same for every action; the action only reads its output.
        clf = ChemometricScorer(table.actions[0], C=C, table=table, random_state=seed)
        clf.fit(X.rows(train), materials=materials[train])
        predicted[test] = clf.predict_material(X.rows(test))
    return predicted.astype(str)


def accuracies(predicted, materials, table: ActionTable | None = None) -> dict:
    """The measures of :func:`choose_chemometric` for predicted against true materials:
    material accuracy, the suitability accuracy of the predicted material per action
    (``suitability_<action>``) and their mean (``suitability_accuracy``)."""
    predicted, materials = np.asarray(predicted, dtype=str), np.asarray(materials, dtype=str)
    table = table_or_default(table)
    out = {"material_accuracy": float(np.mean(predicted == materials))}
    per_action = {}
    for action in table.actions:
        per_action[action] = float(np.mean(table.labels(action, predicted) ==
                                           table.labels(action, materials)))
    out["suitability_accuracy"] = float(np.mean(list(per_action.values())))
    out.update({f"suitability_{a}": v for a, v in per_action.items()})
    return out
