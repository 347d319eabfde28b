"""Tool models: per action, a shape scorer and a material scorer with the feature steps they
need, so that candidates are scored from their raw points and spectra.

>>> from toolsub.toolmodel import Candidate, ModelSet
>>> models = ModelSet.published()              # the authors' networks (``make data``)
>>> hit = models["hit"]                        # a ToolModel
>>> scores = hit.score([Candidate("mallet", points=cloud, spectrum=s, wavelengths=w),
...                     Candidate("ladle", esf=row)])            # precomputed ESF, named so
>>> scores.to_frame()                          # name, shape, material, combined, basis
>>> scores.ranking()                           # best first

A *model set* holds several actions, saves to one folder (``manifest.json`` plus one ``.npz``
per action and modality, no pickle) and loads back with every file's checksum verified. The
manifest records, per model, the action, the modality, the scorer, the feature step and its
parameters, the training data's fingerprint and the toolsub version that wrote it. Scoring
needs numpy only: TensorFlow is never imported.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from toolsub import __version__
from toolsub.errors import DataFormatError, ToolsubError, UnknownActionError
from toolsub.features.steps import (DERIVATIVE_KIND, ESF_KIND, DerivativeStep, EsfStep,
                                    Features, step_from_meta)
from toolsub.io.files import sha256_file, write_atomically
from toolsub.io.npz_store import load_npz

MODALITIES = ("shape", "material")
STEP_KINDS = {"shape": ESF_KIND, "material": DERIVATIVE_KIND}
MANIFEST = "manifest.json"
MANIFEST_FORMAT = "toolsub.modelset"
MANIFEST_VERSION = 1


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
    step: EsfStep | DerivativeStep
    training_data: dict = field(default_factory=dict)

    def __post_init__(self):
        kind = getattr(self.scorer, "feature_kind_", None)
        if kind is not None and kind != self.step.kind:
            raise ToolsubError(f"a scorer of {kind!r} features cannot use a {self.step.kind!r} "
                               f"step")
        scaler = getattr(self.scorer, "scaler_", None)
        width = 640 if self.step.kind == ESF_KIND else len(getattr(self.step, "wavelengths", []))
        if scaler is not None and len(scaler.mean) != width:
            raise ToolsubError(f"the scorer takes {len(scaler.mean)} features, its "
                               f"{self.step.kind!r} step makes {width}")


class ToolModel:
    """The shape and material models of one action. Either may be None (e.g. a new action
    trained from clouds only)."""

    def __init__(self, action: str, shape: ModalityModel | None = None,
                 material: ModalityModel | None = None):
        if shape is None and material is None:
            raise ToolsubError(f"tool model {action!r} has neither a shape nor a material model")
        self.action = action
        self.shape = shape
        self.material = material

    def __repr__(self) -> str:
        parts = [m for m in MODALITIES if getattr(self, m) is not None]
        return f"ToolModel({self.action!r}, {' + '.join(parts)})"

    def with_esf_draws(self, draws: int) -> ToolModel:
        """This model with its shape step averaging ``draws`` ESF draws (same seed): a score
        that depends less on the draw, for ``draws`` times the ESF time (``make
        bench-stability`` measures both)."""
        if self.shape is None or not isinstance(self.shape.step, EsfStep):
            return self
        step = EsfStep(seed=self.shape.step.seed, draws=draws)
        return ToolModel(self.action, ModalityModel(self.shape.scorer, step,
                                                    self.shape.training_data), self.material)

    @classmethod
    def from_published(cls, action: str) -> ToolModel:
        """The authors' released networks for ``action`` (``make data`` converts them)."""
        return ModelSet.published()[action]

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
        combined, basis = combine(shape, material)
        return CandidateScores(self.action, [c.name for c in candidates], shape, material,
                               combined, basis)

    def _shape_features(self, candidates: list[Candidate], n_jobs: int):
        step = self.shape.step
        out = np.empty((len(candidates), 640))
        raw = [i for i, c in enumerate(candidates) if c.points is not None]
        given = [i for i, c in enumerate(candidates) if c.points is None]
        if raw:
            out[raw] = step([candidates[i].points for i in raw],
                            names=[candidates[i].name for i in raw], n_jobs=n_jobs).values
        for i in given:
            out[i] = _feature_row(candidates[i], "esf", candidates[i].esf, 640)
        return Features(ESF_KIND, out)

    def _material_features(self, candidates: list[Candidate]):
        step = self.material.step
        bands = len(step.wavelengths)
        out = np.empty((len(candidates), bands))
        for i, c in enumerate(candidates):
            if c.spectrum is not None:
                spectrum = _feature_row(c, "spectrum", c.spectrum, len(np.ravel(c.wavelengths)))
                out[i] = step(spectrum, c.wavelengths, source=f"{c.name}: the spectrum").values
            else:
                out[i] = _feature_row(c, "spectrum_derivative", c.spectrum_derivative, bands)
        return Features(DERIVATIVE_KIND, out)


def combine(shape: np.ndarray, material: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Shape x material where both are known, else whichever is (NaN if neither)."""
    both = ~np.isnan(shape) & ~np.isnan(material)
    combined = np.where(both, shape * material, np.where(np.isnan(shape), material, shape))
    basis = ["shape x material" if b else "shape only" if not np.isnan(s) else
             "material only" if not np.isnan(m) else "none"
             for b, s, m in zip(both, shape, material)]
    return combined, basis


def _feature_row(candidate: Candidate, what: str, values, width: int) -> np.ndarray:
    row = np.asarray(values, dtype=np.float64).ravel()
    if row.shape != (width,):
        raise ToolsubError(f"{candidate.name}: {what} has {row.size} values, expected {width}")
    if not np.isfinite(row).all():
        raise ToolsubError(f"{candidate.name}: {what} holds NaN or infinite values")
    return row


# --- model sets ------------------------------------------------------------------------------

class ModelSet:
    """Tool models for several actions, saved to and loaded from one folder.

    >>> models = ModelSet.load("my_models")     # or ModelSet.published()
    >>> models.actions                          # ('cut', 'flip', ...)
    >>> models["scoop"].score(candidates)
    >>> models.add(ToolModel("stir", shape=...)); models.save("my_models")
    """

    def __init__(self, models: Iterable[ToolModel] = (), name: str = "models"):
        self.name = name
        self._models: dict[str, ToolModel] = {}
        for model in models:
            self.add(model)

    @property
    def actions(self) -> tuple[str, ...]:
        return tuple(self._models)

    def __contains__(self, action: str) -> bool:
        return action.strip().lower() in self._models

    def __getitem__(self, action: str) -> ToolModel:
        key = action.strip().lower()
        if key not in self._models:
            raise UnknownActionError(
                f"the model set {self.name!r} has no model for action {action!r}; it has "
                f"{', '.join(self._models) or 'none'}")
        return self._models[key]

    def __len__(self) -> int:
        return len(self._models)

    def __repr__(self) -> str:
        return f"ModelSet({self.name!r}, actions={list(self._models)})"

    def copy(self) -> ModelSet:
        """A new set holding the same (immutable once fitted) tool models."""
        return ModelSet(self._models.values(), name=self.name)

    def add(self, model: ToolModel) -> None:
        """Add ``model`` (replacing the model set's model of the same action)."""
        self._models[model.action.strip().lower()] = model

    # --- files ---------------------------------------------------------------------------
    def save(self, folder: str | os.PathLike) -> Path:
        """Write the set to ``folder`` so that a reader sees the old set or the new one, never
        half of one: each model file is named by its content (``shape_cut-<sha>.npz``, so no
        file the old manifest names is overwritten), the manifest is replaced atomically last,
        and only then are files that no manifest entry names removed."""
        folder = Path(folder)
        if folder.exists() and not folder.is_dir():
            raise ToolsubError(f"{folder}: exists and is not a folder")
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ToolsubError(f"{folder}: cannot create the folder "
                               f"({exc.strerror or exc})") from None
        entries = []
        for action, model in self._models.items():
            for modality in MODALITIES:
                part = getattr(model, modality)
                if part is None:
                    continue
                facts = {"action": action, "modality": modality,
                         "features": part.step.to_meta(), "training_data": part.training_data}
                staging = folder / f".{modality}_{action}.npz.staging"
                part.scorer.save(staging, meta=facts)
                digest = sha256_file(staging)
                file = f"{modality}_{action}-{digest[:12]}.npz"
                os.replace(staging, folder / file)
                entries.append({**facts, "file": file, "scorer": part.scorer.kind,
                                "sha256": digest, "toolsub": __version__})
        manifest = {"format": MANIFEST_FORMAT, "version": MANIFEST_VERSION, "name": self.name,
                    "toolsub": __version__, "models": entries}
        write_atomically(folder / MANIFEST,
                         (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode())
        named = {e["file"] for e in entries}
        for stale in folder.glob("*.npz"):
            if stale.name not in named and stale.name.startswith(MODALITIES):
                stale.unlink()
        return folder

    @classmethod
    def load(cls, folder: str | os.PathLike) -> ModelSet:
        """Read a set written by :meth:`save`; every model file is checked against the
        manifest's checksum before it is read."""
        from toolsub.models.base import Scorer

        folder = Path(folder)
        manifest = read_manifest(folder)
        parts: dict[str, dict[str, ModalityModel]] = {}
        for entry in manifest["models"]:
            path = folder / entry["file"]
            if not path.is_file():
                raise DataFormatError(path, "listed in the manifest but missing")
            if sha256_file(path) != entry["sha256"]:
                raise DataFormatError(path, "checksum differs from the manifest's: the file is "
                                            "corrupt or was changed (for the released models, "
                                            "run `make data` to rebuild them)")
            arrays, meta = load_npz(path)
            if (meta.get("action"), meta.get("modality")) != (entry["action"], entry["modality"]):
                raise DataFormatError(path, "its action or modality differs from the manifest's")
            scorer = Scorer.from_saved(arrays, meta, path)
            try:
                step = step_from_meta(entry["features"])
                if step.kind != STEP_KINDS[entry["modality"]]:
                    raise ValueError(f"a {entry['modality']} model needs a "
                                     f"{STEP_KINDS[entry['modality']]!r} step, not {step.kind!r}")
                training = entry.get("training_data") or {}
                if not isinstance(training, dict):
                    raise ValueError("training_data is not an object")
                part = ModalityModel(scorer, step, dict(training))
            except (KeyError, TypeError, ValueError, ToolsubError) as exc:
                raise DataFormatError(path, f"unusable model entry ({exc})") from None
            found = parts.setdefault(entry["action"], {})
            if entry["modality"] in found:
                raise DataFormatError(folder / MANIFEST, f"two {entry['modality']} models for "
                                                         f"{entry['action']!r}")
            found[entry["modality"]] = part
        return cls((ToolModel(action, **found) for action, found in parts.items()),
                   name=str(manifest.get("name") or folder.name))

    @classmethod
    def published(cls) -> ModelSet:
        """The authors' released networks, converted by ``make data`` into
        ``data/published/``."""
        from toolsub import published

        return published.model_set()


def read_manifest(folder: Path) -> dict:
    """The checked manifest of a model-set folder."""
    path = folder / MANIFEST
    if not folder.is_dir():
        raise DataFormatError(folder, "no such model-set folder")
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DataFormatError(path, "missing: not a toolsub model set") from None
    except (OSError, ValueError) as exc:
        raise DataFormatError(path, f"not a readable manifest ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != MANIFEST_FORMAT:
        raise DataFormatError(path, "not a toolsub model-set manifest")
    if manifest.get("version") != MANIFEST_VERSION:
        raise DataFormatError(path, f"manifest version {manifest.get('version')!r}; this "
                                    f"toolsub reads version {MANIFEST_VERSION}")
    models = manifest.get("models")
    needed = ("action", "modality", "file", "sha256", "features")
    if not isinstance(models, list) or not all(
            isinstance(e, dict) and all(k in e for k in needed) for e in models):
        raise DataFormatError(path, f"every model entry needs {', '.join(needed)}")
    for entry in models:
        if not all(isinstance(entry[k], str) for k in ("action", "modality", "file", "sha256")):
            raise DataFormatError(path, "an entry's action, modality, file and sha256 must be "
                                        "text")
        if entry["modality"] not in MODALITIES or Path(entry["file"]).name != entry["file"] \
                or not entry["file"].endswith(".npz"):
            raise DataFormatError(path, f"bad entry for {entry['file']!r}")
    return manifest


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
