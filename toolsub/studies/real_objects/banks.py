"""Beyond the paper: the features of shape scorers trained for partial, noisy clouds.

The study's shape methods (:mod:`toolsub.studies.real_objects.methods`) carry a
:class:`BankFeatures` specification (a :class:`~toolsub.shape_methods.CloudFeatures`): toolsub's
ESF of the clouds themselves, averaged over the seeded draws of
:data:`~toolsub.shape_methods.STABLE_STEP` so that a score does not depend on one random draw
of point triples, optionally with, for every training object, simulated single views of it
(:mod:`toolsub.features.views`), all rows of one object in one group, so the validation split
never cuts an object's views. Two banks of views exist: the *sphere* bank
(:data:`~toolsub.shape_methods.VIEW_SETTINGS`: cameras anywhere on a sphere) and the *above*
bank (:data:`~toolsub.shape_methods.ABOVE_VIEW_SETTINGS`: cameras above the table as the real
scans were taken, the real scans' range of point counts, their depth noise), which holds
toolsub's descriptor blocks (:mod:`toolsub.features.descriptors`: ESF, D2, pooled FPFH,
extents, cues, parts) of every cloud and view; a method takes the columns of its blocks. The
features are computed once, in cells of their own, into ``<study results>/shape/features/*.npz``,
keyed by each cloud's content and the settings. Every method scores the test objects' views of
the banks it can read (the criterion of :mod:`toolsub.studies.real_objects.criterion`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pandas as pd

from toolsub import datasets, shape_methods
from toolsub.experiments.runner import Cell
from toolsub.experiments.shape_features import (FeaturePlan, ShapeFeatures, step_seconds,
                                                feature_kind)
from toolsub.features.steps import Features
from toolsub.features.views import ViewSettings
from toolsub.shape_methods import (DESCRIPTOR_PARTS, VIEW_SEED, CloudFeatures, bank_settings,
                                   cloud_and_views, descriptor_step)
from toolsub.io.files import file_digest, file_version, write_atomically
from toolsub.io.npz_store import npz_bytes

#: QUICK=1: training objects per label and action the banks hold and the methods train on.
QUICK_OBJECTS_PER_LABEL = 6


def quick_training_rows(table) -> np.ndarray:
    """Rows of a training table a QUICK run trains on: a fixed (seed 0) few of each label,
    so that every fit still sees both; the banks compute features for these objects only."""
    labels = np.asarray(table.labels)
    rng = np.random.default_rng(0)
    rows = [rng.permutation(np.flatnonzero(labels == y))[:QUICK_OBJECTS_PER_LABEL]
            for y in np.unique(labels)]
    return np.sort(np.concatenate(rows)) if rows else np.array([], dtype=int)
CHUNK = 16
#: The two banks: cell name, file prefix.
BANKS = dict(zip(shape_methods.BANKS, ("esf-views", "above-views"), strict=True))


def settings_meta(quick: bool = False) -> dict:
    """The ESF step and the view settings of a run's banks (for its run.json)."""
    out = {}
    for bank in BANKS:
        step, views = bank_settings(bank, quick)
        out[bank] = {"step": step, "views": views.to_meta()}
    return {**out, "view_seed": VIEW_SEED}


def feature_cells(names, data: str, folder: Path, quick: bool = False,
                  code: str = "", bank: str = "sphere", experiment: str = "exp1") -> list[Cell]:
    """Cells that compute a bank's features of each named cloud and of its simulated views."""
    names = sorted(set(names))
    step, views = bank_settings(bank, quick)
    cells = []
    for i in range(0, len(names), CHUNK):
        chunk = names[i:i + CHUNK]
        params = {"names": chunk, "data": data, "chunk": i // CHUNK,
                  "step": step, "views": views.to_meta(), "view_seed": VIEW_SEED,
                  "clouds_sha": [file_digest(datasets.cloud_path(n)) for n in chunk]}
        key = Cell(experiment, BANKS[bank], params, code=code).key
        path = Path(folder) / f"{BANKS[bank]}-{key}.npz"
        cells.append(Cell(experiment, BANKS[bank], {**params, "file": str(path),
                                                    "outputs": [str(path)]}, code=code))
    return cells


def work_features(cell: Cell) -> pd.DataFrame:
    """A bank's features of each cloud (view -1) and of its views (0..V-1), one .npz."""
    from toolsub.features.step_meta import step_from_meta
    from toolsub.io.ply import read_points

    p = cell.params
    step = step_from_meta(p["step"])
    settings = ViewSettings(**p["views"])
    names, views, counts, rows = [], [], [], []
    with datasets.using_data_root(p["data"]):
        for name in p["names"]:
            clouds = cloud_and_views(read_points(datasets.cloud_path(name)), settings, name)
            rows.append(step(clouds, names=[name] * len(clouds)).values)
            names += [name] * len(clouds)
            views += list(range(-1, len(clouds) - 1))
            counts += [len(c) for c in clouds]
    save_arrays(p["file"], names=np.array(names), views=np.array(views),
                features=np.vstack(rows).astype(np.float64))
    return pd.DataFrame({"name": names, "view": views, "points": counts})


def save_arrays(path, **arrays) -> None:
    """A feature cell's ``arrays`` as one .npz at ``path``, written whole or not at all."""
    write_atomically(Path(path), npz_bytes(arrays, compress=False))


def read_arrays(files) -> dict[str, np.ndarray]:
    """The arrays of feature cells' ``files``, each key's concatenated in the files' order,
    read once per process while the files stay as they are (every cell of a study's grid
    reads its banks: 32 files each, a tenth of a second a cell for the cheaper methods'
    fits). The arrays are read-only: every reader shares them."""
    return _read_arrays(tuple(file_version(f) for f in files))


#: Sets of feature files kept read in this process (read_arrays): a cell reads one or both
#: banks (a study's two, and a QUICK run's two beside them), and the generated objects'
#: views and test rows.
FILES_KEPT = 8


@dataclass(frozen=True)
class FeatureBank:
    """The feature rows of clouds and their views, read from the feature cells' files."""

    names: np.ndarray
    views: np.ndarray
    features: np.ndarray

    def columns(self, parts) -> FeatureBank:
        """The bank with only the columns of descriptor blocks ``parts`` (an above bank)."""
        step = descriptor_step(DESCRIPTOR_PARTS)
        if step.width() != self.features.shape[1]:
            raise ValueError(f"the bank has {self.features.shape[1]} columns, the blocks "
                             f"{step.width()}")
        return FeatureBank(self.names, self.views, self.features[:, step.block_columns(parts)])

    @classmethod
    def read(cls, files) -> FeatureBank:
        """The bank of the feature cells' ``files`` (:func:`read_arrays`)."""
        arrays = read_arrays(files)
        return cls(arrays["names"], arrays["views"], arrays["features"])

    def rows(self, objects, with_views: bool) -> tuple[np.ndarray, np.ndarray]:
        """``(features, index into objects)``: each object's complete row, and with
        ``with_views`` its view rows after it."""
        where: dict[str, list[int]] = {}
        for i, (name, view) in enumerate(zip(self.names, self.views)):
            if with_views or view == -1:
                where.setdefault(str(name), []).append(i)
        picked, owner = [], []
        for k, name in enumerate(objects):
            if name not in where:
                raise KeyError(f"no stable ESF for {name}")
            picked += where[name]
            owner += [k] * len(where[name])
        return self.features[picked], np.array(owner)


    def view_rows(self, objects) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(features, index into objects, view number)`` of every simulated view."""
        position = {name: k for k, name in enumerate(objects)}
        keep = [i for i, (name, view) in enumerate(zip(self.names, self.views))
                if view >= 0 and str(name) in position]
        return (self.features[keep], np.array([position[str(self.names[i])] for i in keep]),
                self.views[keep])


@functools.lru_cache(maxsize=FILES_KEPT)
def _read_arrays(versions: tuple) -> dict[str, np.ndarray]:
    """The arrays of the files of ``versions`` (:func:`toolsub.io.files.file_version` of each,
    so that a rewritten file is read again)."""
    parts: dict[str, list] = {}
    for version in versions:
        with np.load(version[0], allow_pickle=False) as z:
            for key in z.files:
                parts.setdefault(key, []).append(z[key])
    arrays = {key: np.concatenate(values) for key, values in parts.items()}
    for array in arrays.values():
        array.setflags(write=False)
    return arrays


def training_data(bank: FeatureBank, table, with_views: bool, kind: str = "esf"
                  ) -> tuple[Features, np.ndarray, np.ndarray]:
    """``(X, y, groups)`` of a training table: the rows of every object (its views too
    ``with_views``), each labelled as its object and grouped by it."""
    X, owner = bank.rows(list(table.objects), with_views)
    return (Features(kind, X), np.asarray(table.labels)[owner],
            np.asarray(table.objects)[owner])


def test_features(bank: FeatureBank, objects, kind: str = "esf") -> Features:
    X, _ = bank.rows(list(objects), with_views=False)
    return Features(kind, X)


@feature_kind
@dataclass(frozen=True)
class BankFeatures(CloudFeatures, ShapeFeatures):
    """A study method's features (:class:`~toolsub.shape_methods.CloudFeatures`: the rows of
    one bank, its descriptor blocks, with or without each training object's simulated views),
    computed for every object of experiment 1 by the bank's cached feature cells.

    >>> BankFeatures("sphere")                              # stable ESF of the clouds
    >>> BankFeatures("sphere", with_views=True)             # the same + simulated views
    >>> BankFeatures("above", ("esf", "d2"), with_views=True)
    """

    kind: ClassVar[str] = "bank"

    @classmethod
    def of(cls, features: CloudFeatures) -> BankFeatures:
        return cls(features.bank, features.parts, features.with_views)

    @property
    def view_banks(self) -> tuple[str, ...]:
        # A method on ESF rows scores the ESF of either bank's views; one on the above bank's
        # blocks scores that bank alone.
        return ("above",) if self.bank == "above" else tuple(BANKS)

    def prepare(self, plan: FeaturePlan) -> dict:
        from toolsub.experiments.runner import run_grid

        names = set(datasets.shape_test_objects().objects)
        for action in datasets.action_table().actions:
            for clean in (False, True):
                train = datasets.shape_train(action, clean=clean)
                rows = quick_training_rows(train) if plan.quick else range(len(train.objects))
                names.update(train.objects[i] for i in rows)
        out = {"quick": plan.quick}
        for bank in self.view_banks:
            cells = feature_cells(names, plan.data, plan.out / "features", plan.quick,
                                  code=plan.code, bank=bank, experiment=plan.experiment)
            stage = f"features: bank {bank}"
            plan.count(stage, run_grid(cells, work_features, plan.cache(), plan.settings,
                                       stage=stage))
            out[BANK_PARAMS[bank]] = [c.params["file"] for c in cells]
        return out

    def _bank(self, params: dict, bank: str) -> tuple[FeatureBank, str]:
        """``(bank, feature kind)`` of these features' columns of ``bank``: the above bank's
        columns of the blocks; the ESF of the sphere bank as it is (the above bank's ESF is
        that of the normalised cloud, within about 1e-5 of the raw cloud's: ESF itself
        normalises the distances)."""
        rows = FeatureBank.read(params[BANK_PARAMS[bank]])
        quick = params.get("quick", False)
        if self.bank == "above":
            return rows.columns(self.parts), descriptor_step(self.parts, quick).kind
        return (rows.columns(("esf",)) if bank == "above" else rows), "esf"

    def inputs(self, train, test, params: dict, seed: int):
        bank, kind = self._bank(params, self.bank)
        if params.get("quick", False):
            rows = quick_training_rows(train)
            train = train.subset(rows)
        X, y, groups = training_data(bank, train, self.with_views, kind)
        return X, y, groups, test_features(bank, test.objects, kind)

    def view_features(self, bank: str, params: dict, objects):
        rows, kind = self._bank(params, bank)
        X, owner, views = rows.view_rows(list(objects))
        return Features(kind, X), owner, views

    def seconds_per_object(self, plan: FeaturePlan, params: dict) -> float:
        return step_seconds(self.scoring_step(plan.quick), plan.quick)


#: The cell parameter holding each bank's files.
BANK_PARAMS = {"sphere": "features", "above": "above_features"}
