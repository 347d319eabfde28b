"""What a shape method trains and scores on: one object per method, its feature specification.

>>> from toolsub.experiments.shape_features import AUTHORS_ESF, features_from_meta
>>> spec = methods.get("dual").features         # AuthorsEsf(): the authors' ESF table rows
>>> params = spec.prepare(plan)                 # its feature cells (cached), once per run
>>> X, y, groups, x_test = spec.inputs(train, test, params, seed=0)
>>> step = spec.scoring_step(quick=False)       # the step that computes the same from a cloud
>>> features_from_meta(spec.to_meta()) == spec  # saved in each fitted model's manifest

A registry entry (:mod:`toolsub.experiments.methods`) holds one of these in ``features``.
The object says everything about a method's input, in one place:

- ``prepare(plan)``: the feature cells it needs before any fit (superquadric fits, banks of
  simulated views), run through the cached runner; it returns the JSON-ready parameters that
  key the method's cells (file names, digests), so a change of features recomputes the fits.
- ``inputs(train, test, params, seed)``: the training rows ``(X, y, groups)`` and test rows of
  one fit, built from what ``prepare`` computed.
- ``scoring_step(quick)``: the :mod:`~toolsub.features.steps` step that computes the same
  features from a raw cloud; experiment 3 and ``toolsub rank`` score through it, read back from
  the saved model's manifest (:func:`features_from_meta`), never re-derived from the registry.
- ``view_banks`` / ``view_features``: simulated views of the test objects it scores besides
  them (the studies' methods; none for the paper's).
- ``for_params(params)``: the specification a fitted model's manifest records, with what the
  run's data set fixed (a rig's up direction) filled in.

A new kind of input is one subclass, decorated with :func:`feature_kind`, in the module that
registers the methods using it (a study's, or one named in ``TOOLSUB_METHODS``).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import ClassVar

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.errors import ToolsubError
from toolsub.features.steps import RELEASED_ESF, Features
from toolsub.io.text import read_commented_frame

_KINDS: dict[str, type] = {}


def feature_kind(cls):
    """Class decorator: register a :class:`ShapeFeatures` subclass by its ``kind``, so a saved
    manifest names it and :func:`features_from_meta` rebuilds it."""
    if not cls.kind or cls.kind in _KINDS and _KINDS[cls.kind] is not cls:
        raise ToolsubError(f"feature kind {cls.kind!r} is empty or registered twice")
    _KINDS[cls.kind] = cls
    return cls


def features_from_meta(meta) -> ShapeFeatures:
    """The feature specification a manifest records (the inverse of ``to_meta``)."""
    # A study's kinds are registered by its own modules, which whatever reads its models has
    # imported (the study's driver, its methods).
    if not isinstance(meta, dict) or meta.get("kind") not in _KINDS:
        raise ToolsubError(f"unknown shape features {meta!r}; the known kinds are "
                           f"{', '.join(_KINDS)}")
    cls = _KINDS[meta["kind"]]
    values = {k: v for k, v in meta.items() if k != "kind"}
    try:
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})
    except TypeError as exc:
        raise ToolsubError(f"shape features {meta!r}: {exc}") from None


@dataclass(frozen=True)
class FeaturePlan:
    """What a run's feature cells need: the settings, the data root, the experiment's folder,
    the cell code, the cell function's experiment name and the seeds of the methods that use
    these features."""

    settings: object
    data: str
    out: Path
    code: str
    seeds: tuple[int, ...] = (0,)
    experiment: str = "exp1"
    #: The feature grids' cell counts, per stage (shared by a run's plans: see :meth:`count`).
    tally: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def quick(self) -> bool:
        return bool(self.settings.quick)

    def count(self, stage: str, frame) -> None:
        """Record the cells a feature grid of ``stage`` held and computed (``run_grid``'s
        ``frame.attrs["cells"]``). Several methods prepare the same grid, and only the first
        computes it: a stage keeps the most cells any call computed, so a run's record says
        whether its features were computed or read from the cache."""
        cells = frame.attrs.get("cells") or {}
        before = self.tally.get(stage, {})
        self.tally[stage] = {"total": int(cells.get("total", 0)),
                             "computed": max(int(cells.get("computed", 0)),
                                             int(before.get("computed", 0)))}

    def cache(self) -> Path:
        return self.out / "cells"


@dataclass(frozen=True)
class ShapeFeatures:
    """Base class of the feature specifications (see the module text)."""

    kind: ClassVar[str] = ""

    @property
    def name(self) -> str:
        """What the results call this input (a column of experiment 3's tables)."""
        return self.kind

    def to_meta(self) -> dict:
        return {"kind": self.kind, **{f.name: list(v) if isinstance(v, tuple) else v
                                      for f, v in ((f, getattr(self, f.name))
                                                   for f in fields(self))}}

    def key(self) -> str:
        return json.dumps(self.to_meta(), sort_keys=True)

    def prepare(self, plan: FeaturePlan) -> dict:
        """Run the feature cells these features need; the parameters of the method cells."""
        return {}

    def for_params(self, params: dict) -> ShapeFeatures:
        """These features as a model fitted with the cell parameters ``params`` records them
        (in its manifest): the same, unless they hold a value the run's data sets (a rig's
        up direction)."""
        return self

    def inputs(self, train, test, params: dict, seed: int):
        """``(X, y, groups, x_test)`` of one fit on the training table ``train``."""
        raise NotImplementedError

    #: The banks of simulated views of the test objects these features score (none).
    view_banks: ClassVar[tuple[str, ...]] = ()
    #: Whether these features describe any of the authors' tools (a study's cross-validated
    #: criterion holds some out); features measured along a rig's up do not.
    scores_training_tools: ClassVar[bool] = True

    def view_features(self, bank: str, params: dict, objects) -> tuple[Features, np.ndarray,
                                                                       np.ndarray]:
        """``(features, index into objects, view number)`` of the test objects' views."""
        raise ToolsubError(f"{self.name} scores no simulated views")

    def scoring_step(self, quick: bool = False):
        """The feature step that computes these features from a cloud (None: there is none,
        and a model on these features scores no raw cloud)."""
        return None

    def seconds_per_object(self, plan: FeaturePlan, params: dict) -> float:
        """Seconds per test object to compute these features (experiment 1's timing table)."""
        step = self.scoring_step(plan.quick)
        return step_seconds(step, plan.quick) if step is not None else float("nan")


def _test_clouds(count: int | None = None, stride: int = 1) -> list[np.ndarray]:
    """The experiment-1 test clouds (every ``stride``-th of the first ``count``)."""
    from toolsub.io.ply import read_points

    names = datasets.shape_test_objects().objects
    return [read_points(datasets.cloud_path(n)) for n in names[:count:stride]]


#: QUICK=1 times a feature step, and the superquadric fits, on this many test clouds: the
#: code path, not the number (its timings mean nothing there).
QUICK_TIMED_CLOUDS = 1
#: A feature step is timed on every third test cloud (10 of the 30, of every action and size
#: in the table's order): the driver times it while the workers wait (the study's steps took
#: 34 s on all 30 clouds, 12 s on every third).
TIMED_CLOUD_STRIDE = 3


#: Seconds per cloud of each step already timed in this process, by step, data and QUICK.
_STEP_SECONDS: dict[tuple[str, str, bool], float] = {}


def step_seconds(step, quick: bool = False) -> float:
    """One thread's seconds per cloud of ``step`` over every :data:`TIMED_CLOUD_STRIDE`-th
    experiment-1 test cloud (QUICK: the first :data:`QUICK_TIMED_CLOUDS`). A step is timed
    once per process and data set: methods that share a step (the study's stable ESF with and
    without views) share its time, which the driver would otherwise measure again while the
    workers wait.

    A step of several blocks (a descriptor step) is timed block by block: a row checks its
    cloud once, then computes its blocks one after the other, each from the checked cloud
    alone, so the step's time is its blocks' times (each timed once per process as a step of
    its own, its check included) less the checks counted more than once. The study's seven
    descriptor steps share six blocks that way. The driver's time on them, the workers idle
    (cold runs of ``make real-objects``): 50 s timing each step whole on all 30 clouds, 34 s
    block by block, 12 s block by block on every third cloud."""
    blocks = step.blocks() if hasattr(step, "blocks") else [step]
    if len(blocks) > 1:
        from toolsub.features.descriptors import check_cloud

        total = sum(step_seconds(block, quick) for block in blocks)
        # The check is timed after the blocks, warm as each of them met the clouds: timed
        # first, it alone would pay for the first touch of the clouds' arrays and its code.
        checks = _timed(("check_cloud",), lambda clouds: [check_cloud(c) for c in clouds],
                        quick)
        return total - (len(blocks) - 1) * checks
    return _timed(step.to_meta(), step, quick)


def _timed(what, function, quick: bool) -> float:
    """Seconds per cloud of ``function(clouds)`` over the timed test clouds, once per process,
    data set and QUICK (``what``: its key)."""
    key = (json.dumps(what, sort_keys=True), str(datasets.data_root().resolve()), bool(quick))
    if key not in _STEP_SECONDS:
        clouds = _test_clouds(QUICK_TIMED_CLOUDS, 1) if quick else \
            _test_clouds(stride=TIMED_CLOUD_STRIDE)
        start = time.perf_counter()
        function(clouds)
        _STEP_SECONDS[key] = (time.perf_counter() - start) / len(clouds)
    return _STEP_SECONDS[key]


@feature_kind
@dataclass(frozen=True)
class AuthorsEsf(ShapeFeatures):
    """The authors' ESF table rows, as the paper's networks were trained and tested; a raw
    cloud is scored on one ESF draw of it (seed 0), as the released pipeline does."""

    kind: ClassVar[str] = "authors-esf"

    def inputs(self, train, test, params: dict, seed: int):
        return (Features("esf", train.features), train.labels, train.objects,
                Features("esf", test.features))

    def scoring_step(self, quick: bool = False):
        return RELEASED_ESF


AUTHORS_ESF = AuthorsEsf()


# --- superquadric fits ------------------------------------------------------------------------

#: The committed fits: every released cloud's two-part SQ model (seed 0), keyed by the cloud's
#: SHA-256, computed once on this project's machine by ``python -m toolsub.runs
#: store-superquadric-fits``. Least-squares fits follow the machine's BLAS kernels in their last
#: bits and an iterative fit amplifies them, so stored fits give every machine the same
#: experiment-1 numbers (and spare a fresh clone the fits); a cloud not in the file (another
#: version of it, a data set of one's own) is fitted.
SQ_STORE = "superquadric_fits.csv"
SQ_CHUNK = 25
#: The timed fits of the 30 test clouds, in chunks small enough to keep both workers busy.
SQ_TIMING_CHUNK = 8
#: QUICK=1: the SQ baseline is trained on this many (seeded) training objects per action.
QUICK_SQ_OBJECTS = 12


def stored_superquadric_fits() -> pd.DataFrame:
    """The committed fits (an empty frame when the file is absent), indexed by ``sha256``."""
    from importlib import resources

    resource = resources.files("toolsub.resources").joinpath(SQ_STORE)
    if not resource.is_file():
        return pd.DataFrame(columns=["sha256", "name", "seconds", "residual"]).set_index(
            "sha256")
    table = read_commented_frame(resource.read_text())
    return table.drop_duplicates("sha256").set_index("sha256")


def sq_training_rows(objects, seed: int, quick: bool) -> np.ndarray:
    """Rows of a training table the SQ baseline trains on: all, or a seeded few with QUICK."""
    if not quick:
        return np.arange(len(objects))
    count = min(QUICK_SQ_OBJECTS, len(objects))
    return np.sort(np.random.default_rng(seed).choice(len(objects), count, replace=False))


def fit_rows(names) -> pd.DataFrame:
    """Two-part SQ models of the named clouds (seed 0), with the seconds each fit took."""
    from toolsub.features.superquadrics import fit_tool
    from toolsub.io.files import sha256_file
    from toolsub.io.ply import read_points

    rows = []
    for name in names:
        path = datasets.cloud_path(name)
        points = read_points(path)
        start = time.perf_counter()
        tool = fit_tool(points, seed=0)
        rows.append({"name": name, "sha256": sha256_file(path),
                     "seconds": time.perf_counter() - start, "residual": tool.residual,
                     **{f"f{i}": v for i, v in enumerate(tool.features)}})
    return pd.DataFrame(rows)


def _fit_cell(cell) -> pd.DataFrame:
    with datasets.using_data_root(cell.params["data"]):
        return fit_rows(cell.params["names"])


@feature_kind
@dataclass(frozen=True)
class SuperquadricFits(ShapeFeatures):
    """Two-part superquadric parameters of the clouds (after Abelha et al.): the committed fit
    of a cloud where :data:`SQ_STORE` has its content, else a fit of it here."""

    kind: ClassVar[str] = "superquadric"

    def needed(self, plan: FeaturePlan) -> list[str]:
        names = set(datasets.shape_test_objects().objects)
        for action in datasets.action_table().actions:
            for clean in (False, True):
                objects = datasets.shape_train(action, clean=clean).objects
                for seed in plan.seeds:
                    names.update(objects[i] for i in sq_training_rows(objects, seed, plan.quick))
        return sorted(names)

    def prepare(self, plan: FeaturePlan) -> dict:
        from toolsub.experiments.common import digest
        from toolsub.experiments.runner import Cell, run_grid
        from toolsub.io.writers import write_frame
        from toolsub.io.files import sha256_file

        stored = stored_superquadric_fits()
        names = self.needed(plan)
        shas = {n: sha256_file(datasets.cloud_path(n)) for n in names}
        missing = [n for n in names if shas[n] not in stored.index]
        # Each cloud's content is part of the key: a cloud replaced is fitted again.
        cells = [Cell(plan.experiment, "sq-features", {
            "names": missing[i:i + SQ_CHUNK], "data": plan.data, "chunk": i // SQ_CHUNK,
            "clouds_sha": digest(*(shas[n] for n in missing[i:i + SQ_CHUNK]))}, code=plan.code)
            for i in range(0, len(missing), SQ_CHUNK)]
        fitted = run_grid(cells, _fit_cell, plan.cache(), plan.settings, stage="superquadric fits")
        # Two clouds of the same content (copies under two names) share one stored row.
        known = stored.loc[[shas[n] for n in names if n not in missing]].reset_index()
        known["name"] = [n for n in names if n not in missing]
        table = pd.concat([known, fitted], ignore_index=True).sort_values("name")
        path = plan.out / "superquadric_features.csv"
        write_frame(table, path)
        return {"sq_table": str(path), "sq_sha": digest(path.read_bytes()),
                "quick": plan.quick, "sq_stored": len(names) - len(missing)}

    def inputs(self, train, test, params: dict, seed: int):
        table = pd.read_csv(params["sq_table"]).set_index("name")
        columns = [c for c in table.columns if c.startswith("f") and c[1:].isdigit()]
        keep = sq_training_rows(train.objects, seed, params.get("quick", False))
        objects, labels = [train.objects[i] for i in keep], np.asarray(train.labels)[keep]
        return (Features("superquadric", table.loc[objects, columns].to_numpy(float)), labels,
                np.asarray(objects),
                Features("superquadric", table.loc[list(test.objects), columns].to_numpy(float)))

    def seconds_per_object(self, plan: FeaturePlan, params: dict) -> float:
        """Fits of the 30 test clouds made here, timed (the stored fits' seconds were measured
        where they were made); their parameters are compared with the stored ones in
        :func:`timing_check`."""
        from toolsub.experiments.runner import Cell, run_grid

        names = sorted(datasets.shape_test_objects().objects)
        chunk = SQ_TIMING_CHUNK
        if plan.quick:  # QUICK: the code path, not the number
            names = names[:QUICK_TIMED_CLOUDS]
        cells = [Cell(plan.experiment, "sq-timing", {"names": names[i:i + chunk],
                                                     "data": plan.data, "chunk": i // chunk},
                      code=plan.code) for i in range(0, len(names), chunk)]
        fresh = run_grid(cells, _fit_cell, plan.cache(), plan.settings,
                         stage="superquadric timing")
        difference = timing_check(fresh, pd.read_csv(params["sq_table"]))
        print(f"superquadric fits made here against the ones used: largest difference "
              f"{difference:.3g}", flush=True)
        return float(fresh["seconds"].mean())


def timing_check(fresh: pd.DataFrame, table: pd.DataFrame) -> float:
    """The largest difference between fits made here and the fits the run used (0 where the
    stored fits reproduce exactly on this machine)."""
    columns = [c for c in fresh.columns if c.startswith("f") and c[1:].isdigit()]
    used = table.set_index("name").loc[fresh["name"], columns].to_numpy(float)
    return float(np.max(np.abs(fresh[columns].to_numpy(float) - used))) if len(fresh) else 0.0
