"""Beyond the authors' tools: the study's shape methods trained on household objects made in
code, labelled by tests of their function and seen through the data set's rig (the household
study's generator, :mod:`toolsub.studies.household`), as declared sources of the selection.

>>> GeneratedViews(("extent", "cues", "parts", "gravity"))          # generated views alone
>>> GeneratedViews(("extent", "cues", "parts"), with_authors=True)  # + the authors' tools

A method on these features trains, for an action, on every view of the generated objects
(:data:`OBJECTS` a family, :data:`VIEWS` views each, seeded by the run's first seed) but the
held-out ones (:data:`HELD_OUT_EVERY`), each
labelled by the household study's test of that action
(:func:`~toolsub.studies.household.labels.label_object`), an object's views one group; with
``with_authors`` also on the authors' labelled training tools, each cloud and its views from
above (the study's above bank, :mod:`~toolsub.studies.real_objects.banks`), which carry no
common scale or up, so such a method reads the scale-free blocks alone. Every row is a
:class:`~toolsub.features.descriptors.DescriptorStep` row; the ``gravity`` block is measured
along the rig's up direction, estimated from the data set's real scans without their labels
(:func:`~toolsub.studies.household.rig.rig_from_scans`) and saved in each fitted model's
features, so ``toolsub rank`` and experiment 3 score a cloud through the same step.

The methods score experiment 1's test objects and their views from above like every study
method, so the study's training-side criterion ranks them beside the others. The features are
computed in cells of their own, cached: ``<study results>/shape/features/generated-*.npz``
(the generated views) and ``generated-test-*.npz`` (the test objects and their views).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.errors import ToolsubError
from toolsub.experiments.runner import Cell
from toolsub.experiments.shape_features import (FeaturePlan, ShapeFeatures, feature_kind,
                                                step_seconds)
from toolsub.features.descriptors import DescriptorStep
from toolsub.features.steps import Features
from toolsub.shape_methods import cloud_and_views, view_settings
from toolsub.studies.household.families import FAMILIES
from toolsub.studies.household.labels import ACTIONS
from toolsub.studies.household.rig import Rig, rig_from_scans
from toolsub.studies.household.records import object_record, real_clouds, view_step
from toolsub.studies.real_objects.banks import (BANK_PARAMS, FeatureBank, quick_training_rows,
                                                read_arrays, save_arrays, training_data)

#: Objects a family and views an object (the household study's defaults); QUICK=1: few.
OBJECTS, VIEWS = 100, 2
QUICK_OBJECTS, QUICK_VIEWS = 6, 1
#: Every third object of a family (its index k in the family a multiple of 3) is held out:
#: it trains no method, and every method is judged on its views
#: (:mod:`~toolsub.studies.real_objects.generated_criterion`).
HELD_OUT_EVERY = 3
#: Objects a feature cell makes.
CHUNK = 35
#: Every block a generated view's row holds, in column order (a method takes a subset).
ROW_PARTS = view_step(None).parts
#: The blocks of the authors' tools: every block but the one that needs a common up and scale.
SCALE_FREE = tuple(p for p in ROW_PARTS if p != "gravity")


def labelled_for(actions) -> bool:
    """Whether the household tests of function label objects for every one of ``actions``
    (a data set's): else the methods on the generated objects have nothing to learn."""
    return set(actions) <= set(ACTIONS)


def runnable(chosen, actions) -> tuple[tuple, list[str]]:
    """``(methods, left out)``: ``chosen`` without the methods on the generated objects where
    the data set's ``actions`` are not all labelled by the household tests, and their names."""
    if labelled_for(actions):
        return tuple(chosen), []
    left = [m.name for m in chosen if isinstance(m.features, GeneratedViews)]
    return tuple(m for m in chosen if m.name not in left), left


def data_set_rig(seed: int) -> Rig:
    """The rig of the data set's real scans: their up direction, distance, spacing and noise,
    estimated from the clouds alone (their labels unread); once per data set and seed."""
    return _rig(str(datasets.data_root().resolve()), seed)


@functools.lru_cache(maxsize=4)
def _rig(root: str, seed: int) -> Rig:
    with datasets.using_data_root(root):
        return rig_from_scans(real_clouds(datasets.real_objects()), seed=seed)


def _rig_of(params: dict) -> Rig:
    values = params["rig"]
    return Rig(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})


def generated_cells(plan: FeaturePlan, rig: Rig, seed: int) -> list[Cell]:
    """Cells that make, label and view the generated objects, :data:`CHUNK` a cell."""
    objects, views = (QUICK_OBJECTS, QUICK_VIEWS) if plan.quick else (OBJECTS, VIEWS)
    tasks = [[family, k] for k in range(objects) for family in FAMILIES]
    cells = []
    for i in range(0, len(tasks), CHUNK):
        params = {"tasks": tasks[i:i + CHUNK], "seed": seed, "views": views,
                  "rig": rig.to_dict(), "chunk": i // CHUNK}
        key = Cell(plan.experiment, "generated-views", params, code=plan.code).key
        path = plan.out / "features" / f"generated-{key}.npz"
        cells.append(Cell(plan.experiment, "generated-views",
                          {**params, "file": str(path), "outputs": [str(path)]},
                          code=plan.code))
    return cells


def held_out(k: int) -> bool:
    """Whether the ``k``-th object of a family is held out (:data:`HELD_OUT_EVERY`)."""
    return k % HELD_OUT_EVERY == 0


def work_generated(cell: Cell) -> pd.DataFrame:
    """One chunk of generated objects: their views' rows and labels, whether each is held
    out, and the held-out views' points (one .npz); the cell's result is a row per object, its
    family and labels."""
    p = cell.params
    rig = _rig_of(p)
    records = [object_record((family, k, p["seed"], rig, p["views"]), keep_points=held_out(k))
               for family, k in p["tasks"]]
    views = [len(r["rows"]) for r in records]
    kept = [c for r in records for c in r.get("view_points", [])]
    save_arrays(p["file"], names=np.repeat([r["name"] for r in records], views),
                labels=np.repeat([[r[a] for a in ACTIONS] for r in records], views, axis=0),
                rows=np.concatenate([r["rows"] for r in records]),
                views=np.concatenate([np.arange(n) for n in views]),
                held=np.repeat([held_out(k) for _, k in p["tasks"]], views),
                points=np.concatenate(kept) if kept else np.empty((0, 3)),
                counts=np.array([len(c) for c in kept], dtype=np.int64))
    return pd.DataFrame([{"name": r["name"], "family": r["family"], **{a: r[a] for a in ACTIONS}}
                         for r in records])


def test_cell(plan: FeaturePlan, rig: Rig) -> Cell:
    """The cell of the experiment-1 test objects' rows: each complete cloud (view -1) and its
    views from above (the above bank's, seeded by the cloud's name)."""
    names = list(datasets.shape_test_objects().objects)
    params = {"names": names, "data": plan.data, "up": list(rig.up), "quick": plan.quick}
    key = Cell(plan.experiment, "generated-test", params, code=plan.code).key
    path = plan.out / "features" / f"generated-test-{key}.npz"
    return Cell(plan.experiment, "generated-test",
                {**params, "file": str(path), "outputs": [str(path)]}, code=plan.code)


def work_test(cell: Cell) -> pd.DataFrame:
    from toolsub.io.ply import read_points

    p = cell.params
    step = view_step(p["up"])
    names, views, rows = [], [], []
    with datasets.using_data_root(p["data"]):
        for name in p["names"]:
            clouds = cloud_and_views(read_points(datasets.cloud_path(name)),
                                     view_settings("above", p["quick"]), name)
            rows += [step.row(c, name) for c in clouds]
            names += [name] * len(clouds)
            views += list(range(-1, len(clouds) - 1))
    save_arrays(p["file"], names=np.array(names), views=np.array(views), rows=np.array(rows))
    return pd.DataFrame({"name": names, "view": views})


def held_out_views(files) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[np.ndarray]]:
    """``(object names, view numbers, labels (views, actions), points)`` of the held-out
    objects' views, in the cells' order."""
    made = read_arrays(files)
    held = made["held"]
    clouds = np.split(made["points"], np.cumsum(made["counts"])[:-1]) if held.any() else []
    return made["names"][held], made["views"][held], made["labels"][held], clouds


@feature_kind
@dataclass(frozen=True)
class GeneratedViews(ShapeFeatures):
    """The rows of views of the generated objects (see the module text): the blocks ``parts``
    of :data:`ROW_PARTS`, ``with_authors`` also the authors' labelled tools, ``up`` the rig's
    up direction (set from the run's data set when a model is fitted; None in the registry)."""

    parts: tuple[str, ...] = ROW_PARTS
    with_authors: bool = False
    up: tuple[float, float, float] | None = None

    kind: ClassVar[str] = "generated-views"
    view_banks: ClassVar[tuple[str, ...]] = ("above",)

    def __post_init__(self):
        parts = tuple(p for p in ROW_PARTS if p in self.parts)
        if not parts or len(parts) != len(self.parts):
            raise ValueError(f"generated views hold the blocks {', '.join(ROW_PARTS)}; "
                             f"not {list(self.parts)}")
        if self.with_authors and "gravity" in parts:
            raise ValueError("the authors' tools have no common up or scale: a method that "
                             "trains on them takes no gravity block")
        object.__setattr__(self, "parts", parts)
        object.__setattr__(self, "up", None if self.up is None else tuple(self.up))

    @property
    def name(self) -> str:
        return "generated-views+authors" if self.with_authors else "generated-views"

    def scoring_step(self, quick: bool = False) -> DescriptorStep:
        return DescriptorStep(self.parts, up=self.up)

    def for_params(self, params: dict) -> GeneratedViews:
        return replace(self, up=tuple(params["up"]))

    def _columns(self) -> np.ndarray:
        return view_step(None).block_columns(self.parts)

    def prepare(self, plan: FeaturePlan) -> dict:
        from toolsub.experiments.runner import run_grid
        from toolsub.studies.real_objects.banks import BankFeatures

        seed = plan.settings.seeds[0]
        rig = data_set_rig(seed)
        cells = generated_cells(plan, rig, seed)
        stage = "features: generated objects"
        plan.count(stage, run_grid(cells, work_generated, plan.cache(), plan.settings,
                                   stage=stage))
        test = test_cell(plan, rig)
        stage = "features: generated-view rows of the test objects"
        plan.count(stage, run_grid([test], work_test, plan.cache(), plan.settings, stage=stage))
        out = {"generated": [c.params["file"] for c in cells], "generated_test":
               test.params["file"], "up": list(rig.up), "quick": plan.quick}
        if self.scale_free:
            # The authors' tools' rows (to train on, or held out by the cross-validated
            # criterion) are the above bank's.
            out.update(BankFeatures("above", SCALE_FREE, with_views=True).prepare(plan))
        return out

    @property
    def scale_free(self) -> bool:
        """Whether these blocks mean the same on the authors' tools (no gravity block)."""
        return "gravity" not in self.parts

    @property
    def scores_training_tools(self) -> bool:
        return self.scale_free

    def inputs(self, train, test, params: dict, seed: int):
        action = params["action"]
        if action not in ACTIONS:
            raise ToolsubError(f"the generated objects are labelled for {', '.join(ACTIONS)}, "
                               f"not {action!r}: leave the generated methods out (METHODS)")
        kind, cols = self.scoring_step().kind, self._columns()
        made = read_arrays(params["generated"])
        train_rows = ~made["held"]     # the held-out objects judge, never train
        X = made["rows"][train_rows][:, cols]
        y = made["labels"][train_rows, ACTIONS.index(action)]
        groups = made["names"][train_rows]
        if self.with_authors:
            bank = FeatureBank.read(params[BANK_PARAMS["above"]]).columns(self.parts)
            if params.get("quick", False):
                train = train.subset(quick_training_rows(train))
            A, ya, ga = training_data(bank, train, with_views=True, kind=kind)
            X, y = np.vstack([X, A.values]), np.concatenate([y, ya])
            groups = np.concatenate([groups, ga])
        rows, owner, _ = self._test_rows(params, test.objects, views=False)
        return Features(kind, X), y, groups, Features(kind, rows)

    def _test_rows(self, params: dict, objects, views: bool):
        """``(rows, index into objects, view)`` of the objects' complete clouds (or of their
        views), these features' columns: experiment 1's test objects from their own cell,
        any other of the authors' tools (held out by the cross-validated criterion) from the
        above bank, where these features are scale-free."""
        made = read_arrays([params["generated_test"]])
        objects = list(objects)
        if not set(objects) <= set(map(str, made["names"])):
            if not self.scale_free:
                raise ToolsubError(f"{self.name}: the gravity block has no up on the authors' "
                                   f"tools (CAD models in their own frames): it scores "
                                   f"experiment 1's test objects and real scans only")
            bank = FeatureBank.read(params[BANK_PARAMS["above"]]).columns(self.parts)
            if views:
                return bank.view_rows(objects)
            rows, owner = bank.rows(objects, with_views=False)
            return rows, owner, np.full(len(owner), -1)
        position = {name: k for k, name in enumerate(objects)}
        keep = [i for i, (name, view) in enumerate(zip(made["names"], made["views"]))
                if str(name) in position and (view >= 0) == views]
        return (made["rows"][keep][:, self._columns()],
                np.array([position[str(made["names"][i])] for i in keep]),
                made["views"][keep])

    def held_out_features(self, params: dict) -> Features:
        """These features of the held-out objects' views (:func:`held_out_views`' order)."""
        made = read_arrays(params["generated"])
        rows = made["rows"][made["held"]]
        return Features(self.scoring_step().kind, rows[:, self._columns()])

    def view_features(self, bank: str, params: dict, objects):
        if bank not in self.view_banks:
            raise ToolsubError(f"{self.name} scores the views from above, not {bank!r}")
        rows, owner, views = self._test_rows(params, objects, views=True)
        return Features(self.scoring_step().kind, rows), owner, views

    def seconds_per_object(self, plan: FeaturePlan, params: dict) -> float:
        return step_seconds(self.for_params(params).scoring_step(plan.quick), plan.quick)
