"""Tool models: per action, a shape scorer and a material scorer with the feature steps they
need, so that candidates are scored from their raw points and spectra.

>>> from toolsub import published
>>> from toolsub.toolmodel import Candidate
>>> hit = published.model_set()["hit"]         # a ToolModel (the authors' networks)
>>> scores = hit.score([Candidate("mallet", points=cloud, spectrum=s, wavelengths=w),
...                     Candidate("ladle", esf=row)])            # precomputed ESF, named so
>>> scores.to_frame()                          # name, shape, material, combined, basis
>>> scores.ranking()                           # best first

Tool models of several actions make a model set (:class:`toolsub.modelset.ModelSet`, one
folder). Scoring needs numpy only: TensorFlow is never imported.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from toolsub.actions import MODALITIES
from toolsub.errors import ToolsubError
from toolsub.features.steps import DERIVATIVE_KIND, ESF_KIND, Features, with_esf_draws
from toolsub.fusion import Fusion


# --- candidates ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Candidate:
    """One object to score: a name and raw data, or features computed before.

    Shape: ``points`` (an ``(N, 3)`` cloud) or ``esf`` (its 640 ESF values). Material:
    ``spectrum`` with its ``wavelengths`` (nm), or ``spectrum_derivative`` (the material input
    itself). Precomputed features are only ever taken from the fields named for them.
    """

    name: str
    points: np.ndarray | None = None
    spectrum: np.ndarray | None = None
    wavelengths: np.ndarray | None = None
    esf: np.ndarray | None = None
    spectrum_derivative: np.ndarray | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise ToolsubError(f"a candidate needs a non-empty name, not {self.name!r}")
        if self.points is not None and self.esf is not None:
            raise ToolsubError(f"{self.name}: give points or esf, not both")
        if self.spectrum is not None and self.spectrum_derivative is not None:
            raise ToolsubError(f"{self.name}: give spectrum or spectrum_derivative, not both")
        if self.spectrum is not None and self.wavelengths is None:
            raise ToolsubError(f"{self.name}: a spectrum needs its wavelengths (nm)")

    @property
    def has_shape(self) -> bool:
        return self.points is not None or self.esf is not None

    @property
    def has_material(self) -> bool:
        return self.spectrum is not None or self.spectrum_derivative is not None


@dataclass(frozen=True)
class CandidateScores:
    """Scores of a candidate set, row-aligned with the candidates.

    ``combined`` is shape x material where both are known; a candidate without a spectrum is
    scored on shape alone (``basis`` says "shape only"), one without a shape on material alone.
    Missing scores are NaN.
    """

    action: str
    names: list[str]
    shape: np.ndarray
    material: np.ndarray
    combined: np.ndarray
    basis: list[str]

    def ranking(self) -> list[int]:
        """Candidate indices, best combined score first (ties: input order; candidates with
        no score at all last)."""
        return sorted(range(len(self.names)),
                      key=lambda i: (bool(np.isnan(self.combined[i])),
                                     0.0 if np.isnan(self.combined[i]) else -self.combined[i],
                                     i))

    def to_frame(self):
        """A pandas DataFrame, one row per candidate in ranking order, with its rank."""
        import pandas as pd

        order = self.ranking()
        return pd.DataFrame({
            "rank": np.arange(1, len(order) + 1), "name": [self.names[i] for i in order],
            "combined": self.combined[order], "shape": self.shape[order],
            "material": self.material[order], "basis": [self.basis[i] for i in order]})


# --- one modality ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class ModalityModel:
    """A fitted scorer and the feature step that makes its input."""

    scorer: object
    #: A feature step (:mod:`toolsub.features.steps`): ESF, a descriptor set, a spectral step.
    step: object
    training_data: dict = field(default_factory=dict)

    def __post_init__(self):
        kind = getattr(self.scorer, "feature_kind_", None)
        if kind is not None and kind != self.step.kind:
            raise ToolsubError(f"a scorer of {kind!r} features cannot use a {self.step.kind!r} "
                               f"step")
        scaler = getattr(self.scorer, "scaler_", None)
        width = self.step.width()
        if scaler is not None and len(scaler.mean) != width:
            raise ToolsubError(f"the scorer takes {len(scaler.mean)} features, its "
                               f"{self.step.kind!r} step makes {width}")


class ToolModel:
    """The shape and material models of one action. Either may be None (e.g. a new action
    trained from clouds only). ``fusion`` joins their scores (:mod:`toolsub.fusion`; the
    paper's product unless given)."""

    def __init__(self, action: str, shape: ModalityModel | None = None,
                 material: ModalityModel | None = None, fusion: Fusion | None = None):
        if shape is None and material is None:
            raise ToolsubError(f"tool model {action!r} has neither a shape nor a material model")
        self.action = action
        self.shape = shape
        self.material = material
        self.fusion = fusion if fusion is not None else Fusion()

    def __repr__(self) -> str:
        parts = [m for m in MODALITIES if getattr(self, m) is not None]
        return f"ToolModel({self.action!r}, {' + '.join(parts)})"

    def with_esf_draws(self, draws: int) -> ToolModel:
        """This model with its shape step averaging ``draws`` ESF draws (same seed): a score
        that depends less on the draw, for ``draws`` times the ESF time (``make
        bench-stability`` measures both). Any other shape step is kept as it is."""
        if self.shape is None:
            return self
        return self.with_shape_step(with_esf_draws(self.shape.step, draws))

    def with_shape_step(self, step) -> ToolModel:
        """This model with its shape scorer fed by ``step`` (a step of the same kind: another
        ESF draw count, a :class:`~toolsub.features.steps.MemoisedStep` around its own)."""
        if self.shape is None:
            raise ToolsubError(f"tool model {self.action!r} has no shape model")
        return ToolModel(self.action, ModalityModel(self.shape.scorer, step,
                                                    self.shape.training_data), self.material,
                         self.fusion)

    def with_material_step(self, step) -> ToolModel:
        """This model with its material scorer fed by ``step`` (a step of the same kind: a
        :class:`~toolsub.features.steps.MemoisedSpectralStep` around its own)."""
        if self.material is None:
            raise ToolsubError(f"tool model {self.action!r} has no material model")
        return ToolModel(self.action, self.shape, ModalityModel(
            self.material.scorer, step, self.material.training_data), self.fusion)

    def score(self, candidates: Sequence[Candidate], n_jobs: int = 1) -> CandidateScores:
        """Shape, material and combined scores of ``candidates`` (ESF on ``n_jobs`` threads)."""
        candidates = list(candidates)
        n = len(candidates)
        shape = np.full(n, np.nan)
        material = np.full(n, np.nan)
        if self.shape is not None:
            rows = [i for i, c in enumerate(candidates) if c.has_shape]
            if rows:
                shape[rows] = self.shape.scorer.score(self._shape_features(
                    [candidates[i] for i in rows], n_jobs))
        if self.material is not None:
            rows = [i for i, c in enumerate(candidates) if c.has_material]
            if rows:
                material[rows] = self.material.scorer.score(self._material_features(
                    [candidates[i] for i in rows]))
        combined, basis = self.fusion.combine(shape, material)
        return CandidateScores(self.action, [c.name for c in candidates], shape, material,
                               combined, basis)

    def _shape_features(self, candidates: list[Candidate], n_jobs: int):
        step = self.shape.step
        out = np.empty((len(candidates), step.width()))
        raw = [i for i, c in enumerate(candidates) if c.points is not None]
        given = [i for i, c in enumerate(candidates) if c.points is None]
        if given and step.kind != ESF_KIND:
            raise ToolsubError(f"{candidates[given[0]].name}: this {self.action!r} model "
                               f"computes {step.kind!r} features from the points; give the "
                               f"cloud, not ESF values")
        if raw:
            out[raw] = step([candidates[i].points for i in raw],
                            names=[candidates[i].name for i in raw], n_jobs=n_jobs).values
        for i in given:
            out[i] = _feature_row(candidates[i], "esf", candidates[i].esf, step.width())
        return Features(step.kind, out)

    def _material_features(self, candidates: list[Candidate]):
        step = self.material.step
        out = np.empty((len(candidates), step.width()))
        given = [c for c in candidates if c.spectrum is None]
        if given and step.kind != DERIVATIVE_KIND:
            raise ToolsubError(f"{given[0].name}: this {self.action!r} model computes "
                               f"{step.kind!r} features from the spectrum; give the "
                               f"spectrum, not its derivative")
        for i, c in enumerate(candidates):
            if c.spectrum is not None:
                spectrum = _feature_row(c, "spectrum", c.spectrum, len(np.ravel(c.wavelengths)))
                out[i] = step(spectrum, c.wavelengths, source=f"{c.name}: the spectrum").values
            else:
                out[i] = _feature_row(c, "spectrum_derivative", c.spectrum_derivative,
                                      step.width())
        return Features(step.kind, out)


def _feature_row(candidate: Candidate, what: str, values, width: int) -> np.ndarray:
    row = np.asarray(values, dtype=np.float64).ravel()
    if row.shape != (width,):
        raise ToolsubError(f"{candidate.name}: {what} has {row.size} values, expected {width}")
    if not np.isfinite(row).all():
        raise ToolsubError(f"{candidate.name}: {what} holds NaN or infinite values")
    return row


def fingerprint(X, y, groups=None) -> dict:
    """A training table's fingerprint for the manifest: rows, objects, and a SHA-256 of the
    numbers (so two model sets can be told apart by what they were trained on)."""
    X = np.ascontiguousarray(np.asarray(getattr(X, "values", X), dtype=np.float64))
    y = np.ascontiguousarray(np.asarray(y, dtype=np.int64))
    digest = hashlib.sha256(X.tobytes() + y.tobytes())
    facts = {"rows": int(len(X)), "positives": int((y == 1).sum())}
    if groups is not None:
        digest.update("\n".join(map(str, groups)).encode())
        facts["objects"] = int(len(set(map(str, groups))))
    return {**facts, "sha256": digest.hexdigest()}
