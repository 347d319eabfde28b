"""A second training-side criterion: grouped cross-validation over every labelled training tool.

The criterion of :mod:`~toolsub.studies.real_objects.criterion` rests on experiment 1's 30 test
objects (a handful of suitable ones per action), so a few objects move it by several points.
This one uses every labelled training tool of the clean protocol (69 to 234 per action):

- **Folds by object**: per action, :data:`FOLDS` stratified folds of the training objects
  (:func:`toolsub.estimate.fold_of_rows`, seeded by :data:`FOLD_SEED`); an object and all its
  views are on one side of a fold, and so are objects whose clouds are the same file content
  under two names (the authors' data holds such copies: :func:`object_folds`).
- **Fits**: every candidate source's shape method, at the first of its seeds, refitted on each
  fold's training objects (and their views, where it trains on them) as experiment 1 fits it
  (a method on the household objects made in code: on those, and on the fold's tools where it
  takes the authors' tools too; one measured along the rig's up is left out, as the tools have
  no common up).
- **Scores**: each held-out object's simulated views from above (the bank the real scans are
  matched with), and from them sets as the first criterion makes them
  (:func:`~toolsub.studies.real_objects.criterion.simulated_sets`): a held-out suitable object
  beside 9 held-out unsuitable ones, one random view each, :data:`~toolsub.studies.
  real_objects.criterion.CRITERION_DRAWS` times. Its Hit@1, mean over actions, folds and draws,
  is the CV criterion; its spread is the SD over the folds.

Nothing here reads a real object or an experiment-1 test object. The study reports it beside the
first criterion and the real objects (``criterion_cv.csv``; the variants table), with the rank
correlation of each with the real objects: measured, never used to choose (the selection rule
was declared before this criterion existed and stays).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.estimate import fold_of_rows
from toolsub.experiments import exp1, methods
from toolsub.experiments.runner import Cell, run_grid
from toolsub.experiments.common import cell_config, release_tensorflow
from toolsub.experiments.shape_cells import view_rows
from toolsub.io.esf_csv import EsfTable
from toolsub.studies.real_objects.banks import quick_training_rows
from toolsub.studies.real_objects.criterion import SET_SIZE, simulated_sets
from toolsub.studies.real_objects.methods import STUDY  # registers the methods a worker fits

#: Folds per action (each a refit of every candidate method at one seed).
FOLDS = 3
#: QUICK=1: two folds of the first action alone, and of the methods that train networks only
#: the first (the code path, in seconds).
QUICK_FOLDS = 2
#: The seed of the fold assignment.
FOLD_SEED = 2026
#: The ``experiment`` of the cells (apart from the study's fits of the same methods).
EXPERIMENT = "real-objects-cv"


def candidate_methods(sources, chosen=None) -> list:
    """The shape methods of the candidate sources, once each, in the declared order (of
    ``chosen``, the methods a run was asked for, where given)."""
    names = list(dict.fromkeys(s.shape for s in sources if s.candidate))
    allowed = None if chosen is None else {m.name for m in chosen}
    # A method on features measured along the rig's up cannot describe the held-out tools.
    return [methods.get(name) for name in names if (allowed is None or name in allowed)
            and methods.get(name).features.scores_training_tools]


def cells(settings, chosen, data: str, out, params_of: dict, code: str) -> list[Cell]:
    """A cell per method, action and fold: the study's grid of ``chosen`` at the first seed,
    without saving models, times the folds."""
    first = replace(settings, seeds=settings.seeds[:1])
    folds = QUICK_FOLDS if settings.quick else FOLDS
    actions = datasets.action_table().actions[:1] if settings.quick else None
    out_cells = []
    for cell in exp1.grid(first, chosen, data, out, params_of, code, experiment=EXPERIMENT):
        if actions is not None and cell.params["action"] not in actions:
            continue
        params = {k: v for k, v in cell.params.items()
                  if k not in ("model", "model_stem", "outputs", "test_sha")}
        for fold in range(folds):
            out_cells.append(Cell(cell.experiment, cell.method,
                                  {**params, "fold": fold, "folds": folds,
                                   "fold_seed": FOLD_SEED}, code=code))
    return out_cells


def training_objects(action: str, quick: bool) -> EsfTable:
    """The clean protocol's training table of ``action`` (QUICK: the few objects the banks
    hold)."""
    table = datasets.shape_train(action, clean=True)
    return table.subset(quick_training_rows(table)) if quick else table


def object_folds(table: EsfTable, folds: int, seed: int = FOLD_SEED) -> np.ndarray | None:
    """The fold of each object of ``table``, grouped by its cloud's content (a copy of a
    cloud under another name is the same object: it must not train the model that is tested
    on it); None when there are too few objects for folds."""
    from toolsub.io.files import file_digest

    content = [file_digest(datasets.cloud_path(name)) for name in table.objects]
    return fold_of_rows(table.labels, content, seed, folds)


def work(cell: Cell) -> pd.DataFrame:
    """One fold of one method and action: fit on the fold's training objects, score the
    held-out objects' views from above (rows as experiment 1's view rows, with ``fold``)."""
    p = cell.params
    with datasets.using_data_root(p["data"]):
        method = methods.get(cell.method)
        table = training_objects(p["action"], p.get("quick", False))
        fold = object_folds(table, p["folds"], p["fold_seed"])
        if fold is None or p["fold"] > fold.max():
            return pd.DataFrame()
        kept, held = table.subset(fold != p["fold"]), table.subset(fold == p["fold"])
        X, y, groups, _ = method.features.inputs(kept, held, p, p["seed"])
        scorer = method.build("shape", cell_config(p), p.get("schedule", "fast"), p["seed"],
                              action=p["action"])
        scorer.fit(X, y, groups=groups)
        release_tensorflow()
        rows = view_rows(p, method.name, method.features, scorer, held, "above")
    return rows.assign(fold=int(p["fold"]))


def run(settings, sources, out, params_of: dict, code: str) -> pd.DataFrame:
    """The held-out view scores of every fold. ``params_of``: the study's prepared features of
    each of its shape methods (:func:`toolsub.experiments.exp1.prepare_features`: its banks)."""
    from toolsub.studies.real_objects.generated import runnable

    study_methods, _ = runnable(methods.for_experiment("exp1", settings.methods, study=STUDY),
                                datasets.action_table().actions)
    chosen = candidate_methods(sources, study_methods)
    if settings.quick:
        networks = [m for m in chosen if m.configs]
        chosen = [m for m in chosen if not m.configs or m is networks[0]]
    data = str(datasets.data_root().resolve())
    grid = cells(settings, chosen, data, out, params_of, code)
    return run_grid(grid, work, out / "criterion_cv" / "cells", settings,
                    stage="real objects: cross-validated criterion")


def fold_sets(scores: pd.DataFrame) -> pd.DataFrame:
    """Per method, action, fold and draw: the simulated-set metrics of the held-out views
    (sets of :data:`SET_SIZE`, or of every held-out unsuitable object beside the suitable one
    where a fold holds fewer, as in a QUICK run)."""
    frames = []
    for fold, part in scores.groupby("fold"):
        unsuitable = part[part["label"] == 0].groupby(["method", "action"])["item"].nunique()
        size = int(min(SET_SIZE, 1 + unsuitable.min())) if len(unsuitable) else SET_SIZE
        if size < 2:
            continue
        frames.append(simulated_sets(part, set_size=size).assign(fold=int(fold),
                                                                 set_size=size))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def criterion_cv(scores: pd.DataFrame) -> pd.DataFrame:
    """Per method: the CV criterion (Hit@1 over the held-out sets, mean over actions, folds
    and draws), its Hit@5 and rank, and the SD of the per-fold means over the folds."""
    columns = ["method", "cv_hit@1", "cv_hit@5", "cv_rank", "cv_hit@1_sd", "folds"]
    sets = fold_sets(scores) if len(scores) else pd.DataFrame()
    if sets.empty:
        return pd.DataFrame(columns=columns)
    per_fold = sets.groupby(["method", "fold"], as_index=False)[["hit@1", "hit@5", "rank"]].mean()
    out = per_fold.groupby("method", as_index=False).agg(
        **{"cv_hit@1": ("hit@1", "mean"), "cv_hit@5": ("hit@5", "mean"),
           "cv_rank": ("rank", "mean"), "cv_hit@1_sd": ("hit@1", "std"),
           "folds": ("fold", "nunique")})
    return out.fillna({"cv_hit@1_sd": 0.0})[columns]
