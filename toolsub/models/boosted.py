"""A gradient-boosted scorer: trees over standardised features, saved as plain arrays.

>>> scorer = BoostedScorer().fit(X, y, groups=objects)   # rows of objects and their views
>>> scorer.score(X_new)                                  # (n,) in [0, 1]

Meant for a few interpretable features where a linear model cannot say "either this or
that" (the functional cues of :mod:`toolsub.features.cues`: a tool may scoop because it holds
water *or* because its head is a dished blade). Fitted by scikit-learn's histogram gradient
boosting with the hyperparameters of the arguments and no early stopping (no random
validation split: the same rows give the same trees). The objects of a label weigh alike
however many rows (views) each has, and the two labels weigh the same in all, as in
:class:`~toolsub.models.linear.LinearScorer` (:func:`~toolsub.models.weights.object_weights`).

Saved without pickle: each tree is written as arrays (the feature and threshold of each
split, its two children, each leaf's value), and scores are computed from those arrays by
:func:`tree_sums`, the same walk before and after saving. A fit checks that the walk
reproduces scikit-learn's own decision function on its training rows, so a change of
scikit-learn's trees cannot go unnoticed.
"""

from __future__ import annotations

import numpy as np

from toolsub.models.base import Scorer
from toolsub.models.weights import object_weights, weighted_standardiser

#: The arrays a fitted model is saved as (one entry per node, trees one after another).
TREE_ARRAYS = ("tree_feature", "tree_threshold", "tree_left", "tree_right", "tree_value",
               "tree_leaf", "tree_start")


class BoostedScorer(Scorer):
    kind = "boosted"

    def __init__(self, trees: int = 200, learning_rate: float = 0.1, leaves: int = 15,
                 min_leaf: int = 20, l2: float = 1.0, random_state: int = 0,
                 feature_kind: str | None = None):
        self.trees = trees
        self.learning_rate = learning_rate
        self.leaves = leaves
        self.min_leaf = min_leaf
        self.l2 = l2
        self.random_state = random_state
        self.feature_kind = feature_kind

    def fit(self, X, y, groups=None) -> BoostedScorer:
        from sklearn.ensemble import HistGradientBoostingClassifier

        _check_params(self)
        X, y = self._training_data(X, y)
        if len(set(y)) < 2:
            raise ValueError("a boosted scorer needs suitable and unsuitable examples")
        weight, objects = object_weights(y, groups, len(X))
        self.scaler_ = weighted_standardiser(X, weight)
        Z = self.scaler_.transform(X)
        model = HistGradientBoostingClassifier(
            max_iter=int(self.trees), learning_rate=float(self.learning_rate),
            max_leaf_nodes=int(self.leaves), min_samples_leaf=int(self.min_leaf),
            l2_regularization=float(self.l2), early_stopping=False,
            random_state=int(self.random_state))
        # One OpenMP thread: the scorer fits beside other fits (worker processes, test
        # workers), where threads of every process spinning on two cores cost ten times the
        # fit; the trees are the same for any number of threads.
        from threadpoolctl import threadpool_limits

        from toolsub.models.binning import fast_weighted_binning

        with threadpool_limits(limits=1, user_api="openmp"), fast_weighted_binning():
            # As in the linear scorer: the weights sum to the number of objects.
            model.fit(Z, y, sample_weight=weight * objects / 2)
            theirs = model.decision_function(Z)
        self.baseline_ = float(np.ravel(model._baseline_prediction)[0])
        self.trees_ = _export_trees(model)
        mine = self.baseline_ + tree_sums(self.trees_, Z)
        if not np.allclose(mine, theirs, rtol=1e-9, atol=1e-9):
            raise RuntimeError("the exported trees do not reproduce scikit-learn's decision "
                               "function: its tree layout has changed")
        return self

    def suitability(self, X) -> np.ndarray:
        from scipy.special import expit

        Z = self.scaler_.transform(self._check_input(X))
        return expit(self.baseline_ + tree_sums(self.trees_, Z))

    def _arrays(self):
        return {**self.trees_, "baseline": np.array([self.baseline_])}, {}

    def _restore(self, arrays, meta) -> None:
        _check_params(self)
        trees = {name: arrays[name] for name in TREE_ARRAYS}
        _check_trees(trees, width=self.scaler_.mean.shape[0])
        if arrays["baseline"].shape != (1,):
            raise ValueError("the stored baseline is not one number")
        self.trees_, self.baseline_ = trees, float(arrays["baseline"][0])


def tree_sums(trees: dict, Z: np.ndarray) -> np.ndarray:
    """The sum over the trees of each row's leaf value: every row walks every tree at once
    (a row goes left where its feature is at most the split's threshold, as scikit-learn's
    trees decide), one level a step."""
    starts = trees["tree_start"]
    if len(starts) == 0:
        return np.zeros(len(Z))
    node = np.broadcast_to(starts, (len(Z), len(starts))).copy()
    rows = np.arange(len(Z))[:, None]
    leaf = trees["tree_leaf"].astype(bool)
    for _ in range(len(trees["tree_feature"])):   # a bound on the depth; ends far sooner
        at_leaf = leaf[node]
        if at_leaf.all():
            break
        goes_left = Z[rows, trees["tree_feature"][node]] <= trees["tree_threshold"][node]
        child = np.where(goes_left, trees["tree_left"][node], trees["tree_right"][node])
        node = np.where(at_leaf, node, child)
    return trees["tree_value"][node].sum(axis=1)


def _export_trees(model) -> dict:
    """The fitted model's trees as the arrays of :data:`TREE_ARRAYS`, children as indices into
    the concatenated nodes."""
    parts, starts, offset = [], [], 0
    for (predictor,) in model._predictors:
        nodes = predictor.nodes
        if nodes["is_categorical"].any():
            raise RuntimeError("categorical splits cannot be exported")
        parts.append((nodes, offset))
        starts.append(offset)
        offset += len(nodes)
    if not parts:
        return {name: np.array([], dtype=np.int64 if name != "tree_threshold" and
                               name != "tree_value" else np.float64) for name in TREE_ARRAYS}
    nodes = np.concatenate([n for n, _ in parts])
    shift = np.concatenate([np.full(len(n), o) for n, o in parts])
    leaf = nodes["is_leaf"].astype(bool)
    return {"tree_feature": np.where(leaf, 0, nodes["feature_idx"]).astype(np.int64),
            "tree_threshold": nodes["num_threshold"].astype(np.float64),
            "tree_left": np.where(leaf, 0, nodes["left"].astype(np.int64) + shift),
            "tree_right": np.where(leaf, 0, nodes["right"].astype(np.int64) + shift),
            "tree_value": nodes["value"].astype(np.float64),
            "tree_leaf": leaf.astype(np.int64),
            "tree_start": np.array(starts, dtype=np.int64)}


def _check_trees(trees: dict, width: int) -> None:
    """Stored trees that the walk can follow: equal lengths, features within the scaler's
    width, children within the nodes and below none of their parents (so the walk ends)."""
    floats = ("tree_threshold", "tree_value")
    for name in TREE_ARRAYS:
        array = trees[name]
        if array.ndim != 1 or array.dtype.kind not in ("f" if name in floats else "iu"):
            raise ValueError(f"the stored {name} is not a flat array of "
                             f"{'numbers' if name in floats else 'whole numbers'}")
    n = len(trees["tree_feature"])
    if any(len(trees[k]) != n for k in TREE_ARRAYS if k != "tree_start"):
        raise ValueError("the stored tree arrays differ in length")
    starts, leaf = trees["tree_start"], trees["tree_leaf"].astype(bool)
    index = np.arange(n)
    inner = ~leaf
    if len(starts) and ((starts < 0).any() or (starts >= n).any()):
        raise ValueError("a stored tree starts outside the nodes")
    # Every node's feature is read by the walk (a leaf's too, before it is masked).
    if (trees["tree_feature"] < 0).any() or (trees["tree_feature"] >= width).any():
        raise ValueError("a stored node names a feature the scaler does not have")
    for side in ("tree_left", "tree_right"):
        child = trees[side][inner]
        if (child <= index[inner]).any() or (child >= n).any():
            raise ValueError("a stored split's child is not a later node")
    if not np.isfinite(trees["tree_threshold"][inner]).all() or \
            not np.isfinite(trees["tree_value"][leaf]).all():
        raise ValueError("a stored threshold or leaf value is not finite")


def _check_params(scorer: BoostedScorer) -> None:
    for name, low in (("trees", 1), ("leaves", 2), ("min_leaf", 1)):
        value = getattr(scorer, name)
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or \
                not low <= value <= 100_000:
            raise ValueError(f"{name} must be a whole number from {low} to 100000, not "
                             f"{value!r}")
    for name in ("learning_rate", "l2"):
        value = getattr(scorer, name)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or \
                not 0 <= float(value) < 1e6 or (name == "learning_rate" and value == 0):
            raise ValueError(f"{name} must be a number from 0 to 1e6 (learning_rate above "
                             f"0), not {value!r}")

