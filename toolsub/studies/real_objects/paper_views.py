"""The paper's shape methods on simulated views of the 30 test objects (the real-object study).

The criterion compares every shape method on views of objects none trained on, the paper's
methods included; experiment 1 computes no views (the paper has none), so the study
scores them here from what experiment 1 saved: the retrained networks' models (both
protocols) and the released networks (clean: their anchors without the test objects). A
method on the authors' ESF rows scores the ESF of each bank's views (the sphere bank's, and
the ESF block of the above bank, which is that of the normalised cloud).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from toolsub import datasets
from toolsub.experiments import exp1, methods, shape_cells
from toolsub.experiments.runner import Cell, read_model_index, run_grid
from toolsub.experiments.shape_features import AUTHORS_ESF, FeaturePlan
from toolsub.studies.real_objects.banks import BankFeatures
from toolsub.results import models_folder

#: The features whose banks hold the views (both banks' ESF).
VIEW_SOURCE = BankFeatures("sphere")


def work(cell) -> pd.DataFrame:
    """Score one paper model's views of the test objects, for each bank."""
    from toolsub.models import load_scorer

    p = cell.params
    with datasets.using_data_root(p["data"]):
        test = datasets.shape_test(p["action"])
        scorer = shape_cells.published_scorer(p["action"], p["protocol"]) if p["released"] \
            else load_scorer(p["model"])
        frames = [shape_cells.view_rows(p, p["method"], VIEW_SOURCE, scorer, test, bank)
                  for bank in VIEW_SOURCE.view_banks]
    return pd.concat(frames, ignore_index=True)


def cells(settings, data: str, params: dict, index: dict[str, Path], code: str) -> list[Cell]:
    """One cell per paper shape method on ESF rows, protocol, action and seed whose model
    experiment 1 saved (the released networks need none)."""
    out = []
    for method in methods.for_experiment("exp1"):
        if method.features != AUTHORS_ESF:
            continue
        for protocol in shape_cells.PROTOCOLS:
            for action in datasets.action_table().actions:
                for seed in method.seeds(settings.seeds):
                    stem = f"{method.name}-{protocol}-{action}-seed{seed}"
                    if not method.released and stem not in index:
                        continue
                    model = None if method.released else str(index[stem])
                    out.append(Cell("real-objects", "paper-views", {
                        **params, "data": data, "method": method.name, "protocol": protocol,
                        "action": action,
                        "seed": seed, "released": method.released, "model": model,
                        "model_sha": _sha(model)}, code=code))
    return out


def _sha(path: str | None) -> str | None:
    from toolsub.io.files import sha256_file

    return sha256_file(path) if path else None


def run(settings, out: Path, code: str, tally: dict | None = None, tables: Path | None = None
        ) -> dict:
    """Score the paper's models on the views, merge the rows into the study's view tables
    (``views_scores.csv``, ``views_summary.csv`` in ``tables``, default ``out``, where the
    study's shape run wrote them); the run.json fields. ``tally`` receives the feature grids'
    cell counts (:meth:`FeaturePlan.count`)."""
    data = str(datasets.data_root().resolve())
    plan = FeaturePlan(settings, data, out, code, experiment="real-objects",
                       tally={} if tally is None else tally)
    params = VIEW_SOURCE.prepare(plan)
    index = read_model_index(models_folder(settings.results, "exp1"))
    grid = cells(settings, data, params, index, code)
    frame = run_grid(grid, work, out / "cells", settings, stage="real objects: paper views")
    add_view_rows(frame, out if tables is None else tables)
    return {"cells": frame.attrs.get("cells"), "methods": sorted(set(frame["method"]))
            if len(frame) else []}


def add_view_rows(frame: pd.DataFrame, tables: Path) -> None:
    """Merge view-score rows into the view tables of ``tables`` (``views_scores.csv``,
    ``views_summary.csv``; a row scored again replaces the earlier one)."""
    own = tables / "views_scores.csv"
    views = pd.concat([pd.read_csv(own) if own.is_file() else pd.DataFrame(), frame],
                      ignore_index=True)
    views = views.drop_duplicates(["input", "protocol", "method", "action", "seed", "item",
                                   "view"], keep="last")
    exp1.write_view_tables(views, tables)
