"""The authors' released dual networks as plain arrays, converted once into the project's format.

>>> from toolsub import published
>>> model = published.load("shape", "cut")          # from data/published/shape_cut.npz
>>> model.embed(esf_rows)                           # (n, 25) embeddings, numpy only
>>> model.anchor                                    # mean embedding of the suitable examples
>>> DualScorer.from_published("shape", "cut")       # the same network as a scorer

``make data`` calls :func:`convert_all`, which reads each released HDF5/pickle/npy triple with
the restricted readers of :mod:`toolsub.io.legacy` and writes one ``.npz`` per model. Later
loads never touch a pickle, h5py or TensorFlow.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from toolsub import datasets
from toolsub.actions import ACTIONS
from toolsub.errors import MissingDataError
from toolsub.io.legacy import (DenseWeights, LegacyDualWeights, Standardiser,
                               read_anchor_embeddings, read_legacy_dual_weights,
                               read_legacy_scaler)
from toolsub.io.npz_store import load_npz, save_npz
from toolsub.models.dense import DenseStack

#: The paper's distance between embeddings, per modality: L2 head (squared difference) for shape,
#: L1 head (absolute difference) for material. The released layer is misleadingly named
#: "L1_Distance" in both.
HEAD_DISTANCE = {"shape": "squared", "material": "absolute"}
FORMAT_VERSION = 1


@dataclass(frozen=True)
class PublishedModel:
    """A released dual network: scaler, base layers (tanh), head, and the anchor examples."""

    modality: str
    action: str
    scaler: Standardiser
    weights: LegacyDualWeights
    anchor_embeddings: np.ndarray   # (n, d): embeddings of the suitable training examples
    distance: str                   # "squared" or "absolute"

    @property
    def anchor(self) -> np.ndarray:
        """The anchor: the mean embedding of the suitable training examples."""
        return self.anchor_embeddings.mean(axis=0)

    @property
    def base(self) -> DenseStack:
        """The base network (tanh after every layer) as arrays."""
        return DenseStack(kernels=tuple(layer.kernel for layer in self.weights.base),
                          biases=tuple(layer.bias for layer in self.weights.base),
                          activation="tanh")

    def embed(self, x: np.ndarray) -> np.ndarray:
        """Standardise raw features ``x`` (n, d_in) and pass them through the base network."""
        return self.base(self.scaler.transform(x))


def read_released(modality: str, action: str) -> PublishedModel:
    """Read a released model straight from the authors' files (restricted readers)."""
    files = datasets.released_model_files(modality, action)
    return PublishedModel(
        modality=modality, action=action,
        scaler=read_legacy_scaler(files.scaler),
        weights=read_legacy_dual_weights(files.weights),
        anchor_embeddings=read_anchor_embeddings(files.anchors),
        distance=HEAD_DISTANCE[modality],
    )


def save(model: PublishedModel, path: str | Path, sources: dict[str, str] | None = None) -> None:
    """Write ``model`` as one pickle-free ``.npz`` (``sources``: file -> sha256, for the record)."""
    arrays = {"scaler_mean": model.scaler.mean, "scaler_scale": model.scaler.scale,
              "anchor_embeddings": model.anchor_embeddings,
              "head_kernel": model.weights.head.kernel, "head_bias": model.weights.head.bias}
    for i, layer in enumerate(model.weights.base):
        arrays[f"base_kernel_{i}"] = layer.kernel
        arrays[f"base_bias_{i}"] = layer.bias
    meta = {"format": "toolsub.published", "version": FORMAT_VERSION, "modality": model.modality,
            "action": model.action, "distance": model.distance,
            "base_layers": len(model.weights.base), "base_activation": "tanh",
            "sources": sources or {}}
    save_npz(path, arrays, meta)


def load_file(path: str | Path) -> PublishedModel:
    """Read a model written by :func:`save`."""
    arrays, meta = load_npz(path)
    n = int(meta["base_layers"])
    base = tuple(DenseWeights(arrays[f"base_kernel_{i}"], arrays[f"base_bias_{i}"])
                 for i in range(n))
    return PublishedModel(
        modality=meta["modality"], action=meta["action"],
        scaler=Standardiser(mean=arrays["scaler_mean"], scale=arrays["scaler_scale"]),
        weights=LegacyDualWeights(base=base, head=DenseWeights(arrays["head_kernel"],
                                                                arrays["head_bias"])),
        anchor_embeddings=arrays["anchor_embeddings"],
        distance=meta["distance"],
    )


def load(modality: str, action: str) -> PublishedModel:
    """The converted released model for ``modality`` and ``action`` (run ``make data`` first)."""
    path = datasets.published_model_path(modality, action)
    if not path.exists():
        raise MissingDataError(f"{path} is missing: run `make data` to fetch and convert the "
                               f"released models")
    return load_file(path)


def convert_all(force: bool = False) -> list[Path]:
    """Convert every released model to ``data/published/*.npz``; returns the files written.

    A conversion is skipped when its output exists and records the same source checksums, so
    running it again is free.
    """
    written = []
    for modality in datasets.MODALITIES:
        for action in ACTIONS:
            files = datasets.released_model_files(modality, action)
            sources = {str(p.relative_to(datasets.data_root())): _sha256(p)
                       for p in (files.weights, files.scaler, files.anchors)}
            out = datasets.published_model_path(modality, action)
            if not force and out.exists() and _recorded_sources(out) == sources:
                continue
            save(read_released(modality, action), out, sources)
            written.append(out)
    return written


def _recorded_sources(path: Path) -> dict | None:
    try:
        return load_npz(path)[1].get("sources")
    except ValueError:  # a corrupt conversion is simply redone
        return None


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()
