"""Experiment 1: shape matching on the 30 unseen test objects (``make exp1``).

    python -m toolsub.runs exp1               # settings from the environment
    SEEDS=3 SCHEDULE=paper python -m toolsub.runs exp1
    QUICK=1 METHODS=dual,superquadric python -m toolsub.runs exp1

Runs the paper's shape methods (released networks, Dual NN and Simple NN retrained under the
``paper`` and ``clean`` protocols, superquadrics) and writes ``results/exp1/``: ``scores.csv``
(protocol, method, seed, action, item, label, score), ``summary.csv`` (accuracy per protocol x
method x action, mean and SD over seeds), ``timing.csv`` (seconds per object), ``anova.csv``,
``posthoc.csv``, ``tukey.csv``, ``significant.csv`` (post-hoc differences at p < 0.01),
``superquadric_features.csv``, ``models/`` (the fitted scorers, for experiment 3) and
``run.json``. Cells are cached in ``results/exp1/cells/``, keyed by their code: a second run
computes nothing. The studies beyond the paper run the same machinery on their own methods
(:func:`run_shape_methods`) into their own folders.
"""

from __future__ import annotations

import pandas as pd

from toolsub import datasets
from toolsub.experiments import methods, shape_cells
from toolsub.experiments.common import SCORE_COLUMNS, network_config, table_digest
from toolsub.experiments.fingerprint import ExperimentCode
from toolsub.experiments.record import run_experiment
from toolsub.experiments.runner import Cell, Sharing, run_grid, with_model, write_model_index
from toolsub.io.writers import write_frame
from toolsub.progress import Stopwatch
from toolsub.experiments.settings import Settings
from toolsub.experiments.shape_features import FeaturePlan
from toolsub.experiments.summary import (accuracy_statistics, accuracy_summary,
                                         timing_summary, write_statistics)
from toolsub.io.files import sha256_file
from toolsub.models.config import config_to_dict
from toolsub.results import SUMMARY, MODELS

#: The code of the cells and the driver; bump ``version`` when a result's meaning changes
#: without its code changing.
CODE = ExperimentCode(cells_module="toolsub.experiments.shape_cells", driver_module=__name__,
                      version=3)


def grid(settings: Settings, chosen, data: str, out, params_of: dict, code: str,
         experiment: str = "exp1") -> list[Cell]:
    """Every method cell: protocol x action x method x the method's seeds (``params_of``:
    each method's feature parameters, from its features' ``prepare``)."""
    released = datasets.published_dir() / "manifest.json"
    released_sha = sha256_file(released) if released.is_file() else None
    cells = []
    # The clean protocol first: where the paper protocol's fit is the same, the clean cell
    # runs and serves both (PROTOCOL_SHARING).
    for protocol in sorted(shape_cells.PROTOCOLS, key=lambda p: p != "clean"):
        for action in datasets.action_table().actions:
            train = datasets.shape_train(action, clean=protocol == "clean")
            test = datasets.shape_test(action)
            base = {"protocol": protocol, "action": action, "data": data,
                    "data_sha": table_digest(train), "test_sha": table_digest(test)}
            for method in chosen:
                if protocol not in method.protocols:
                    continue
                if settings.quick and protocol == "paper" and method.configs:
                    continue  # QUICK: the trained networks' code paths, on one protocol
                params = {**base, **params_of[method.name],
                          "shape_features": method.features.to_meta(), "quick": settings.quick}
                if method.params:
                    params["hyperparameters"] = dict(method.params)
                if method.released:
                    anchors = datasets.shape_anchor_examples(action, clean=protocol == "clean")
                    params.update(released_sha=released_sha,
                                  anchors_sha=table_digest(anchors, labels=False))
                if "shape" in method.configs:
                    config, schedule = network_config(method.config("shape"), settings)
                    params.update(config=config_to_dict(config), schedule=schedule)
                for seed in method.seeds(settings.seeds):
                    cell = Cell(experiment, method.name, {**params, "seed": seed}, code=code)
                    if method.saves_model:
                        cell = with_model(cell, out / MODELS,
                                          f"{method.name}-{protocol}-{action}-seed{seed}")
                    cells.append(cell)
    return cells


#: A trained method's paper-protocol cell fits what its clean cell fits wherever the two
#: protocols' training tables are the same (every action whose released table holds no
#: experiment-1 test object: all but ``hit`` in the authors' data): it does not run, the clean
#: cell's rows and model serve it. Same numbers, half of experiment 1's fits. Only methods
#: whose fit ignores the protocol's name share (``Method.shares_fits``; the released
#: networks are loaded, not fitted).
PROTOCOL_SHARING = Sharing.across("protocol",
                                  shares=lambda cell: methods.get(cell.method).shares_fits)


def prepare_features(settings: Settings, chosen, data: str, out, code: str, watch: Stopwatch,
                     experiment: str = "exp1", tally: dict | None = None) -> tuple[dict, dict]:
    """Each distinct feature specification of ``chosen`` prepared once: ``(params per method,
    seconds per object per method)``. ``tally``, where given, receives the feature grids'
    cell counts per stage (:meth:`FeaturePlan.count`)."""
    prepared, seconds, params_of, seconds_of = {}, {}, {}, {}
    tally = {} if tally is None else tally
    for method in chosen:
        spec = method.features
        if spec.key() not in prepared:
            plan = FeaturePlan(settings, data, out, code, experiment=experiment, seeds=tuple(
                sorted({s for m in chosen if m.features == spec
                        for s in m.seeds(settings.seeds)})), tally=tally)
            with watch(f"features: {spec.name}"):
                prepared[spec.key()] = spec.prepare(plan)
                seconds[spec.key()] = spec.seconds_per_object(plan, prepared[spec.key()])
        params_of[method.name] = prepared[spec.key()]
        seconds_of[method.name] = seconds[spec.key()]
    return params_of, seconds_of


def run_shape_methods(settings: Settings, chosen, out, code: str, stage: str,
                      experiment: str = "exp1", prepared: tuple[dict, dict] | None = None,
                      work=shape_cells.work, tables=None) -> tuple[pd.DataFrame, dict,
                                                                   Stopwatch]:
    """Features, fits and tables of the shape methods ``chosen`` into ``out``: ``(summary,
    run.json fields, stopwatch)``. Experiment 1 runs the paper's methods; a study its own.
    ``prepared``: what :func:`prepare_features` returned for ``chosen``, where the caller
    prepared the features itself (to use them for more than these fits). ``work``: the cell
    function (a study's runs :func:`~toolsub.experiments.shape_cells.work` from a module that
    registers its methods, so that every worker process knows them). ``tables``: where the
    results files go (default ``out``; the cells' cache and the models stay in ``out``)."""
    data = str(datasets.data_root().resolve())
    watch = Stopwatch()
    params_of, seconds = prepared if prepared is not None else \
        prepare_features(settings, chosen, data, out, code, watch, experiment)
    with watch("training and scoring"):
        cells = grid(settings, chosen, data, out, params_of, code, experiment)
        frame = run_grid(cells, work, out / "cells", settings, stage=stage,
                         sharing=PROTOCOL_SHARING)
        write_model_index(cells, out / MODELS, frame.attrs.get("twins"))
    with watch("tables and statistics"):
        summary = write_tables(frame, out if tables is None else tables, seconds)
    configs = {m.name: config_to_dict(network_config(m.config("shape"), settings)[0])
               for m in chosen if "shape" in m.configs}
    fields = {"cells": frame.attrs.get("cells"), "data": data,
              "protocols": list(shape_cells.PROTOCOLS), "methods": [m.name for m in chosen],
              "features": {m.name: m.features.to_meta() for m in chosen}, "cell_code": code,
              "configs": configs,
              "superquadric_fits_stored": next((p["sq_stored"] for p in params_of.values()
                                                if "sq_stored" in p), None)}
    return summary, fields, watch


def main(settings: Settings | None = None) -> None:
    settings = settings or Settings.from_env()
    run_experiment(settings, CODE, "exp1", run_shape_methods, "experiment 1")


def write_tables(frame: pd.DataFrame, out, seconds: dict[str, float]) -> pd.DataFrame:
    """The results files of a shape run from its cells' rows; returns the summary."""
    is_view = frame["input"].ne("complete")
    views, frame = frame[is_view], frame[~is_view]
    scores = frame[SCORE_COLUMNS].sort_values(["protocol", "method", "action", "seed", "item"])
    write_frame(scores, out / "scores.csv")
    summary = accuracy_summary(scores)
    write_frame(summary, out / SUMMARY)
    if len(views):
        write_view_tables(views, out)
    write_frame(timing_summary(frame, seconds), out / "timing.csv")
    write_statistics(accuracy_statistics(scores), out)
    return summary


def write_view_tables(views: pd.DataFrame, out) -> None:
    """``views_scores.csv`` and ``views_summary.csv``: the scores of the test objects'
    simulated views (``input`` = the bank) and their accuracy."""
    views = views[SCORE_COLUMNS + ["input", "view"]].astype({"view": int}).sort_values(
        ["input", "protocol", "method", "action", "seed", "item", "view"])
    write_frame(views, out / "views_scores.csv")
    write_frame(pd.concat([accuracy_summary(part).assign(input=kind)
                           for kind, part in views.groupby("input")], ignore_index=True),
                out / "views_summary.csv")
