"""Model sets: tool models of several actions, saved to and loaded from one folder.

>>> from toolsub.modelset import ModelSet
>>> models = ModelSet.load("my_models")         # the authors': toolsub.published.model_set()
>>> models["hit"].score(candidates)             # CandidateScores of a ToolModel
>>> models.add(ToolModel("stir", shape=...)); models.save("my_models")

A folder holds ``manifest.json`` plus one ``.npz`` per action and modality (no pickle) and
loads back with every file's checksum verified. The manifest records, per model, the action,
the modality, the scorer, the feature step and its parameters, the training data's fingerprint
and the toolsub version that wrote it. This module knows folders, not where the authors'
release lives: :mod:`toolsub.published` builds on it.
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
from collections.abc import Iterable
from pathlib import Path

from toolsub import __version__
from toolsub.actions import MODALITIES
from toolsub.errors import DataFormatError, ToolsubError, UnknownActionError
from toolsub.features.step_meta import step_from_meta
from toolsub.fusion import Fusion
from toolsub.io.files import sha256_file, write_atomically
from toolsub.io.jsonfile import read_json
from toolsub.io.limits import MAX_MODELS
from toolsub.io.npz_store import load_npz
from toolsub.io.text import printable
from toolsub.models.base import Scorer
from toolsub.toolmodel import ModalityModel, ToolModel

#: The feature-step kind each modality's model takes.
MANIFEST = "manifest.json"
MANIFEST_FORMAT = "toolsub.modelset"
MANIFEST_VERSION = 1


class ModelSet:
    """Tool models for several actions, saved to and loaded from one folder.

    >>> models = ModelSet.load("my_models")     # or toolsub.published.model_set()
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
        and only then are the files that the old manifest named and the new one does not
        removed (no other file of the folder is touched)."""
        folder = Path(folder)
        previous = _manifest_files(folder)
        if folder.exists() and not folder.is_dir():
            raise ToolsubError(f"{folder}: exists and is not a folder")
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ToolsubError(f"{folder}: cannot create the folder "
                               f"({exc.strerror or exc})") from None
        entries, staging = [], None
        try:
            for action, model in self._models.items():
                for modality in MODALITIES:
                    part = getattr(model, modality)
                    if part is None:
                        continue
                    facts = {"action": action, "modality": modality,
                             "features": part.step.to_meta(),
                             "training_data": part.training_data}
                    # A fresh name: a file of the user's is never taken for a staging file.
                    handle, staging = tempfile.mkstemp(dir=folder, suffix=".staging",
                                                       prefix=f".{modality}_{action}.")
                    os.close(handle)
                    part.scorer.save(staging, meta=facts)
                    digest = sha256_file(staging)
                    file = f"{modality}_{action}-{digest[:12]}.npz"
                    os.replace(staging, folder / file)
                    entries.append({**facts, "file": file, "scorer": part.scorer.kind,
                                    "sha256": digest, "toolsub": __version__})
            manifest = {"format": MANIFEST_FORMAT, "version": MANIFEST_VERSION,
                        "name": self.name, "toolsub": __version__, "models": entries,
                        "fusions": {action: model.fusion.to_meta()
                                    for action, model in self._models.items()}}
            write_atomically(folder / MANIFEST,
                             (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode())
        except BaseException:
            # A save that fails (a full disk) leaves the folder as it was: the old set.
            if staging is not None and os.path.exists(staging):
                os.unlink(staging)
            for entry in entries:
                if entry["file"] not in previous:
                    (folder / entry["file"]).unlink(missing_ok=True)
            raise
        for stale in previous - {e["file"] for e in entries}:
            (folder / stale).unlink(missing_ok=True)
        return folder

    @classmethod
    def load(cls, folder: str | os.PathLike) -> ModelSet:
        """Read a set written by :meth:`save`; every model file is checked against the
        manifest's checksum before it is read."""
        folder = Path(folder)
        manifest = read_manifest(folder)
        parts: dict[str, dict[str, ModalityModel]] = {}
        for entry in manifest["models"]:
            path = folder / entry["file"]
            _check_inside(folder, path)
            if not path.exists() and not path.is_symlink():
                raise DataFormatError(path, "listed in the manifest but missing")
            if not stat.S_ISREG(os.stat(path).st_mode):
                raise DataFormatError(path, "not a regular file (a folder, device or pipe): "
                                            "a model file must be one")
            if sha256_file(path) != entry["sha256"]:
                raise DataFormatError(path, "checksum differs from the manifest's: the file is "
                                            "corrupt or was changed (for the released models, "
                                            "run `make data` to rebuild them)")
            arrays, meta = load_npz(path)
            if (meta.get("action"), meta.get("modality")) != (entry["action"], entry["modality"]):
                raise DataFormatError(path, "its action or modality differs from the manifest's")
            try:
                scorer = Scorer.from_saved(arrays, meta, path)
            except (OverflowError, MemoryError, RecursionError, ZeroDivisionError) as exc:
                raise DataFormatError(path, f"incomplete or corrupt scorer file "
                                            f"({type(exc).__name__}: {str(exc)[:120]})") from None
            try:
                step = step_from_meta(entry["features"])   # checks seed and draws
                if getattr(step, "modality", None) != entry["modality"]:
                    raise ValueError(f"a {entry['modality']} model needs a "
                                     f"{entry['modality']} feature step, not {step.kind!r}")
                training = entry.get("training_data") or {}
                if not isinstance(training, dict):
                    raise ValueError("training_data is not an object")
                part = ModalityModel(scorer, step, dict(training))
            except (KeyError, TypeError, ValueError, OverflowError, ToolsubError) as exc:
                raise DataFormatError(path, f"unusable model entry ({str(exc)[:200]})") from None
            found = parts.setdefault(entry["action"], {})
            if entry["modality"] in found:
                raise DataFormatError(folder / MANIFEST, f"two {entry['modality']} models for "
                                                         f"{entry['action']!r}")
            found[entry["modality"]] = part
        fusions = manifest.get("fusions", {})
        if not isinstance(fusions, dict):
            raise DataFormatError(folder / MANIFEST, "its fusions are not an object")
        try:
            fusion = {action: Fusion.from_meta(fusions.get(action)) for action in parts}
        except ValueError as exc:
            raise DataFormatError(folder / MANIFEST, f"unusable fusion ({str(exc)[:200]})") \
                from None
        return cls((ToolModel(action, fusion=fusion[action], **found)
                    for action, found in parts.items()),
                   name=str(manifest.get("name") or folder.name))


def _manifest_files(folder: Path) -> set[str]:
    """The model files the manifest in ``folder`` names (none without a readable one)."""
    try:
        return {entry["file"] for entry in read_manifest(folder)["models"]}
    except DataFormatError:
        return set()


def read_manifest(folder: Path) -> dict:
    """The checked manifest of a model-set folder: read as bounded JSON (a FIFO, a link to a
    device, deep nesting, Infinity or huge numbers are refused), inside the folder."""
    folder = Path(folder)
    path = folder / MANIFEST
    if not folder.is_dir():
        raise DataFormatError(folder, "no such model-set folder")
    if not path.exists() and not path.is_symlink():
        raise DataFormatError(path, "missing: not a toolsub model set")
    _check_inside(folder, path)
    manifest = read_json(path)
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
    if len(models) > MAX_MODELS:
        raise DataFormatError(path, f"{len(models):,} model entries: more than the "
                                    f"{MAX_MODELS:,} a model set may hold")
    for entry in models:
        if not all(isinstance(entry[k], str) for k in ("action", "modality", "file", "sha256")):
            raise DataFormatError(path, "an entry's action, modality, file and sha256 must be "
                                        "text")
        if entry["modality"] not in MODALITIES or Path(entry["file"]).name != entry["file"] \
                or not entry["file"].endswith(".npz"):
            raise DataFormatError(path, f"bad entry for {entry['file']!r}")
    return manifest


def _check_inside(folder: Path, path: Path) -> None:
    """Refuse ``path`` when it resolves (through symbolic links) to a place outside
    ``folder``: a model set is read from its own folder only."""
    try:
        home = folder.resolve(strict=True)
        target = path.resolve(strict=False)
    except (OSError, RuntimeError) as exc:   # a link loop
        raise DataFormatError(path, f"cannot be resolved ({exc})") from None
    if target != home and home not in target.parents:
        raise DataFormatError(path, f"a link to {printable(str(target))}, outside the model "
                                    f"set's folder: refused (copy the file into the folder)")
