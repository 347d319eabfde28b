"""The input standardiser every scorer applies first: ``(x - mean) / scale`` per feature.

>>> scaler = fit_standardiser(X)          # as scikit-learn's StandardScaler fits it
>>> scaler.transform(X_new)

The released models' scalers are read from the authors' pickles by
:func:`toolsub.io.legacy.read_legacy_scaler` and turned into this by :meth:`from_legacy`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Standardiser:
    """``(x - mean) / scale``, as a fitted scikit-learn ``StandardScaler`` applies it."""

    mean: np.ndarray    # (d,) float64
    scale: np.ndarray   # (d,) float64; 1 where the feature had zero variance

    def transform(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.shape[-1] != self.mean.shape[0]:
            raise ValueError(f"expected {self.mean.shape[0]} features, got {x.shape[-1]}")
        return (x - self.mean) / self.scale

    @classmethod
    def from_legacy(cls, legacy) -> Standardiser:
        """From a :class:`~toolsub.io.legacy.LegacyScaler` (its ``scale_``, never
        ``sqrt(var_)``: zero-variance features keep scale 1)."""
        return cls(mean=legacy.mean, scale=legacy.scale)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"scaler_mean": self.mean, "scaler_scale": self.scale}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> Standardiser:
        return cls(mean=np.asarray(arrays["scaler_mean"], dtype=np.float64),
                   scale=np.asarray(arrays["scaler_scale"], dtype=np.float64))


def fit_standardiser(X: np.ndarray) -> Standardiser:
    """Mean and standard deviation per feature, as scikit-learn's StandardScaler (a feature
    with zero variance keeps scale 1)."""
    X = np.asarray(X, dtype=np.float64)
    scale = X.std(axis=0)
    scale[scale == 0] = 1.0
    return Standardiser(mean=X.mean(axis=0), scale=scale)
