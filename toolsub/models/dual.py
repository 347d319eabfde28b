"""The paper's dual (Siamese) network as a scorer, one per action and modality.

>>> from toolsub.models import DualScorer, SHAPE_DUAL
>>> scorer = DualScorer(SHAPE_DUAL, schedule="fast", random_state=0)
>>> scorer.fit(train.features, train.labels, groups=train.objects)
>>> scorer.score(test.features)        # sigmoid(w . d(anchor, f(x)) + b), numpy only

Training pairs come from the training split only (see :mod:`toolsub.models.pairs`); after
training, the anchor is the mean embedding of the suitable training examples and a new input is
scored by the trained head on its distance to the anchor. ``schedule="paper"`` trains the paper's
4000 epochs; ``"fast"`` (the default) stops early on a validation split by object.

A network trained elsewhere becomes a fitted scorer through :meth:`DualScorer.from_arrays`,
which checks its arrays first (the authors' release is read that way, by
:mod:`toolsub.published`; a scorer never imports the release).
"""

from __future__ import annotations

import numpy as np

from toolsub.errors import DataFormatError
from toolsub.models.base import History, Scorer, network_meta
from toolsub.models.config import SHAPE_DUAL, DualConfig, config_key
from toolsub.models.dense import (DenseStack, check_chain, sigmoid, stack_arrays,
                                  stack_from_arrays)
from toolsub.models.pairs import draw_pairs
from toolsub.models.scaler import Standardiser

#: Validation pairs drawn from the held-out objects (fast schedule).
VALIDATION_PAIRS = 1000


class DualScorer(Scorer):
    kind = "dual"

    def __init__(self, config: DualConfig = SHAPE_DUAL, schedule: str = "fast",
                 random_state: int = 0, feature_kind: str | None = None):
        self.config = config
        self.schedule = schedule
        self.random_state = random_state
        self.feature_kind = feature_kind

    # --- fitting ---------------------------------------------------------------------------
    def fit(self, X, y, groups=None) -> DualScorer:
        """Train on features ``X`` (n, d) and suitability ``y`` (n,) of 0/1. ``groups`` names
        the object of each row (default: every row its own object): validation splits never
        cut an object in two."""
        from toolsub.models import networks, training
        from toolsub.models.row_network import row_network
        import tensorflow as tf

        X, y = self._training_data(X, y)
        config = self.config
        setup = training.prepare_fit(X, config.schedules[self.schedule], self.random_state,
                                     groups, stratify=y)
        schedule, rng, seed = setup.schedule, setup.rng, setup.seed
        train_rows, val_rows, features = setup.train_rows, setup.val_rows, setup.features
        self.scaler_ = setup.scaler
        def training_pairs():
            drawn, drawn_targets = draw_pairs(y[train_rows], config.pairs_per_epoch, rng,
                                              config.pairing)
            return train_rows[drawn].astype(np.int32), drawn_targets

        first_pairs, first_targets = training_pairs()
        data = {"features": features, "pairs": first_pairs, "targets": first_targets}
        # The first layer's product is shared by a pair batch's rows when the training set has
        # fewer examples than a batch has rows (two per pair): another graph, another key; the
        # table's transpose is its kernel gradient's operand (toolsub.models.row_network).
        shared_product = len(X) < 2 * schedule.batch_size
        if shared_product:
            data["features_t"] = tf.transpose(features)

        def redraw(epoch: int) -> dict | None:
            if epoch > 0:
                new_pairs, new_targets = training_pairs()
                return {"pairs": new_pairs, "targets": new_targets}
            return None

        validating = len(val_rows) and len(np.unique(y[val_rows])) == 2 and \
            (y[val_rows] == 1).sum() >= 2
        if validating:
            val_pairs, val_targets = draw_pairs(y[val_rows], VALIDATION_PAIRS, rng,
                                                config.pairing)
            data.update(val_pairs=val_rows[val_pairs].astype(np.int32), val_targets=val_targets)
        base = networks.build_stack(X.shape[1], config.hidden, config.activation,
                                    config.dropout, seed, "base", config.l2_base)
        head = networks.build_head(config.hidden[-1], 1, "sigmoid", seed + 999, config.l2_head)
        squared = config.distance == "squared"

        def losses(models, slots):
            base, head = models
            embed_pairs = row_network(base, slots["features"], slots.get("features_t"))

            def pair_loss(pair_rows, pair_targets, training_flag):
                n = tf.shape(pair_rows)[0]
                h = embed_pairs(tf.concat([pair_rows[:, 0], pair_rows[:, 1]], axis=0),
                                training_flag)
                diff = h[:n] - h[n:]
                probability = head(tf.square(diff) if squared else tf.abs(diff),
                                   training=training_flag)[:, 0]
                return training.binary_cross_entropy(pair_targets, probability)

            def batch_loss(indices, training_flag):
                return pair_loss(tf.gather(slots["pairs"], indices),
                                 tf.gather(slots["targets"], indices), training_flag)

            val_loss = tf.function(lambda: pair_loss(slots["val_pairs"], slots["val_targets"],
                                                     False)) if validating else None
            return batch_loss, val_loss

        self.history_ = training.train(
            [base, head], losses, data, len(first_pairs), schedule, rng,
            key=("dual", config_key(config), X.shape[1], shared_product),
            before_epoch=redraw if config.redraw_pairs else None)
        self.base_ = networks.to_dense_stack(base, config.activation)
        kernel, bias = head.get_weights()
        self.head_kernel_, self.head_bias_ = kernel[:, 0], bias
        self.anchor_embeddings_ = self.base_(self.scaler_.transform(X[y == 1]))
        self.anchor_ = self.anchor_embeddings_.mean(axis=0)
        return self

    @classmethod
    def from_arrays(cls, config: DualConfig, scaler: Standardiser, base_kernels, base_biases,
                    head_kernel, head_bias, anchor_embeddings, *,
                    feature_kind: str | None = None, schedule: str = "fast",
                    random_state: int = 0, history: History | None = None,
                    source=None) -> DualScorer:
        """A fitted scorer from the arrays of a trained network (e.g. weights trained
        elsewhere, or the authors' release, which :mod:`toolsub.published` reads so)::

            scorer = DualScorer.from_arrays(SHAPE_DUAL, Standardiser(mean, scale),
                                            kernels, biases, head_kernel, head_bias,
                                            anchor_embeddings, feature_kind="esf")

        ``base_kernels[i]`` is ``(inputs, config.hidden[i])`` and ``base_biases[i]``
        ``(config.hidden[i],)``; ``head_kernel`` is ``(width,)`` or Keras' ``(width, 1)``,
        ``head_bias`` ``(1,)``; ``anchor_embeddings`` ``(k, width)`` are the base network's
        embeddings of the suitable examples (the anchor is their mean). ``schedule`` and
        ``random_state`` are what a refit would use. Arrays that do not chain, hold NaN or
        infinite values, or a scaler with a scale <= 0 raise
        :class:`~toolsub.errors.DataFormatError` naming ``source`` (a file, or ``<input>``).
        """
        try:
            scorer = cls(config, schedule=schedule, random_state=random_state,
                         feature_kind=feature_kind)
            scorer.feature_kind_ = feature_kind
            scorer.scaler_ = _checked_scaler(scaler)
            scorer.base_ = DenseStack(kernels=_numeric_arrays(base_kernels, "base kernel"),
                                      biases=_numeric_arrays(base_biases, "base bias"),
                                      activation=config.activation)
            scorer.head_kernel_ = _head_kernel(head_kernel)
            scorer.head_bias_ = np.atleast_1d(_numeric(head_bias, "head bias"))
            scorer.anchor_embeddings_ = _numeric(anchor_embeddings, "anchor embeddings")
            _check_widths(scorer)
            scorer.anchor_ = scorer.anchor_embeddings_.mean(axis=0)
            scorer.history_ = history if history is not None else History()
            _check_network_shapes(scorer)
        except (TypeError, ValueError) as exc:
            raise DataFormatError(source, str(exc)) from None
        scorer._set_classes()
        return scorer

    # --- scoring ---------------------------------------------------------------------------
    def embed(self, X) -> np.ndarray:
        """The base network's embedding of raw features ``X``."""
        X = self._check_input(X)
        return self.base_(self.scaler_.transform(X))

    def with_anchor(self, X) -> DualScorer:
        """A copy of this fitted scorer whose anchor is the mean embedding of the examples
        ``X`` (e.g. the suitable training rows without some objects)."""
        import copy

        out = copy.copy(self)
        out.anchor_embeddings_ = self.embed(X)
        out.anchor_ = out.anchor_embeddings_.mean(axis=0)
        return out

    def suitability(self, X) -> np.ndarray:
        return self._head(self.embed(X))

    def suitability_with_dropout(self, X, passes: int = 30, seed: int = 0) -> np.ndarray:
        """Monte-Carlo dropout: the mean suitability over ``passes`` passes of ``X`` through
        the base with its training dropout left on (the anchor stays the deterministic mean
        embedding). The released scripts score without dropout; this is the alternative the
        training-fidelity ablation measures."""
        X = self._check_input(X)
        scaled = self.scaler_.transform(X)
        rng = np.random.default_rng(seed)
        return np.mean([self._head(self.base_.with_dropout(scaled, self.config.dropout, rng))
                        for _ in range(passes)], axis=0)

    def _head(self, embedded: np.ndarray) -> np.ndarray:
        diff = self.anchor_ - embedded
        d = np.square(diff) if self.config.distance == "squared" else np.abs(diff)
        return sigmoid(d.astype(np.float64) @ self.head_kernel_ + self.head_bias_[0])

    def to_keras(self):
        """The fitted network as Keras models ``(dual, base)``, weights set (imports Keras)."""
        from toolsub.models import networks

        base = networks.build_stack(len(self.scaler_.mean), self.config.hidden,
                                    self.config.activation, self.config.dropout, 0, "base")
        head = networks.build_head(self.config.hidden[-1], 1, "sigmoid", 0)
        base.set_weights([w for k, b in zip(self.base_.kernels, self.base_.biases)
                          for w in (k, b)])
        head.set_weights([self.head_kernel_[:, None], self.head_bias_])
        return networks.build_dual(base, head, self.config.distance), base

    # --- saving ----------------------------------------------------------------------------
    def _arrays(self):
        arrays = {**stack_arrays("base", self.base_), "head_kernel": self.head_kernel_,
                  "head_bias": self.head_bias_, "anchor": self.anchor_}
        if getattr(self, "anchor_embeddings_", None) is not None:
            arrays["anchor_embeddings"] = self.anchor_embeddings_
        return arrays, network_meta(self)

    def _restore(self, arrays, meta) -> None:
        self.base_ = stack_from_arrays("base", arrays, self.config.activation)
        self.head_kernel_ = arrays["head_kernel"]
        self.head_bias_ = arrays["head_bias"]
        self.anchor_ = arrays["anchor"]
        self.anchor_embeddings_ = arrays.get("anchor_embeddings")
        self.history_ = History.from_meta(meta["history"])
        _check_network_shapes(self)


def _check_network_shapes(scorer: DualScorer) -> None:
    """A restored or built network whose arrays do not chain is refused (ValueError), never
    scored."""
    width = check_chain(scorer.base_, scorer.scaler_.mean.shape[0])
    if scorer.head_kernel_.shape != (width,) or scorer.anchor_.shape != (width,) or \
            scorer.head_bias_.shape != (1,):
        raise ValueError("the head or the anchor does not match the embedding width")
    embeddings = getattr(scorer, "anchor_embeddings_", None)
    for array in (*scorer.base_.kernels, *scorer.base_.biases, scorer.head_kernel_,
                  scorer.head_bias_, scorer.anchor_, scorer.scaler_.mean, scorer.scaler_.scale,
                  *(() if embeddings is None else (embeddings,))):
        if not np.isfinite(array).all():
            raise ValueError("the network holds NaN or infinite values")
    if not (scorer.scaler_.scale > 0).all():
        raise ValueError("the scaler has a zero or negative scale")


def _numeric(values, what: str) -> np.ndarray:
    """``values`` as a numeric array, its dtype kept (the released float32 layers stay
    float32, so scores do not move)."""
    array = np.asarray(values)
    if array.dtype.kind not in "biuf":
        raise ValueError(f"the {what} is not numeric ({array.dtype})")
    return array


def _numeric_arrays(values, what: str) -> tuple[np.ndarray, ...]:
    return tuple(_numeric(v, f"{what} {i}") for i, v in enumerate(values))


def _head_kernel(values) -> np.ndarray:
    kernel = _numeric(values, "head kernel")
    # Keras stores a one-unit head as a (width, 1) column; scoring takes it flat.
    return kernel[:, 0] if kernel.ndim == 2 and kernel.shape[1] == 1 else kernel


def _checked_scaler(scaler) -> Standardiser:
    if not isinstance(scaler, Standardiser):
        raise ValueError(f"the scaler must be a Standardiser, not {type(scaler).__name__}")
    mean, scale = _numeric(scaler.mean, "scaler mean"), _numeric(scaler.scale, "scaler scale")
    if mean.ndim != 1 or scale.shape != mean.shape or mean.size == 0:
        raise ValueError(f"the scaler needs one mean and one scale per feature, got "
                         f"{mean.shape} and {scale.shape}")
    return scaler


def _check_widths(scorer: DualScorer) -> None:
    """The layers are as wide as the config says, and the anchor examples are embeddings."""
    if len(scorer.base_.kernels) != len(scorer.base_.biases):
        raise ValueError(f"{len(scorer.base_.kernels)} base kernels but "
                         f"{len(scorer.base_.biases)} biases")
    widths = tuple(k.shape[-1] if k.ndim else 0 for k in scorer.base_.kernels)
    if widths != tuple(scorer.config.hidden):
        raise ValueError(f"layer widths {widths} differ from the config's "
                         f"{tuple(scorer.config.hidden)}")
    embeddings, width = scorer.anchor_embeddings_, widths[-1] if widths else 0
    if embeddings.ndim != 2 or len(embeddings) == 0 or embeddings.shape[1] != width:
        raise ValueError(f"the anchor embeddings must be (k >= 1, {width}), got "
                         f"{embeddings.shape}")
