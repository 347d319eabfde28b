"""What every scorer shares: the interface, input checks, the scaler, saving and loading.

A *scorer* is fitted for one action on labelled examples and maps inputs to a suitability in
[0, 1]. Like a scikit-learn estimator, ``__init__`` only stores parameters, ``fit`` returns the
scorer and sets attributes ending in ``_``, and randomness enters through ``random_state``::

    scorer = DualScorer(SHAPE_DUAL, random_state=0).fit(X, y, groups=objects)
    scorer.score(X_new)          # (n,) in [0, 1], numpy only
    scorer.save("cut.npz"); DualScorer.load("cut.npz")   # or load_scorer(path)

Saved scorers are single ``.npz`` files (arrays plus JSON metadata, no pickle).
"""

from __future__ import annotations

import dataclasses
import os
from typing import ClassVar

import numpy as np

from toolsub import __version__
from toolsub.errors import DataFormatError, ToolsubError
from toolsub.io.legacy import Standardiser
from toolsub.io.npz_store import load_npz, save_npz
from toolsub.models.config import DualConfig, Schedule, SimpleConfig

_REGISTRY: dict[str, type[Scorer]] = {}


@dataclasses.dataclass
class History:
    """What training did: losses per epoch, the epoch whose weights were kept, seconds."""

    train_loss: list[float] = dataclasses.field(default_factory=list)
    val_loss: list[float] = dataclasses.field(default_factory=list)
    best_epoch: int = 0
    seconds: float = 0.0

    def to_meta(self) -> dict:
        return {"train_loss": self.train_loss, "val_loss": self.val_loss,
                "best_epoch": self.best_epoch, "seconds": self.seconds}

    @classmethod
    def from_meta(cls, meta: dict) -> History:
        return cls(train_loss=list(meta["train_loss"]), val_loss=list(meta["val_loss"]),
                   best_epoch=int(meta["best_epoch"]), seconds=float(meta["seconds"]))


def network_meta(scorer) -> dict:
    """What a saved network scorer records besides its arrays."""
    return {"config": config_to_dict(scorer.config), "schedule": scorer.schedule,
            "random_state": scorer.random_state, "history": scorer.history_.to_meta()}


class NotFittedError(ToolsubError, RuntimeError):
    """A scorer used before ``fit`` (or ``load``)."""


class Scorer:
    """Base class: subclasses set ``kind`` and implement ``fit``, ``score``, ``_arrays`` and
    ``_from_saved``."""

    kind: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.kind:
            _REGISTRY[cls.kind] = cls

    def predict(self, X, threshold: float = 0.5) -> np.ndarray:
        """True where the score reaches ``threshold``."""
        return self.score(X) >= threshold

    # --- saving ---------------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> None:
        """Write the fitted scorer to one ``.npz`` file (atomically; no pickle)."""
        self._check_fitted()
        arrays, meta = self._arrays()
        save_npz(path, arrays, {"format": "toolsub.scorer", "kind": self.kind,
                                "toolsub": __version__, **meta})

    @classmethod
    def load(cls, path: str | os.PathLike) -> Scorer:
        arrays, meta = load_npz(path)
        if meta.get("format") != "toolsub.scorer" or meta.get("kind") not in _REGISTRY:
            raise DataFormatError(path, f"not a toolsub scorer file (kind {meta.get('kind')!r})")
        target = _REGISTRY[meta["kind"]]
        if cls is not Scorer and not issubclass(target, cls):
            raise DataFormatError(path, f"holds a {meta['kind']!r} scorer, not {cls.kind!r}")
        try:
            return target._from_saved(arrays, meta)
        except (KeyError, TypeError, ValueError) as exc:
            raise DataFormatError(path, f"incomplete scorer file ({exc})") from None

    def _check_fitted(self) -> None:
        if not hasattr(self, "scaler_"):
            raise NotFittedError(f"this {type(self).__name__} is not fitted: call fit() first")

    def _check_input(self, X) -> np.ndarray:
        self._check_fitted()
        X = np.asarray(X, dtype=np.float64)
        if X.ndim == 1:
            X = X[None, :]
        if X.ndim != 2 or X.shape[1] != self.scaler_.mean.shape[0]:
            raise ValueError(f"expected (n, {self.scaler_.mean.shape[0]}) features, got "
                             f"{X.shape}")
        if not np.isfinite(X).all():
            raise ValueError("features hold NaN or infinite values")
        return X


def load_scorer(path: str | os.PathLike) -> Scorer:
    """Load any saved scorer, whatever its kind."""
    return Scorer.load(path)


def fit_standardiser(X: np.ndarray) -> Standardiser:
    """Mean and standard deviation per feature, as scikit-learn's StandardScaler (a feature
    with zero variance keeps scale 1)."""
    mean = X.mean(axis=0)
    var = X.var(axis=0)
    scale = np.sqrt(var)
    scale[scale == 0] = 1.0
    return Standardiser(mean=mean, scale=scale, var=var, n_samples_seen=len(X))


def check_training_data(X, y) -> tuple[np.ndarray, np.ndarray]:
    X = np.asarray(X, dtype=np.float64)
    y = np.asarray(y)
    if X.ndim != 2 or len(X) != len(y) or len(X) == 0:
        raise ValueError(f"X must be (n, d) and y (n,), got {X.shape} and {y.shape}")
    if not np.isfinite(X).all():
        raise ValueError("training features hold NaN or infinite values")
    return X, y


def config_to_dict(config) -> dict:
    return dataclasses.asdict(config)


def config_from_dict(data: dict):
    schedules = {k: Schedule(**v) for k, v in data["schedules"].items()}
    fields = {**data, "schedules": schedules, "hidden": tuple(data["hidden"])}
    cls = DualConfig if "distance" in data else SimpleConfig
    return cls(**fields)


def scaler_arrays(scaler: Standardiser) -> dict[str, np.ndarray]:
    return {"scaler_mean": scaler.mean, "scaler_scale": scaler.scale}


def scaler_from_arrays(arrays: dict[str, np.ndarray]) -> Standardiser:
    return Standardiser(mean=arrays["scaler_mean"], scale=arrays["scaler_scale"])
