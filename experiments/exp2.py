"""Experiment 2: material matching on the 58 unseen readings (``make exp2``).

    python -m experiments.exp2             # settings from the environment
    FOLDS=5 MATERIAL_SEEDS=3 python -m experiments.exp2
    QUICK=1 python -m experiments.exp2

Writes ``results/exp2/``: ``scores.csv`` (protocol, method, seed, action, item, label, score,
material), ``summary.csv``, ``shares.csv`` (per method and action, the share of each material
predicted suitable: the paper's Fig. 8), ``anova.csv``, ``posthoc.csv``, ``tukey.csv``,
``significant.csv``, ``models/`` (the fold-0 dual networks, for experiment 3) and ``run.json``.

The retrained material networks train for ``MATERIAL_SEEDS`` seeds (default 2; each is K fits
per action of a 426-284-128 network, about half a minute each here) on ``FOLDS`` folds by object
(default 3); the protocol is described in :mod:`toolsub.experiments.material`.
"""

from __future__ import annotations

import os

import pandas as pd

from toolsub import datasets
from toolsub.actions import ACTIONS, default_table
from toolsub.errors import ToolsubError
from toolsub.experiments import material
from toolsub.experiments.common import SCORE_COLUMNS, digest, network_config
from toolsub.experiments.runner import (Cell, Settings, Stopwatch, run_grid, run_record,
                                        with_model, write_frame, write_json,
                                        write_model_index)
from toolsub.io.files import sha256_file
from toolsub.experiments.summary import (accuracy_statistics, accuracy_summary, correctness,
                                         write_statistics)
from toolsub.models import MATERIAL_DUAL, MATERIAL_MULTICLASS, MATERIAL_SIMPLE
from toolsub.models.config import config_to_dict

NETWORKS = {"dual": MATERIAL_DUAL, "simple": MATERIAL_SIMPLE}


def material_settings(settings: Settings) -> tuple[tuple[int, ...], int]:
    """The seeds and the number of folds of this experiment."""
    try:
        seeds = int(os.environ.get("MATERIAL_SEEDS", "1" if settings.quick else "2"))
        folds = int(os.environ.get("FOLDS", "2" if settings.quick else "3"))
    except ValueError:
        raise ToolsubError("MATERIAL_SEEDS and FOLDS must be whole numbers") from None
    if folds < 2:
        raise ToolsubError("FOLDS must be at least 2")
    return tuple(settings.seeds[:seeds]) if seeds <= len(settings.seeds) \
        else tuple(range(seeds)), folds


def grid(settings: Settings, data: str, out) -> list[Cell]:
    protocol = material.protocol_name()
    seeds, n_folds = material_settings(settings)
    pool = material.training_pool().readings
    test = datasets.material_test()
    table = default_table()
    released = datasets.data_root() / "published" / "manifest.json"
    base = {"protocol": protocol, "data": data, "folds": n_folds,
            "data_sha": digest(pool.spectra, *pool.objects, *pool.materials),
            "test_sha": digest(test.spectra, *test.objects, *test.materials),
            "table": {a: sorted(table.suits[a]) for a in table.actions}}
    folds = range(n_folds) if protocol == "pooled-kfold" else [-1]
    configs = {m: network_config(c, settings) for m, c in NETWORKS.items()}
    multiclass, multiclass_schedule = network_config(MATERIAL_MULTICLASS, settings)
    cells = []
    for seed in seeds:
        for fold in folds:
            for action in ACTIONS:
                for method, (config, schedule) in configs.items():
                    cell = Cell("exp2", method, {**base, "seed": seed, "fold": fold,
                                                 "action": action,
                                                 "config": config_to_dict(config),
                                                 "schedule": schedule})
                    if method == "dual" and fold in (0, -1):  # kept for experiment 3
                        cell = with_model(cell, out / "models", f"dual-{action}-seed{seed}")
                    cells.append(cell)
            cells.append(Cell("exp2", "multiclass", {
                **base, "seed": seed, "fold": fold, "config": config_to_dict(multiclass),
                "schedule": multiclass_schedule}))
    released_sha = sha256_file(released) if released.is_file() else None
    cells += [Cell("exp2", "published", {**base, "action": a, "seed": 0,
                                         "released_sha": released_sha}) for a in ACTIONS]
    return cells


def material_shares(scores: pd.DataFrame) -> pd.DataFrame:
    """Per method and action, the share of each material's readings predicted suitable (the
    method's decision: score >= 0.5, or the multi-class classifier's material), over seeds."""
    graded = correctness(scores).assign(
        predicted=lambda f: (f["correct"] == f["label"]).astype(float))
    return graded.groupby(["method", "action", "material"], as_index=False).agg(
        share=("predicted", "mean"), readings=("item", "nunique"))


def main() -> None:
    settings = Settings.from_env()
    out = settings.results / "exp2"
    data = str(datasets.data_root().resolve())
    watch = Stopwatch()
    with watch("training and scoring"):
        cells = grid(settings, data, out)
        frame = run_grid(cells, material.work, out / "cells", settings, stage="experiment 2")
        write_model_index(cells, out / "models")
    with watch("tables and statistics"):
        columns = SCORE_COLUMNS + ["material", "fold"] + \
            (["decision"] if "decision" in frame.columns else [])
        scores = frame[columns].sort_values(["protocol", "method", "action", "seed", "item"])
        write_frame(scores, out / "scores.csv")
        summary = accuracy_summary(scores)
        write_frame(summary, out / "summary.csv")
        write_frame(material_shares(scores), out / "shares.csv")
        # All methods on one footing: the released networks' protocol is folded in so that
        # the statistics compare every method on the same 58 readings.
        comparable = scores.assign(protocol="all")
        write_statistics(accuracy_statistics(comparable), out)
        decisions = frame[frame["method"] == "multiclass"]
        if len(decisions):
            write_frame(decisions[["seed", "fold", "action", "item", "material",
                                   "predicted_material", "decision", "label"]],
                        out / "multiclass_decisions.csv")
    seeds, folds = material_settings(settings)
    configs = {m: config_to_dict(network_config(c, settings)[0])
               for m, c in {**NETWORKS, "multiclass": MATERIAL_MULTICLASS}.items()}
    write_json(run_record(settings, configs, watch.seconds, {
        "experiment": 2, "cells": frame.attrs.get("cells"), "data": data,
        "protocol": material.protocol_name(),
        "material_seeds": list(seeds), "folds": folds,
        "training_note": material.training_pool().note}), out / "run.json")
    print(summary[summary["action"] == "mean"].to_string(index=False))
    print(f"wrote {out}/ in {sum(watch.seconds.values()):.0f} s")


if __name__ == "__main__":
    main()
