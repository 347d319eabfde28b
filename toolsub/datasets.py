"""The paper's data sets by name, read from ``data/`` (filled by ``make data``).

>>> from toolsub import datasets
>>> train = datasets.shape_train("cut")           # EsfTable: objects, features (121, 640), labels
>>> test = datasets.shape_test("cut")             # the 30 experiment-1 objects, labelled for cut
>>> scans = datasets.material_test()              # the 58 SCiO readings of experiment 2
>>> real = datasets.real_objects()                # the 30 real objects of experiment 3

This is the only module that knows where files live. The data folder is ``$TOOLSUB_DATA_DIR``
if set, else ``data/`` of the source checkout the package runs from, else ``./data``. Functions
raise :class:`~toolsub.errors.MissingDataError` (saying to run ``make data``) when a file is
absent, and :class:`~toolsub.errors.UnknownActionError` for an unknown action.
"""

from __future__ import annotations

import csv
import os
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from toolsub.actions import check_action
from toolsub.errors import MissingDataError
from toolsub.io.esf_csv import EsfTable, read_esf_csv
from toolsub.io.scio import ScioReadings, read_scio

MODALITIES = ("shape", "material")


def project_root() -> Path | None:
    """The source checkout this package runs from, or None for an installed copy."""
    root = Path(__file__).resolve().parent.parent
    return root if (root / "pyproject.toml").is_file() else None


_root_override: Path | None = None


@contextmanager
def using_data_root(path: str | os.PathLike):
    """Within the ``with`` block, read (and convert) data under ``path`` instead."""
    global _root_override
    previous, _root_override = _root_override, Path(path)
    try:
        yield _root_override
    finally:
        _root_override = previous


def data_root() -> Path:
    """Where the data lives: ``$TOOLSUB_DATA_DIR``, else ``<checkout>/data``, else ``./data``
    (or the folder of an enclosing :func:`using_data_root`)."""
    if _root_override is not None:
        return _root_override
    if os.environ.get("TOOLSUB_DATA_DIR"):
        return Path(os.environ["TOOLSUB_DATA_DIR"])
    root = project_root()
    return (root if root is not None else Path.cwd()) / "data"


def data_file(relative: str | os.PathLike) -> Path:
    """``data_root() / relative``, checked to exist."""
    path = data_root() / relative
    if not path.exists():
        raise MissingDataError(f"{path} is missing: run `make data` (or `toolsub data`) to "
                               f"fetch the released data into {data_root()}")
    return path


# --- shapes (experiment 1) ---------------------------------------------------------------------

def shape_train(action: str, *, clean: bool = False) -> EsfTable:
    """The authors' labelled ESF training table for ``action`` (Label 1 = the shape suits it).

    ``clean=True`` drops the experiment-1 test objects that the released table contains (for
    ``hit``: rake_16, scoop_25, scoop_65): the leakage-free protocol.
    """
    action = check_action(action)
    table = read_esf_csv(data_file(f"shape_data/{action}/esf_{action}_train.csv"))
    return _without_test_objects(table) if clean else table


def shape_test(action: str) -> EsfTable:
    """The 30 experiment-1 test objects, labelled for ``action`` (same rows for every action)."""
    action = check_action(action)
    return read_esf_csv(data_file(f"shape_data/{action}/esf_{action}_test.csv"))


def shape_anchor_examples(action: str, *, suitable: bool = True, clean: bool = False
                          ) -> EsfTable:
    """The examples the authors embedded for ``action``'s anchor (``suitable=False``: the
    unsuitable ones). ``clean=True`` drops experiment-1 test objects (poke and scoop hold some)."""
    action = check_action(action)
    suffix = "" if suitable else "_bad"
    table = read_esf_csv(data_file(f"shape_data/{action}/esf_{action}_embeddings{suffix}.csv"))
    return _without_test_objects(table) if clean else table


def test_object_names() -> frozenset[str]:
    """File names (``flip_30.ply``, ...) of the 30 experiment-1 test objects."""
    return _test_object_names(data_root())


@lru_cache(maxsize=4)
def _test_object_names(root: Path) -> frozenset[str]:
    # Cached per data folder: the clean-protocol filters ask for it on every call.
    return frozenset(read_esf_csv(data_file("shape_synthetic_test.csv")).objects)


def shape_test_objects() -> EsfTable:
    """The 30 experiment-1 test objects, unlabelled (``shape_synthetic_test.csv``)."""
    return read_esf_csv(data_file("shape_synthetic_test.csv"))


def _without_test_objects(table: EsfTable) -> EsfTable:
    keep = [i for i, name in enumerate(table.objects) if name not in test_object_names()]
    return EsfTable(objects=[table.objects[i] for i in keep], features=table.features[keep],
                    labels=None if table.labels is None else table.labels[keep])


def cloud_path(name: str) -> Path:
    """Path of a synthetic tool's cloud by file name, e.g. ``cut_1.ply`` (training or test)."""
    return data_file(f"point_clouds/{name.split('_')[0].upper()}/{name}")


def training_cloud_paths(action: str | None = None) -> list[Path]:
    """Clouds under ``point_clouds/<ACTION>/`` (all actions when None), sorted by name."""
    folders = [check_action(action)] if action is not None else list(_cloud_folders())
    files = (p for a in folders for p in data_file(f"point_clouds/{a.upper()}").glob("*.ply"))
    return sorted(files, key=lambda p: (p.parent.name, p.name))


def _cloud_folders() -> list[str]:
    return sorted(p.name.lower() for p in data_file("point_clouds").iterdir() if p.is_dir())


# --- materials (experiment 2) ------------------------------------------------------------------

def material_test() -> ScioReadings:
    """The 58 SCiO readings of unseen objects used in experiment 2."""
    return read_scio(data_file("material_synthetic_test.csv"))


def everyday_materials() -> ScioReadings:
    """The 360 readings of everyday objects (foam, plastic, ceramic, skin) the authors released;
    the paper added its 14 foam objects to SMM50 for training."""
    return read_scio(data_file("material_data/scio_everyday_objects_expanded.csv"))


class MaterialDataWarning(UserWarning):
    """The paper's material training data (SMM50) is not here; something else is used."""


SMM50_MISSING = (
    "SMM50, the paper's material training set, is not in data/smm50/ (it is not part of the "
    "authors' release and cannot be fetched here). Material scorers are trained on the "
    "readings that are here instead (the everyday objects' foam and plastic and the 58 "
    "experiment-2 readings), split by object; results are not comparable to the paper's. Put "
    "SMM50's smm50_*.pkl or SCiO CSV files in data/smm50/ to train as the paper did.")


@dataclass(frozen=True)
class MaterialTrainingSet:
    readings: ScioReadings
    source: str     # "smm50" (the paper's recipe) or "released-readings" (the fallback)
    note: str


def smm50() -> ScioReadings | None:
    """SMM50 from ``data/smm50/`` if the user put it there, else None."""
    from toolsub.io.smm50 import read_smm50_folder

    return read_smm50_folder(data_root() / "smm50")


def material_training_set() -> MaterialTrainingSet:
    """The readings to train material scorers on.

    With SMM50 in ``data/smm50/``: the paper's recipe (SMM50 without fabric, plus the 14 foam
    objects of the everyday-objects export, at most 50 readings per object). Without it: a
    :class:`MaterialDataWarning` says so, and the readings released here are pooled (foam and
    plastic of the everyday objects, the 58 experiment-2 readings) for an object-level split
    that the caller makes (the experiments define it).
    """
    import warnings

    from toolsub.io.smm50 import paper_material_recipe

    everyday = everyday_materials()
    found = smm50()
    if found is not None:
        return MaterialTrainingSet(paper_material_recipe(found, everyday), "smm50",
                                   "SMM50 without fabric, plus the everyday objects' foam")
    warnings.warn(SMM50_MISSING, MaterialDataWarning, stacklevel=2)
    from toolsub.actions import MATERIALS

    known = everyday.select([i for i, m in enumerate(everyday.materials) if m in MATERIALS])
    return MaterialTrainingSet(ScioReadings.concatenate([known, material_test()]),
                               "released-readings", SMM50_MISSING)


# --- real objects (experiment 3) ---------------------------------------------------------------

@dataclass(frozen=True)
class RealObjects:
    """The 30 real objects, row-aligned: ``names[i]`` is made of ``materials[i]``, is a correct
    substitute for each action in ``actions[i]``, was scanned as ``spectra[i]``, and its partial
    cloud is ``cloud_paths[i]`` with the authors' ESF ``esf[i]``."""

    names: list[str]
    materials: list[str]
    actions: list[tuple[str, ...]]
    spectra: np.ndarray        # (30, 331)
    wavelengths: np.ndarray    # (331,)
    esf: np.ndarray            # (30, 640), the authors' ESF of the clouds
    cloud_paths: list[Path]

    def correct_for(self, action: str) -> list[str]:
        """Names of the objects that are correct substitutes for ``action``."""
        action = check_action(action)
        return [n for n, acts in zip(self.names, self.actions) if action in acts]


def real_objects() -> RealObjects:
    """The 30 real objects with their ground truth, spectra, ESF rows and cloud paths."""
    truth = read_scio(
        data_file("real_world_point_clouds/ICRA_2020_materials_test_ground_truth.csv"))
    shapes = read_esf_csv(data_file("shape_real_world_test.csv"))
    by_name = {Path(n).stem: i for i, n in enumerate(shapes.objects)}
    missing = [n for n in truth.objects if n not in by_name]
    if missing or len(by_name) != len(truth.objects):
        raise MissingDataError(f"the real-object ESF table and ground truth disagree: "
                               f"{missing or 'different object counts'}")
    for acts in truth.actions:
        for a in acts:
            check_action(a)
    return RealObjects(
        names=list(truth.objects),
        materials=list(truth.materials),
        actions=list(truth.actions),
        spectra=truth.spectra,
        wavelengths=truth.wavelengths,
        esf=shapes.features[[by_name[n] for n in truth.objects]],
        cloud_paths=[data_file(f"real_world_point_clouds/ICRA_2020_dataset/{n}.ply")
                     for n in truth.objects],
    )


# --- the authors' released models --------------------------------------------------------------

@dataclass(frozen=True)
class ReleasedModelFiles:
    weights: Path   # Keras-2 HDF5 weights of the dual network
    scaler: Path    # Python-2 pickle of the StandardScaler
    anchors: Path   # .npy embeddings of the positive training examples


@lru_cache(maxsize=1)
def _released_table() -> dict[tuple[str, str], dict[str, str]]:
    text = resources.files("toolsub.resources").joinpath("released_models.csv").read_text()
    rows = csv.DictReader(line for line in text.splitlines() if not line.startswith("#"))
    return {(r["modality"], r["action"]): r for r in rows}


def released_model_files(modality: str, action: str) -> ReleasedModelFiles:
    """The released files of the ``modality`` ("shape" or "material") model for ``action``."""
    row = _released_table()[(check_modality(modality), check_action(action))]
    return ReleasedModelFiles(*(data_file(row[k]) for k in ("weights", "scaler", "anchors")))


def published_dir() -> Path:
    """The model set of the released networks that ``make data`` writes (pickle-free)."""
    return data_root() / "published"


def check_modality(modality: str) -> str:
    if modality not in MODALITIES:
        raise ValueError(f"modality must be one of {MODALITIES}, not {modality!r}")
    return modality
