"""Experiment 2: material matching on the 58 unseen readings (``make exp2``).

    python -m toolsub.runs exp2             # settings from the environment
    FOLDS=5 MATERIAL_SEEDS=3 python -m toolsub.runs exp2
    QUICK=1 python -m toolsub.runs exp2

Writes ``results/exp2/``: ``scores.csv`` (protocol, method, seed, action, item, label, score,
material), ``summary.csv``, ``shares.csv`` (per method and action, the share of each material
predicted suitable: the paper's Fig. 8), ``anova.csv``, ``posthoc.csv``, ``tukey.csv``,
``significant.csv``, ``multiclass_decisions.csv``, ``models/`` (the fold-0 networks kept for
experiment 3) and ``run.json``. It runs the paper's material methods (released networks, Dual
NN and Simple NN retrained, the multi-class classifier); a study runs its own through
:func:`run_material_methods`.

The retrained networks train for ``MATERIAL_SEEDS`` seeds (default 2) on ``FOLDS`` folds by
object (default 3); the protocol is described in :mod:`toolsub.experiments.material_cells`.
"""

from __future__ import annotations

import pandas as pd

from toolsub import datasets
from toolsub.experiments import material_cells
from toolsub.experiments.common import SCORE_COLUMNS, network_config, readings_digest
from toolsub.experiments.fingerprint import ExperimentCode
from toolsub.experiments import methods
from toolsub.experiments.record import run_experiment
from toolsub.experiments.runner import Cell, Sharing, run_grid, with_model, write_model_index
from toolsub.io.writers import write_frame
from toolsub.progress import Stopwatch
from toolsub.experiments.settings import Settings
from toolsub.experiments.summary import (accuracy_statistics, accuracy_summary, correctness,
                                         write_statistics)
from toolsub.io.files import sha256_file
from toolsub.models.config import config_to_dict
from toolsub.results import SUMMARY, MODELS

#: The code of the cells and the driver; bump ``version`` when a result's meaning changes
#: without its code changing.
CODE = ExperimentCode(cells_module="toolsub.experiments.material_cells", driver_module=__name__,
                      version=2)
#: Material seeds unless MATERIAL_SEEDS says otherwise (each is K fits per action).
DEFAULT_MATERIAL_SEEDS = 2


def grid(settings: Settings, chosen, data: str, out, code: str, experiment: str = "exp2"
         ) -> list[Cell]:
    protocol = material_cells.protocol_name()
    seeds, n_folds = settings.material_plan(DEFAULT_MATERIAL_SEEDS)
    pool = material_cells.training_pool().readings
    test = datasets.material_test()
    table = datasets.action_table()
    released = datasets.published_dir() / "manifest.json"
    released_sha = sha256_file(released) if released.is_file() else None
    base = {"protocol": protocol, "data": data, "folds": n_folds,
            "data_sha": readings_digest(pool), "test_sha": readings_digest(test),
            "table": {a: sorted(table.suits[a]) for a in table.actions}}
    folds = range(n_folds) if protocol == "pooled-kfold" else [-1]
    cells = []
    for method in chosen:
        if method.released:
            cells += [Cell(experiment, method.name, {**base, "action": a, "seed": 0,
                                                 "released_sha": released_sha}, code=code)
                      for a in datasets.action_table().actions]
            continue
        trained = dict(base)
        if "material" in method.configs:  # a network (the chemometric classifier has none)
            config, schedule = network_config(
                material_cells.config_for_table(method.config("material")), settings)
            trained.update(config=config_to_dict(config), schedule=schedule)
        for seed in method.seeds(seeds):
            for fold in folds:
                for action in ((None,) if method.all_actions else datasets.action_table().actions):
                    params = {**trained, "seed": seed, "fold": fold}
                    if action is not None:
                        params["action"] = action
                    cell = Cell(experiment, method.name, params, code=code)
                    if method.saves_model and fold in (0, -1):
                        # A classifier's one fit serves every action: saved once, as "all".
                        cell = with_model(cell, out / MODELS,
                                          f"{method.name}-{action or 'all'}-seed{seed}")
                    cells.append(cell)
    return cells


#: A network of one action fits what the network of another fits where the two actions'
#: suitable materials are the same (the same labels on the same readings, the same seed and
#: fold): flip, hit and rake share one fit in the paper's table, cut and scoop another. It
#: runs once, for the first of them; the others get its rows (their action's name on them)
#: and its model. Same numbers, half of experiment 2's fits.
ACTION_SHARING = Sharing.across(
    "action", shares=lambda cell: methods.get(cell.method).shares_fits and "action" in cell.params,
    extra=lambda cell: cell.params["table"][cell.params["action"]])   # its suitable materials


def material_shares(scores: pd.DataFrame) -> pd.DataFrame:
    """Per method and action, the share of each material's readings predicted suitable (the
    method's decision: score >= 0.5, or the multi-class classifier's material), over seeds."""
    graded = correctness(scores).assign(
        predicted=lambda f: (f["correct"] == f["label"]).astype(float))
    return graded.groupby(["method", "action", "material"], as_index=False).agg(
        share=("predicted", "mean"), readings=("item", "nunique"))


def run_material_methods(settings: Settings, chosen, out, code: str, stage: str,
                         experiment: str = "exp2", work=material_cells.work, tables=None
                         ) -> tuple[pd.DataFrame, dict, Stopwatch]:
    """Fits and tables of the material methods ``chosen`` into ``out``: ``(summary, run.json
    fields, stopwatch)``. Experiment 2 runs the paper's methods; a study its own, through
    ``work``; ``tables`` as :func:`toolsub.experiments.exp1.run_shape_methods` takes it."""
    data = str(datasets.data_root().resolve())
    watch = Stopwatch()
    with watch("training and scoring"):
        cells = grid(settings, chosen, data, out, code, experiment)
        frame = run_grid(cells, work, out / "cells", settings, stage=stage,
                         sharing=ACTION_SHARING)
        write_model_index(cells, out / MODELS, frame.attrs.get("twins"))
    with watch("tables and statistics"):
        summary = write_tables(frame, out if tables is None else tables)
    seeds, folds = settings.material_plan(DEFAULT_MATERIAL_SEEDS)
    configs = {m.name: config_to_dict(network_config(m.config("material"), settings)[0])
               for m in chosen if "material" in m.configs}
    fields = {"cells": frame.attrs.get("cells"), "data": data,
              "protocol": material_cells.protocol_name(), "material_seeds": list(seeds),
              "folds": folds, "methods": [m.name for m in chosen], "cell_code": code,
              "training_note": material_cells.training_pool().note, "configs": configs}
    return summary, fields, watch


def main(settings: Settings | None = None) -> None:
    settings = settings or Settings.from_env()
    run_experiment(settings, CODE, "exp2", run_material_methods, "experiment 2")


def write_tables(frame: pd.DataFrame, out) -> pd.DataFrame:
    """The results files of experiment 2 from its cells' rows; returns the summary."""
    columns = SCORE_COLUMNS + ["material", "fold"] + \
        (["decision"] if "decision" in frame.columns else [])
    scores = frame[columns].sort_values(["protocol", "method", "action", "seed", "item"])
    write_frame(scores, out / "scores.csv")
    summary = accuracy_summary(scores)
    write_frame(summary, out / SUMMARY)
    write_frame(material_shares(scores), out / "shares.csv")
    # All methods on one footing: the released networks' protocol is folded in so that the
    # statistics compare every method on the same 58 readings.
    write_statistics(accuracy_statistics(scores.assign(protocol="all")), out)
    if "predicted_material" in frame.columns:
        decisions = frame[frame["predicted_material"].notna()]
        write_frame(decisions[["method", "seed", "fold", "action", "item", "material",
                               "predicted_material", "decision", "label"]],
                    out / "multiclass_decisions.csv")
    return summary
