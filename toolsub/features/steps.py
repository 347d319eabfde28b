"""Feature steps: what turns a candidate's raw data into the matrix a scorer was trained on.

>>> step = EsfStep(seed=0, draws=1)
>>> shape = step(clouds)                      # Features("esf", (n, 640))
>>> step = DerivativeStep(SCIO_WAVELENGTHS)
>>> material = step(spectra, wavelengths)     # Features("spectrum-derivative", (n, 331))

A :class:`Features` is a matrix that says what it holds. Scorers built for one kind refuse
another, and refuse bare arrays altogether, so raw spectra can never reach a network that
expects their derivative by accident (they would saturate it and score 1.0 without a word).
A step is a small frozen value: it saves into a model's manifest as JSON (:meth:`to_meta`) and
comes back with :func:`toolsub.features.step_meta.step_from_meta`, which knows every family
of step (a step's kind before any ``:``: "descriptors:esf+d2" is of the "descriptors" family).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from toolsub.errors import ToolsubError
from toolsub.io.esf_csv import ESF_LENGTH
from toolsub.io.limits import MAX_SEED, check_draws, check_seed

ESF_KIND = "esf"
DERIVATIVE_KIND = "spectrum-derivative"
#: The SCiO's grid: 331 bands, 740-1070 nm, 1 nm apart (what the released networks expect).
SCIO_WAVELENGTHS = np.arange(740.0, 1071.0)
#: ESF draws that toolsub's own shape models average per cloud (``toolsub train --method
#: paper``, the real-object study's methods, ESF blocks among the descriptors): where the
#: spread of a score across seeds has fallen to about a third of one draw's, for 8 times one
#: ESF's time (docs/benchmarks.md, block esf-stability).
STABLE_ESF_DRAWS = 8
# ESF draws of one descriptor use seeds this far apart: glibc's srand(0) and srand(1) give the
# same sequence, and no two seeds seed, seed + 7919 k can be exactly {0, 1}.
_DRAW_STRIDE = 7919


class FeatureKindError(ToolsubError, ValueError):
    """Features of one kind given where another is expected (or a bare array where a kind is)."""


@dataclass(frozen=True, eq=False)
class Features:
    """A ``(n, d)`` feature matrix and the name of what it holds (``"esf"``, ...).

    Wrap a precomputed matrix yourself only when you know what it is:
    ``Features("esf", table.features)``.
    """

    kind: str
    values: np.ndarray

    def __post_init__(self):
        values = np.asarray(self.values, dtype=np.float64)
        if values.ndim == 1:
            values = values[None, :]
        if values.ndim != 2:
            raise ValueError(f"features must be a (n, d) matrix, got shape {values.shape}")
        object.__setattr__(self, "values", values)

    def __len__(self) -> int:
        return len(self.values)

    def rows(self, index) -> Features:
        return Features(self.kind, self.values[index])


def unwrap(X, expected_kind: str | None) -> tuple[np.ndarray, str | None]:
    """``(matrix, kind)`` of a scorer's input; refuses a wrong kind, and a bare array when a
    kind is expected."""
    if isinstance(X, Features):
        if expected_kind is not None and X.kind != expected_kind:
            raise FeatureKindError(f"this scorer takes {expected_kind!r} features, not "
                                   f"{X.kind!r}")
        return X.values, X.kind
    if expected_kind is not None:
        raise FeatureKindError(
            f"this scorer takes {expected_kind!r} features: score candidates through a "
            f"ToolModel (raw points or spectra), or wrap a matrix you know holds them as "
            f"Features({expected_kind!r}, X)")
    return X, None


@dataclass(frozen=True)
class EsfStep:
    """ESF of point clouds, averaged over ``draws`` seeded draws (1 = a single ESF, as the
    paper). Draw ``k`` uses seed ``seed + 7919 k``."""

    seed: int = 0
    draws: int = 1
    kind = ESF_KIND
    modality = "shape"

    def __post_init__(self):
        object.__setattr__(self, "seed", check_seed(self.seed))
        object.__setattr__(self, "draws", check_draws(self.draws))

    def draw_seeds(self) -> list[int]:
        return [(self.seed + _DRAW_STRIDE * k) & MAX_SEED for k in range(self.draws)]

    def __call__(self, clouds: Sequence[np.ndarray], names: Sequence[str] | None = None,
                 n_jobs: int = 1) -> Features:
        from toolsub.features.esf import esf_many

        clouds = list(clouds)
        total = sum(esf_many(clouds, seed, n_jobs, names=names).astype(np.float64)
                    for seed in self.draw_seeds())
        return Features(ESF_KIND, total / self.draws if clouds else np.empty((0, 640)))

    def width(self) -> int:
        """Features per cloud."""
        return ESF_LENGTH

    def to_meta(self) -> dict:
        return {"kind": ESF_KIND, "seed": int(self.seed), "draws": int(self.draws)}


def with_esf_draws(step, draws: int):
    """``step`` averaging ``draws`` ESF draws at its own seed when it is an :class:`EsfStep`;
    any other step (descriptor blocks, a spectral step) as it is.

    >>> with_esf_draws(EsfStep(seed=3, draws=1), 8)
    EsfStep(seed=3, draws=8)
    """
    return EsfStep(seed=step.seed, draws=draws) if isinstance(step, EsfStep) else step


#: The authors' ESF: one draw of seed 0 per cloud, as their released tables' rows and networks
#: were computed (the released variant's scoring step, a data set's tables made from clouds).
RELEASED_ESF = EsfStep(seed=0, draws=1)


@dataclass(frozen=True, eq=False)
class DerivativeStep:
    """The first derivative of spectra (:func:`~toolsub.features.spectra.first_derivative`),
    accepted only on the wavelength grid the model was trained on."""

    wavelengths: np.ndarray
    scheme: str = "forward"
    kind = DERIVATIVE_KIND
    modality = "material"
    #: Wavelengths may differ from the trained grid by this much (nm): rounding in exports.
    tolerance_nm = 1e-3

    def __post_init__(self):
        w = np.asarray(self.wavelengths, dtype=np.float64)
        if w.ndim != 1 or len(w) < 2 or not np.isfinite(w).all() or not (np.diff(w) > 0).all():
            raise ValueError("wavelengths must be a list of at least two increasing numbers")
        if self.scheme not in ("forward", "central"):
            raise ValueError(f"scheme must be 'forward' or 'central', not {self.scheme!r}")
        object.__setattr__(self, "wavelengths", w)

    def check_grid(self, wavelengths, source: str = "the spectra") -> None:
        w = np.asarray(wavelengths, dtype=np.float64).ravel()
        if w.shape != self.wavelengths.shape:
            raise FeatureKindError(
                f"{source} have {len(w)} bands; the material model was trained on "
                f"{len(self.wavelengths)} ({self._grid()})")
        worst = float(np.max(np.abs(w - self.wavelengths))) if len(w) else 0.0
        if worst > self.tolerance_nm:
            raise FeatureKindError(
                f"{source} are on another wavelength grid ({w[0]:g}-{w[-1]:g} nm) than the "
                f"material model ({self._grid()}); off by up to {worst:g} nm")

    def __call__(self, spectra: np.ndarray, wavelengths: np.ndarray,
                 source: str = "the spectra") -> Features:
        from toolsub.features.spectra import first_derivative

        self.check_grid(wavelengths, source)
        return Features(DERIVATIVE_KIND,
                        first_derivative(spectra, self.wavelengths, scheme=self.scheme))

    def width(self) -> int:
        """Features per spectrum: one per band."""
        return len(self.wavelengths)

    def _grid(self) -> str:
        w = self.wavelengths
        return f"{len(w)} bands, {w[0]:g}-{w[-1]:g} nm" if len(w) else "no bands"

    def to_meta(self) -> dict:
        return {"kind": DERIVATIVE_KIND, "scheme": self.scheme,
                "wavelengths": [float(v) for v in self.wavelengths]}

    def __eq__(self, other) -> bool:
        return isinstance(other, DerivativeStep) and self.scheme == other.scheme and \
            np.array_equal(self.wavelengths, other.wavelengths)

    def __hash__(self) -> int:
        return hash((self.scheme, self.wavelengths.tobytes()))


@dataclass(frozen=True, eq=False)
class _RememberingStep:
    """A step that remembers the rows it computed, in ``memo`` (shared by many wrappers):
    the wrapped step's kind, width and meta, and a key naming the step itself."""

    step: object
    memo: dict = field(default_factory=dict, repr=False)
    step_key: str = field(init=False, repr=False)

    def __post_init__(self):
        import json

        object.__setattr__(self, "step_key", json.dumps(self.step.to_meta(), sort_keys=True))

    @property
    def kind(self) -> str:
        return self.step.kind

    @property
    def modality(self) -> str:
        return self.step.modality

    def width(self) -> int:
        return self.step.width()

    def to_meta(self) -> dict:
        return self.step.to_meta()


class MemoisedStep(_RememberingStep):
    """A shape step that remembers each cloud's row (keyed by the cloud's bytes and the step),
    for scoring the same clouds with many models: experiment 3 scores 30 clouds with dozens
    of model sets, and each row is computed once, by the wrapped step itself.

    >>> memo = {}
    >>> step = MemoisedStep(EsfStep(seed=0, draws=8), memo)
    """

    def __call__(self, clouds: Sequence[np.ndarray], names: Sequence[str] | None = None,
                 n_jobs: int = 1) -> Features:
        import hashlib

        clouds = list(clouds)
        keys = [(self.step_key, hashlib.sha256(np.ascontiguousarray(c).tobytes()).hexdigest() +
                 str(c.shape)) for c in clouds]
        todo = [i for i, key in enumerate(keys) if key not in self.memo]
        if todo:
            rows = self.step([clouds[i] for i in todo],
                             names=[names[i] for i in todo] if names else None,
                             n_jobs=n_jobs).values
            for i, row in zip(todo, rows):
                self.memo[keys[i]] = row
        return Features(self.kind, np.stack([self.memo[k] for k in keys]) if keys
                        else np.empty((0, self.width())))


class MemoisedSpectralStep(_RememberingStep):
    """A material step that remembers the rows it computed for each call's spectra (keyed by
    the values of the spectra and the wavelengths given, and the step): experiment 3 scores the
    same 30 readings, one at a time, with hundreds of models, and a chemometric chain on one
    reading takes milliseconds each time. A grid the step refuses is refused at its first
    call, as ever.

    >>> step = MemoisedSpectralStep(ChemometricStep(wavelengths, chain), memo)
    """

    def __call__(self, spectra: np.ndarray, wavelengths: np.ndarray,
                 source: str = "the spectra") -> Features:
        x = np.ascontiguousarray(spectra, dtype=np.float64)
        w = np.ascontiguousarray(wavelengths, dtype=np.float64)
        key = (self.step_key, x.tobytes(), x.shape, w.tobytes())
        if key not in self.memo:
            self.memo[key] = self.step(spectra, wavelengths, source=source).values
        return Features(self.kind, self.memo[key])
