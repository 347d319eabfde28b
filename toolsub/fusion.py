"""How a tool model joins its shape and material scores into one ranking score.

>>> Fusion()                                   # the paper's product, shape x material
>>> Fusion("shape")                            # shape alone (material shown, not used)
>>> Fusion("soft", weight=0.5)                 # shape x (a + (1 - a) x material), a = 0.5
>>> Fusion("calibrated", shape_platt=(4.1, -2.0), material_platt=(3.0, -1.2))
>>> combined, basis = Fusion().combine(shape, material)

``calibrated`` maps each score to a probability with Platt scaling on its log-odds,
``sigmoid(a logit(s) + b)`` (:func:`platt`), fitted beforehand on held-out training data
(:func:`fit_platt`; experiment 3 fits the shape map and leaves the material map the identity),
and multiplies the two: the probability that shape and material both suit, if the channels
are independent. A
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
        if not (_number(self.weight) and 0.0 <= float(self.weight) <= 1.0):
            raise ValueError(f"the soft product's weight must be a number in [0, 1], not "
                             f"{self.weight!r}")
        for name in ("shape_platt", "material_platt"):
            pair = getattr(self, name)
            if not (isinstance(pair, (tuple, list)) and len(pair) == 2 and
                    all(_number(v) for v in pair) and np.isfinite(pair).all()):
                raise ValueError(f"{name} must be two finite numbers, not {pair!r}")
            object.__setattr__(self, name, (float(pair[0]), float(pair[1])))
        object.__setattr__(self, "weight", float(self.weight))

    @property
    def label(self) -> str:
        return {"product": "shape x material", "shape": "shape only",
                "soft": f"shape x ({self.weight:g} + {1 - self.weight:g} x material)",
                "calibrated": "Platt-calibrated shape x material"}[self.kind]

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
        kind = meta.get("kind")
        if kind not in FUSIONS:
            raise ValueError(f"unknown fusion {kind!r}; the fusions are {', '.join(FUSIONS)}")
        fields = set(meta) - {"kind"}
        if fields != _FIELDS[kind]:
            raise ValueError(f"a {kind!r} fusion has the fields {sorted(_FIELDS[kind]) or 'none'}"
                             f", not {sorted(fields) or 'none'}")
        return cls(**meta)


#: The fields besides ``kind`` each fusion's meta holds (exactly these).
_FIELDS = {"product": set(), "shape": set(), "soft": {"weight"},
           "calibrated": {"shape_platt", "material_platt"}}


def _number(value) -> bool:
    """A JSON number (not a bool, not a string)."""
    return isinstance(value, (int, float, np.integer, np.floating)) and \
        not isinstance(value, (bool, np.bool_))


def platt(scores: np.ndarray, a: float, b: float) -> np.ndarray:
    """Platt scaling of scores in [0, 1] on their logit: ``sigmoid(a logit(s) + b)``."""
    s = np.clip(np.asarray(scores, dtype=np.float64), 1e-6, 1 - 1e-6)
    return 1.0 / (1.0 + np.exp(-(a * np.log(s / (1 - s)) + b)))


def fit_platt(scores, labels) -> tuple[float, float]:
    """``(a, b)`` of :func:`platt` fitted by logistic regression of ``labels`` on the logit of
    held-out ``scores`` (scores that no model was trained on: out-of-fold, or of objects
    outside training). A lightly regularised fit, so separable scores give a steep, finite
    map rather than an infinite one. The slope is kept at least 0: a map that reversed or
    flattened the scorer's order would turn a shape model into its opposite or into nothing,
    so where held-out scores do not rise with the labels, the identity ``(1, 0)`` is
    returned (the scores as they are)."""
    from sklearn.linear_model import LogisticRegression

    s = np.clip(np.asarray(scores, dtype=np.float64), 1e-6, 1 - 1e-6)
    y = np.asarray(labels).astype(int)
    if len(np.unique(y)) < 2:
        raise ValueError("Platt scaling needs held-out scores of both labels")
    logit = np.log(s / (1 - s))[:, None]
    model = LogisticRegression(C=1.0).fit(logit, y)
    a, b = float(model.coef_[0, 0]), float(model.intercept_[0])
    return (a, b) if a > 0 else (1.0, 0.0)
