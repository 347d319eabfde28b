"""How a tool model joins its shape and material scores into one ranking score.

>>> Fusion()                                   # the paper's product, shape x material
>>> Fusion("shape")                            # shape alone (material shown, not used)
>>> Fusion("soft", weight=0.5)                 # shape x (a + (1 - a) x material), a = 0.5
>>> Fusion("calibrated", shape_platt=(4.1, -2.0), material_platt=(3.0, -1.2))
>>> combined, basis = Fusion().combine(shape, material)

``calibrated`` maps each score to a probability with Platt scaling, ``1 / (1 + exp(-(a s +
b)))``, fitted beforehand on held-out training data (:func:`fit_platt`), and multiplies the
two: the probability that shape and material both suit, if the channels are independent. A
missing channel (a candidate without a reading) leaves the other alone in every fusion. A
fusion is a small frozen value saved in a model set's manifest (:meth:`to_meta`,
:meth:`from_meta`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FUSIONS = ("product", "shape", "soft", "calibrated")


@dataclass(frozen=True)
class Fusion:
    """One way of joining the two scores (see the module text); ``weight`` is the soft
    product's ``a``, ``*_platt`` the calibrated fusion's ``(a, b)`` per channel."""

    kind: str = "product"
    weight: float = 0.5
    shape_platt: tuple[float, float] = (1.0, 0.0)
    material_platt: tuple[float, float] = (1.0, 0.0)

    def __post_init__(self):
        if self.kind not in FUSIONS:
            raise ValueError(f"unknown fusion {self.kind!r}; the fusions are "
                             f"{', '.join(FUSIONS)}")
        if not (isinstance(self.weight, (int, float)) and 0.0 <= float(self.weight) <= 1.0):
            raise ValueError(f"the soft product's weight must be in [0, 1], not "
                             f"{self.weight!r}")
        for name in ("shape_platt", "material_platt"):
            pair = tuple(float(v) for v in getattr(self, name))
            if len(pair) != 2 or not np.isfinite(pair).all():
                raise ValueError(f"{name} must be two finite numbers, not {pair!r}")
            object.__setattr__(self, name, pair)
        object.__setattr__(self, "weight", float(self.weight))

    @property
    def label(self) -> str:
        return {"product": "shape x material", "shape": "shape only",
                "soft": f"shape x ({self.weight:g} + {1 - self.weight:g} x material)",
                "calibrated": "P(shape) x P(material), Platt-calibrated"}[self.kind]

    def combine(self, shape: np.ndarray, material: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """``(combined, basis)``: the joined score where both are known, else whichever is
        (NaN if neither); ``basis`` says which per candidate."""
        shape = np.asarray(shape, dtype=np.float64)
        material = np.asarray(material, dtype=np.float64)
        s, m = self._channels(shape, material)
        both = ~np.isnan(shape) & ~np.isnan(material)
        if self.kind == "shape":
            joined = s
        elif self.kind == "soft":
            joined = s * (self.weight + (1.0 - self.weight) * m)
        else:
            joined = s * m
        combined = np.where(both, joined, np.where(np.isnan(shape), m, s))
        used = "shape only" if self.kind == "shape" else self.label
        basis = [used if b else "shape only" if not np.isnan(x) else
                 "material only" if not np.isnan(y) else "none"
                 for b, x, y in zip(both, shape, material)]
        return combined, basis

    def _channels(self, shape, material):
        if self.kind != "calibrated":
            return shape, material
        return platt(shape, *self.shape_platt), platt(material, *self.material_platt)

    def to_meta(self) -> dict:
        meta = {"kind": self.kind}
        if self.kind == "soft":
            meta["weight"] = self.weight
        if self.kind == "calibrated":
            meta["shape_platt"] = list(self.shape_platt)
            meta["material_platt"] = list(self.material_platt)
        return meta

    @classmethod
    def from_meta(cls, meta) -> Fusion:
        """The fusion a manifest describes (ValueError on anything else)."""
        if meta is None:
            return cls()
        if not isinstance(meta, dict):
            raise ValueError(f"a fusion is described by an object, not {type(meta).__name__}")
        unknown = set(meta) - {"kind", "weight", "shape_platt", "material_platt"}
        if unknown:
            raise ValueError(f"unknown fusion fields {sorted(unknown)}")
        try:
            return cls(**meta)
        except TypeError as exc:
            raise ValueError(f"unusable fusion ({exc})") from None


def platt(scores: np.ndarray, a: float, b: float) -> np.ndarray:
    """Platt scaling of scores in [0, 1] on their logit: ``sigmoid(a logit(s) + b)``."""
    s = np.clip(np.asarray(scores, dtype=np.float64), 1e-6, 1 - 1e-6)
    return 1.0 / (1.0 + np.exp(-(a * np.log(s / (1 - s)) + b)))


def fit_platt(scores, labels) -> tuple[float, float]:
    """``(a, b)`` of :func:`platt` fitted by logistic regression of ``labels`` on the logit of
    held-out ``scores`` (scores that no model was trained on: out-of-fold, or of objects
    outside training). A lightly regularised fit, so separable scores give a steep, finite
    map rather than an infinite one."""
    from sklearn.linear_model import LogisticRegression

    s = np.clip(np.asarray(scores, dtype=np.float64), 1e-6, 1 - 1e-6)
    y = np.asarray(labels).astype(int)
    if len(np.unique(y)) < 2:
        raise ValueError("Platt scaling needs held-out scores of both labels")
    logit = np.log(s / (1 - s))[:, None]
    model = LogisticRegression(C=1.0).fit(logit, y)
    return float(model.coef_[0, 0]), float(model.intercept_[0])
