"""What every scorer shares: the estimator contract, input checks, saving and loading.

A *scorer* is fitted for one action on labelled examples and maps inputs to a suitability in
[0, 1]. Scorers follow scikit-learn's estimator contract (without importing it):
``__init__`` only stores parameters (so ``get_params``/``set_params``, ``sklearn.base.clone``
and model selection work), ``fit(X, y)`` returns the scorer
and sets attributes ending in ``_``, ``y`` is always the 0/1 suitability for the action, and
randomness enters through ``random_state``::

    scorer = DualScorer(SHAPE_DUAL, random_state=0).fit(X, y, groups=objects)
    scorer.score(X_new)          # (n,) in [0, 1], numpy only
    scorer.accuracy(X_new, y_new)  # the mean accuracy of predict() against y_new
    scorer.save("cut.npz"); load_scorer("cut.npz")

``X`` is a matrix, or a :class:`~toolsub.features.steps.Features` that names what it holds. A
scorer fitted on (or built for) one feature kind, such as the released material networks for
``"spectrum-derivative"``, refuses other kinds and bare arrays (``feature_kind_``).

Saved scorers are single ``.npz`` files (arrays plus JSON metadata, no pickle).
"""

from __future__ import annotations

import dataclasses
import inspect
import os
from typing import ClassVar

import numpy as np

from toolsub import __version__
from toolsub.errors import DataFormatError, ToolsubError
from toolsub.features.steps import unwrap
from toolsub.io.npz_store import load_npz, save_npz
from toolsub.models.config import config_from_dict, config_to_dict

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


class NotFittedError(ToolsubError, RuntimeError):
    """A scorer used before ``fit`` (or ``load``)."""


class Estimator:
    """scikit-learn's estimator contract without importing scikit-learn (about a second, which
    every ``toolsub rank`` would pay): parameters are the arguments of ``__init__``, stored
    unchanged; ``get_params``/``set_params`` as in ``sklearn.base.BaseEstimator``, so that
    ``sklearn.base.clone``, grid searches and cross-validation work on scorers."""

    @classmethod
    def _get_param_names(cls) -> list[str]:
        signature = inspect.signature(cls.__init__)
        return sorted(p.name for p in signature.parameters.values()
                      if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD))

    def get_params(self, deep: bool = True) -> dict:
        params = {}
        for name in self._get_param_names():
            value = getattr(self, name)
            if deep and hasattr(value, "get_params") and not isinstance(value, type):
                params.update({f"{name}__{k}": v for k, v in value.get_params().items()})
            params[name] = value
        return params

    def set_params(self, **params):
        valid = self._get_param_names()
        nested: dict[str, dict] = {}
        for key, value in params.items():
            name, _, sub = key.partition("__")
            if name not in valid:
                raise ValueError(f"invalid parameter {name!r} for {type(self).__name__}; "
                                 f"valid parameters are {valid}")
            if sub:
                nested.setdefault(name, {})[sub] = value
            else:
                setattr(self, name, value)
        for name, sub_params in nested.items():
            getattr(self, name).set_params(**sub_params)
        return self

    def __sklearn_tags__(self):
        # Only scikit-learn calls this, so importing it here costs nothing elsewhere.
        from sklearn.utils import ClassifierTags, InputTags, Tags, TargetTags

        return Tags(estimator_type="classifier", target_tags=TargetTags(required=True),
                    transformer_tags=None, regressor_tags=None,
                    classifier_tags=ClassifierTags(), input_tags=InputTags())

    def __repr__(self) -> str:
        shown = ", ".join(f"{k}={v!r}" for k, v in self.get_params(deep=False).items()
                          if not dataclasses.is_dataclass(v))
        return f"{type(self).__name__}({shown})"


class Scorer(Estimator):
    """Base class: subclasses set ``kind`` and implement ``fit``, ``suitability``, ``_arrays``
    and ``_restore`` (which sets the fitted attributes from saved arrays and metadata).
    Fitting or loading also sets ``classes_`` (``[0, 1]``, as scikit-learn expects of a fitted
    classifier); an unfitted scorer has none."""

    kind: ClassVar[str] = ""
    # scikit-learn's model selection treats scorers as binary classifiers of suitability.
    _estimator_type: ClassVar[str] = "classifier"

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.kind:
            _REGISTRY[cls.kind] = cls

    def score(self, X) -> np.ndarray:
        """Suitability of each input, ``(n,)`` in [0, 1] (:meth:`suitability`). For the
        accuracy against labels use :meth:`accuracy` (and, in scikit-learn's model selection,
        ``scoring="accuracy"`` or ``"roc_auc"``: its default would call ``score(X, y)``)."""
        return self.suitability(X)

    def accuracy(self, X, y, sample_weight=None) -> float:
        """The mean accuracy of :meth:`predict` against the 0/1 suitability ``y``."""
        correct = np.asarray(self.predict(X)).astype(int) == np.asarray(y).astype(int)
        return float(np.average(correct, weights=sample_weight))

    def suitability(self, X) -> np.ndarray:
        """``(n,)`` scores in [0, 1]; subclasses implement it."""
        raise NotImplementedError

    def predict(self, X, threshold: float = 0.5) -> np.ndarray:
        """1 where the score reaches ``threshold``, else 0."""
        return (self.suitability(X) >= threshold).astype(int)

    def predict_proba(self, X) -> np.ndarray:
        """``(n, 2)``: the probabilities of unsuitable and suitable (scikit-learn's layout)."""
        s = self.suitability(X)
        return np.stack([1 - s, s], axis=1)

    def decision_function(self, X) -> np.ndarray:
        return self.suitability(X)

    # --- inputs ---------------------------------------------------------------------------
    def _training_data(self, X, y) -> tuple[np.ndarray, np.ndarray]:
        """``X`` as a matrix (recording its feature kind) and ``y`` as 0/1 labels."""
        matrix, kind = unwrap(X, getattr(self, "feature_kind", None))
        self.feature_kind_ = kind if kind is not None else getattr(self, "feature_kind", None)
        matrix = np.asarray(matrix, dtype=np.float64)
        y = np.asarray(y)
        if matrix.ndim != 2 or len(matrix) != len(y) or len(matrix) == 0:
            raise ValueError(f"X must be (n, d) and y (n,), got {matrix.shape} and {y.shape}")
        if not np.isfinite(matrix).all():
            raise ValueError("training features hold NaN or infinite values")
        if y.dtype.kind not in "biuf" or not np.isin(y, (0, 1)).all():
            raise ValueError("y must be the 0/1 suitability of each example for the action")
        self._set_classes()
        return matrix, y.astype(int)

    def _check_input(self, X) -> np.ndarray:
        self._check_fitted()
        matrix, _ = unwrap(X, getattr(self, "feature_kind_", None))
        X = np.asarray(matrix, dtype=np.float64)
        if X.ndim == 1:
            X = X[None, :]
        width = self.scaler_.mean.shape[0]
        if X.ndim != 2 or X.shape[1] != width:
            raise ValueError(f"expected (n, {width}) features, got {X.shape}")
        if not np.isfinite(X).all():
            raise ValueError("features hold NaN or infinite values")
        return X

    def _set_classes(self) -> None:
        # A fitted attribute, not a class one: an unfitted scorer must not look fitted to
        # scikit-learn (which reads classes_). Suitability is always 0/1, whatever y held.
        self.classes_ = np.array([0, 1])

    def _check_fitted(self) -> None:
        if not hasattr(self, "scaler_"):
            raise NotFittedError(f"this {type(self).__name__} is not fitted: call fit() first")

    # --- saving ---------------------------------------------------------------------------
    def save(self, path: str | os.PathLike, meta: dict | None = None) -> None:
        """Write the fitted scorer to one ``.npz`` file (atomically; no pickle). ``meta``
        adds JSON-ready facts (the action, the training data) to its metadata."""
        self._check_fitted()
        arrays, own = self._arrays()
        save_npz(path, {**self.scaler_.to_arrays(), **arrays},
                 {**(meta or {}), "format": "toolsub.scorer", "kind": self.kind,
                  "toolsub": __version__, "params": self._params_meta(),
                  "feature_kind": getattr(self, "feature_kind_", None), **own})

    @classmethod
    def load(cls, path: str | os.PathLike) -> Scorer:
        arrays, meta = load_npz(path)
        return cls.from_saved(arrays, meta, path)

    @classmethod
    def from_saved(cls, arrays: dict, meta: dict, path) -> Scorer:
        """A scorer from the arrays and metadata of a saved file (``path`` names it in
        errors)."""
        from toolsub.models.scaler import Standardiser

        if meta.get("format") != "toolsub.scorer" or meta.get("kind") not in _REGISTRY:
            raise DataFormatError(path, f"not a toolsub scorer file (kind {meta.get('kind')!r})")
        target = _REGISTRY[meta["kind"]]
        if cls is not Scorer and not issubclass(target, cls):
            raise DataFormatError(path, f"holds a {meta['kind']!r} scorer, not {cls.kind!r}")
        try:
            scorer = target(**target._params_from_meta(meta["params"]))
            scorer.scaler_ = Standardiser.from_arrays(arrays)
            scorer.feature_kind_ = meta.get("feature_kind")
            scorer._restore(arrays, meta)
            scorer._set_classes()
            _check_saved_arrays(arrays)
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
            raise DataFormatError(path, f"incomplete or corrupt scorer file ({exc})") from None
        return scorer

    def _params_meta(self) -> dict:
        return {k: config_to_dict(v) if dataclasses.is_dataclass(v) else v
                for k, v in self.get_params(deep=False).items() if k != "table"}

    @classmethod
    def _params_from_meta(cls, params: dict) -> dict:
        return {k: config_from_dict(v) if isinstance(v, dict) and "class" in v else v
                for k, v in params.items()}


def _check_saved_arrays(arrays: dict) -> None:
    """Numbers a scorer cannot score with are refused at load time, not met as NaN scores."""
    for name, array in arrays.items():
        if array.dtype.kind not in "biuf":
            raise ValueError(f"array {name!r} is not numeric ({array.dtype})")
        if array.dtype.kind == "f" and not np.isfinite(array).all():
            raise ValueError(f"array {name!r} holds NaN or infinite values")
    scale = arrays["scaler_scale"]
    if scale.ndim != 1 or not (scale > 0).all() or \
            arrays["scaler_mean"].shape != scale.shape:
        raise ValueError("the scaler's scale must be positive, one per feature")


def load_scorer(path: str | os.PathLike) -> Scorer:
    """Load any saved scorer, whatever its kind."""
    return Scorer.load(path)


def network_meta(scorer) -> dict:
    """What a saved network scorer records besides its parameters: its training history."""
    return {"history": scorer.history_.to_meta()}
