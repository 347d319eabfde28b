"""Keras builders for the scorers' networks. Importing this module imports Keras/TensorFlow.

Builders return uncompiled models; training (``toolsub.models.training``) owns optimisers and
losses. The dual network's distance is a registered layer, so a built model saves to and loads
from ``.keras`` files without Python lambdas.
"""

from __future__ import annotations

import os

os.environ.setdefault("KERAS_BACKEND", "tensorflow")
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")  # TensorFlow's start-up chatter
# These networks are small: one thread per operation is fastest (a second thread costs more in
# hand-offs than it computes; `make bench-train-loop` with TF_NUM_INTRAOP_THREADS=2 times it),
# gives the same numbers on every machine, and leaves the other cores for other fits. Set
# TF_NUM_INTRAOP_THREADS before importing to override.
os.environ.setdefault("TF_NUM_INTRAOP_THREADS", "1")
os.environ.setdefault("TF_NUM_INTEROP_THREADS", "1")

from toolsub.models._quiet import filtered_native_stderr  # noqa: E402

with filtered_native_stderr():
    import keras  # noqa: E402
    import tensorflow  # noqa: E402,F401  (its native INFO lines are printed at import)
from keras import layers  # noqa: E402

from toolsub.models.dense import LEAKY_SLOPE, DenseStack  # noqa: E402


@keras.saving.register_keras_serializable(package="toolsub")
class PairDistance(layers.Layer):
    """Element-wise distance of two embeddings: ``squared`` (L2 head) or ``absolute`` (L1)."""

    def __init__(self, kind: str = "squared", **kwargs):
        super().__init__(**kwargs)
        if kind not in ("squared", "absolute"):
            raise ValueError(f"distance must be 'squared' or 'absolute', not {kind!r}")
        self.kind = kind

    def call(self, a, b):
        diff = a - b
        return keras.ops.square(diff) if self.kind == "squared" else keras.ops.abs(diff)

    def get_config(self):
        return {**super().get_config(), "kind": self.kind}


def _activation(name: str):
    if name == "leaky_relu":
        return layers.LeakyReLU(negative_slope=LEAKY_SLOPE)
    return layers.Activation(name)


def build_stack(input_dim: int, hidden: tuple[int, ...], activation: str, dropout: float,
                seed: int, name: str, l2: float = 0.0) -> keras.Model:
    """Dense -> activation -> Dropout for each width in ``hidden`` (dropout after each layer,
    as the paper says)."""
    inputs = keras.Input((input_dim,), name=f"{name}_input")
    h = inputs
    for i, units in enumerate(hidden, start=1):
        h = layers.Dense(units, name=f"{name}_dense{i}",
                         kernel_initializer=keras.initializers.GlorotUniform(seed=seed + i),
                         kernel_regularizer=keras.regularizers.L2(l2) if l2 else None)(h)
        h = _activation(activation)(h)
        if dropout:
            h = layers.Dropout(dropout, seed=seed + 100 + i, name=f"{name}_dropout{i}")(h)
    return keras.Model(inputs, h, name=name)


def build_head(input_dim: int, units: int, activation: str, seed: int, l2: float = 0.0,
               name: str = "head") -> keras.Model:
    inputs = keras.Input((input_dim,), name=f"{name}_input")
    out = layers.Dense(units, activation=activation, name=name,
                       kernel_initializer=keras.initializers.GlorotUniform(seed=seed),
                       kernel_regularizer=keras.regularizers.L2(l2) if l2 else None)(inputs)
    return keras.Model(inputs, out, name=f"{name}_model")


def build_dual(base: keras.Model, head: keras.Model, distance: str) -> keras.Model:
    """The two-tower model: ``head(distance(base(a), base(b)))`` with the base shared."""
    dim = base.input_shape[-1]
    a = keras.Input((dim,), name="a")
    b = keras.Input((dim,), name="b")
    d = PairDistance(distance, name="distance")(base(a), base(b))
    return keras.Model([a, b], head(d), name="dual")


def dense_layers(model: keras.Model) -> list:
    return [layer for layer in model.layers if isinstance(layer, layers.Dense)]


def to_dense_stack(model: keras.Model, activation: str) -> DenseStack:
    """The Dense layers of a built stack as numpy arrays (for scoring without TensorFlow)."""
    dense = dense_layers(model)
    return DenseStack(kernels=tuple(layer.kernel.numpy() for layer in dense),
                      biases=tuple(layer.bias.numpy() for layer in dense), activation=activation)
