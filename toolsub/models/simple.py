"""The baselines trained on single examples: the Simple NN and the multi-class material classifier.

>>> SimpleScorer(SHAPE_SIMPLE).fit(X, y).score(X_new)          # sigmoid output, one action
>>> clf = MulticlassScorer("hit").fit(X, y, materials=materials)   # softmax over materials
>>> clf.score(X_new)      # probability mass of the materials that suit "hit"
>>> clf.predict(X_new)    # whether the most probable material suits "hit"

Both share one network builder and the training loop of the dual networks.
"""

from __future__ import annotations

import numpy as np

from toolsub.actions import ActionTable
from toolsub.models.base import History, Scorer, network_meta
from toolsub.models.classifier import MaterialClassifierMixin
from toolsub.models.config import (MATERIAL_MULTICLASS, SHAPE_SIMPLE, SimpleConfig,
                                   config_key)
from toolsub.models.dense import (check_chain, sigmoid, softmax, stack_arrays,
                                  stack_from_arrays)


class _FeedForward(Scorer):
    """A stack of hidden layers and an output layer, trained with cross-entropy."""

    def __init__(self, config: SimpleConfig, schedule: str = "fast", random_state: int = 0,
                 feature_kind: str | None = None):
        self.config = config
        self.schedule = schedule
        self.random_state = random_state
        self.feature_kind = feature_kind

    def _fit_network(self, X: np.ndarray, targets: np.ndarray, groups, stratify) -> None:
        from toolsub.models import networks, training
        import tensorflow as tf

        config = self.config
        setup = training.prepare_fit(X, config.schedules[self.schedule], self.random_state,
                                     groups, stratify=stratify)
        schedule, rng, seed = setup.schedule, setup.rng, setup.seed
        train_rows, val_rows, features = setup.train_rows, setup.val_rows, setup.features
        self.scaler_ = setup.scaler
        multiclass = config.classes > 1
        data = {"features": features, "labels": targets.astype(np.int32 if multiclass
                                                                 else np.float32),
                "train_rows": train_rows.astype(np.int32)}
        if len(val_rows):
            data["val_rows"] = val_rows.astype(np.int32)
        body = networks.build_stack(X.shape[1], config.hidden, config.activation,
                                    config.dropout, seed, "body")
        out = networks.build_head(config.hidden[-1], config.classes,
                                  "softmax" if multiclass else "sigmoid", seed + 999,
                                  name="output")

        def losses(models, slots):
            body, out = models

            def loss_of(rows, training_flag):
                p = out(body(tf.gather(slots["features"], rows), training=training_flag),
                        training=training_flag)
                y = tf.gather(slots["labels"], rows)
                return training.categorical_cross_entropy(y, p) if multiclass \
                    else training.binary_cross_entropy(y, p[:, 0])

            val_loss = tf.function(lambda: loss_of(slots["val_rows"], False)) \
                if "val_rows" in slots else None
            return (lambda idx, flag: loss_of(tf.gather(slots["train_rows"], idx), flag),
                    val_loss)

        self.history_ = training.train(
            [body, out], losses, data, len(train_rows), schedule, rng,
            key=("feed-forward", config_key(config), X.shape[1]))
        self.body_ = networks.to_dense_stack(body, config.activation)
        self.out_kernel_, self.out_bias_ = (np.asarray(w) for w in out.get_weights())

    def _logits(self, X) -> np.ndarray:
        X = self._check_input(X)
        h = self.body_(self.scaler_.transform(X))
        return h.astype(np.float64) @ self.out_kernel_ + self.out_bias_

    def _arrays(self):
        arrays = {**stack_arrays("body", self.body_), "out_kernel": self.out_kernel_,
                  "out_bias": self.out_bias_}
        return arrays, {**network_meta(self), **self._extra_meta()}

    def _extra_meta(self) -> dict:
        return {}

    def _restore(self, arrays, meta) -> None:
        self.body_ = stack_from_arrays("body", arrays, self.config.activation)
        self.out_kernel_, self.out_bias_ = arrays["out_kernel"], arrays["out_bias"]
        self.history_ = History.from_meta(meta["history"])
        width = check_chain(self.body_, self.scaler_.mean.shape[0])
        if self.out_kernel_.shape != (width, self.config.classes) or \
                self.out_bias_.shape != (self.config.classes,):
            raise ValueError("the output layer does not match the network")


class SimpleScorer(_FeedForward):
    """The Simple NN baseline: single examples, sigmoid output = suitability."""

    kind = "simple"

    def __init__(self, config: SimpleConfig = SHAPE_SIMPLE, schedule: str = "fast",
                 random_state: int = 0, feature_kind: str | None = None):
        super().__init__(config, schedule, random_state, feature_kind)

    def fit(self, X, y, groups=None) -> SimpleScorer:
        X, y = self._training_data(X, y)
        self._fit_network(X, y, groups, stratify=y)
        return self

    def suitability(self, X) -> np.ndarray:
        return sigmoid(self._logits(X)[:, 0])


class MulticlassScorer(MaterialClassifierMixin, _FeedForward):
    """Material classification after Erickson et al. (2019), turned into an action score.

    Trained on material names, passed as ``fit(X, y, materials=...)``; ``y`` (the 0/1
    suitability for ``action``, as for every scorer) may be None and, when given, must agree
    with ``materials`` and ``table``. ``score`` is the predicted probability that the material
    suits ``action`` (the mass of its suitable materials), ``predict`` whether the most probable
    material suits it.
    """

    kind = "multiclass"

    def __init__(self, action: str, config: SimpleConfig = MATERIAL_MULTICLASS,
                 schedule: str = "fast", random_state: int = 0,
                 table: ActionTable | None = None, feature_kind: str | None = None):
        super().__init__(config, schedule, random_state, feature_kind)
        self.action = action
        self.table = table

    def fit(self, X, y=None, groups=None, *, materials) -> MulticlassScorer:
        X, materials = self._material_rows(X, y, materials)
        table = self._table()
        self.materials_ = tuple(table.materials)
        if self.config.classes != len(self.materials_):
            raise ValueError(f"the config has {self.config.classes} classes, the table "
                             f"{len(self.materials_)} materials")
        codes = np.array([self.materials_.index(m) for m in materials])
        self.suits_ = table.labels(self.action_, self.materials_).astype(bool)
        self._fit_network(X, codes, groups, stratify=codes)
        return self

    def probabilities(self, X) -> np.ndarray:
        """(n, materials) softmax output, columns in ``materials_`` order."""
        return softmax(self._logits(X))

    def _extra_meta(self) -> dict:
        return {"action_": self.action_, "materials": list(self.materials_),
                "suits": self.suits_.tolist(), "table": self._table().to_meta()}

    def _restore(self, arrays, meta) -> None:
        super()._restore(arrays, meta)
        self.action_ = meta["action_"]
        self.materials_ = tuple(meta["materials"])
        self.suits_ = np.array(meta["suits"], dtype=bool)
        if "table" in meta:   # the table it was fitted under: for_action retargets within it
            self.table = ActionTable.from_meta(meta["table"])
