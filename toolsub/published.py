"""The authors' released networks, as scorers and as a model set.

>>> from toolsub import published
>>> scorer = published.load("shape", "cut")       # a fitted DualScorer, numpy only
>>> scorer.anchor_embeddings_                     # the released anchor examples' embeddings
>>> models = published.model_set()                # ModelSet: a ToolModel per action

``make data`` calls :func:`convert_all`, which reads each released HDF5/pickle/npy triple with
the restricted readers of :mod:`toolsub.io.legacy` and writes the twelve networks as one model
set in ``data/published/`` (``manifest.json`` and ``<modality>_<action>.npz``). Later loads
never touch a pickle, h5py or TensorFlow.

A released network *is* a :class:`~toolsub.models.DualScorer` (config of the paper, scaler,
base layers, head, anchor): there is no second representation. Its feature steps are the ones
its inputs were made with: one ESF draw per cloud (the authors ran stock PCL once per cloud),
and the authors' forward-difference derivative on the SCiO grid (740-1070 nm).

This is the only module that knows the release. It sits above the model sets: scorers
(:meth:`DualScorer.from_arrays <toolsub.models.DualScorer.from_arrays>` builds one from the
released arrays), tool models and model sets never import it; users reach the release here.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from toolsub import datasets
from toolsub.actions import ACTIONS, MODALITIES
from toolsub.errors import DataFormatError, MissingDataError
from toolsub.features.steps import RELEASED_ESF, SCIO_WAVELENGTHS, DerivativeStep, EsfStep
from toolsub.io.files import sha256_file
from toolsub.io.legacy import read_anchor_embeddings, read_legacy_dual_weights, read_legacy_scaler
from toolsub.models.config import DUAL_CONFIGS
from toolsub.models.dual import DualScorer
from toolsub.models.scaler import Standardiser
from toolsub.modelset import ModelSet
from toolsub.toolmodel import ModalityModel, ToolModel

#: The feature kind each modality's released network takes.
FEATURE_KINDS = {"shape": EsfStep.kind, "material": DerivativeStep.kind}


def released_steps() -> dict:
    """The feature steps the released networks' inputs were computed with."""
    return {"shape": RELEASED_ESF, "material": DerivativeStep(SCIO_WAVELENGTHS)}


def read_released(modality: str, action: str) -> DualScorer:
    """A released network read straight from the authors' files (restricted readers), as a
    fitted :class:`~toolsub.models.DualScorer`; arrays that do not fit the paper's network
    raise :class:`~toolsub.errors.DataFormatError` naming the weights file."""
    files = datasets.released_model_files(modality, action)
    weights = read_legacy_dual_weights(files.weights)
    return DualScorer.from_arrays(
        DUAL_CONFIGS[modality], Standardiser.from_legacy(read_legacy_scaler(files.scaler)),
        base_kernels=[layer.kernel for layer in weights.base],
        base_biases=[layer.bias for layer in weights.base],
        head_kernel=weights.head.kernel, head_bias=weights.head.bias,
        anchor_embeddings=read_anchor_embeddings(files.anchors),
        feature_kind=FEATURE_KINDS[modality], schedule="paper", random_state=0,
        source=files.weights)


def released_sources(modality: str, action: str) -> dict[str, str]:
    """The released files of one network with their SHA-256 (its training-data record)."""
    files = datasets.released_model_files(modality, action)
    return {str(p.relative_to(datasets.data_root())): sha256_file(p)
            for p in (files.weights, files.scaler, files.anchors)}


def build_model_set() -> ModelSet:
    """The twelve released networks as a model set, read from the authors' files."""
    steps = released_steps()
    models = []
    for action in ACTIONS:
        parts = {modality: ModalityModel(read_released(modality, action), steps[modality],
                                         {"source": "the authors' release",
                                          "files": released_sources(modality, action)})
                 for modality in MODALITIES}
        models.append(ToolModel(action, **parts))
    return ModelSet(models, name="published")


def convert_all(force: bool = False) -> list[Path]:
    """Write the released networks as the model set ``data/published/``; returns the files
    written. Skipped when the set there loads, verifies and records the same source files
    (so running it again is free); anything else there is rebuilt."""
    folder = datasets.published_dir()
    if not force and _up_to_date(folder):
        return []
    build_model_set().save(folder)
    return sorted(folder.glob("*.npz"))


def _up_to_date(folder: Path) -> bool:
    try:
        models = ModelSet.load(folder)
    except (DataFormatError, MissingDataError):
        return False
    for action in ACTIONS:
        for modality in MODALITIES:
            if action not in models:
                return False
            part = getattr(models[action], modality)
            if part is None or part.training_data.get("files") != \
                    released_sources(modality, action):
                return False
    return True


@lru_cache(maxsize=4)
def _cached_model_set(folder: Path, stamp: tuple) -> ModelSet:
    return ModelSet.load(folder)


def model_set() -> ModelSet:
    """The converted released networks (run ``make data`` first), loaded once per process
    while the files stay unchanged."""
    folder = datasets.published_dir()
    manifest = folder / "manifest.json"
    if not manifest.is_file():
        raise MissingDataError(f"{manifest} is missing: run `make data` to fetch and convert "
                               f"the released models")
    stat = manifest.stat()
    # A copy of the cached set: a caller's add() must not change everybody else's.
    return _cached_model_set(folder, (stat.st_mtime_ns, stat.st_size)).copy()


def load(modality: str, action: str) -> DualScorer:
    """The released ``modality`` network of ``action`` as a fitted DualScorer."""
    datasets.check_modality(modality)
    part = getattr(model_set()[action], modality)
    if part is None:  # pragma: no cover - convert_all always writes both
        raise MissingDataError(f"no released {modality} model for {action}: run `make data`")
    return part.scorer

