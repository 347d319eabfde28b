"""Fitted networks as plain arrays, evaluated with numpy: scoring never needs TensorFlow.

A fitted scorer keeps its layers as :class:`DenseStack` (kernels, biases, activation) and its
input scaler as a :class:`~toolsub.models.scaler.Standardiser`; both save to and load from the
project's ``.npz`` format (:mod:`toolsub.io.npz_store`) through :func:`stack_arrays` and
:func:`stack_from_arrays`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: LeakyReLU slope for negative inputs (Keras' default, used when training too).
LEAKY_SLOPE = 0.3


def activate(x: np.ndarray, name: str) -> np.ndarray:
    if name == "tanh":
        return np.tanh(x)
    if name == "leaky_relu":
        return np.where(x >= 0, x, LEAKY_SLOPE * x)
    if name == "sigmoid":
        return sigmoid(x)
    if name == "linear":
        return x
    raise ValueError(f"unknown activation {name!r}")


def sigmoid(x: np.ndarray) -> np.ndarray:
    # Two branches so that large |x| neither overflows nor loses precision.
    out = np.empty_like(x, dtype=np.float64)
    positive = x >= 0
    out[positive] = 1.0 / (1.0 + np.exp(-x[positive]))
    e = np.exp(x[~positive])
    out[~positive] = e / (1.0 + e)
    return out


def softmax(x: np.ndarray) -> np.ndarray:
    z = x - x.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


@dataclass(frozen=True)
class DenseStack:
    """Dense layers applied in turn, each followed by ``activation`` (float32 arithmetic, as
    Keras computes)."""

    kernels: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    activation: str

    def __call__(self, x: np.ndarray) -> np.ndarray:
        h = np.asarray(x, dtype=np.float32)
        for kernel, bias in zip(self.kernels, self.biases):
            h = activate(h @ kernel + bias, self.activation).astype(np.float32)
        return h

    def with_dropout(self, x: np.ndarray, rate: float, rng: np.random.Generator) -> np.ndarray:
        """One pass with dropout left on after every layer, as in training (inverted dropout:
        kept units are scaled by ``1 / (1 - rate)``); for Monte-Carlo dropout at scoring."""
        h = np.asarray(x, dtype=np.float32)
        for kernel, bias in zip(self.kernels, self.biases):
            h = activate(h @ kernel + bias, self.activation).astype(np.float32)
            if rate:
                h = h * (rng.random(h.shape) >= rate) / np.float32(1.0 - rate)
        return h.astype(np.float32)


def stack_arrays(prefix: str, stack: DenseStack) -> dict[str, np.ndarray]:
    arrays = {}
    for i, (kernel, bias) in enumerate(zip(stack.kernels, stack.biases)):
        arrays[f"{prefix}_kernel_{i}"] = kernel
        arrays[f"{prefix}_bias_{i}"] = bias
    return arrays


def stack_from_arrays(prefix: str, arrays: dict[str, np.ndarray], activation: str) -> DenseStack:
    count = sum(1 for key in arrays if key.startswith(f"{prefix}_kernel_"))
    return DenseStack(kernels=tuple(arrays[f"{prefix}_kernel_{i}"] for i in range(count)),
                      biases=tuple(arrays[f"{prefix}_bias_{i}"] for i in range(count)),
                      activation=activation)


def check_chain(stack: DenseStack, width: int) -> int:
    """The output width of ``stack`` applied to ``width`` inputs; ValueError when its arrays
    do not chain (a restored file that would fail or mislead when scoring)."""
    if not stack.kernels:
        raise ValueError("the network has no layers")
    for kernel, bias in zip(stack.kernels, stack.biases):
        if kernel.ndim != 2 or kernel.shape[0] != width or bias.shape != (kernel.shape[1],):
            raise ValueError(f"layer {kernel.shape} / {bias.shape} does not take {width} inputs")
        width = kernel.shape[1]
    return width
