"""Experiment 1: shape matching on the 30 unseen test objects (``make exp1``).

    python -m toolsub.experiments exp1               # settings from the environment
    SEEDS=3 SCHEDULE=paper python -m toolsub.experiments exp1
    QUICK=1 METHODS=dual,superquadric python -m toolsub.experiments exp1

Writes ``results/exp1/``: ``scores.csv`` (protocol, method, seed, action, item, label, score),
``summary.csv`` (accuracy per protocol x method x action, mean and SD over seeds),
``timing.csv`` (seconds per object), ``anova.csv``, ``posthoc.csv``, ``tukey.csv``,
``significant.csv`` (post-hoc differences at p < 0.01), ``superquadric_features.csv``,
``features/`` (toolsub's stable ESF of the clouds and their simulated views),
``views_scores.csv`` and ``views_summary.csv`` (every ESF or descriptor method scoring simulated
views of the 30 test objects: ``input`` = ``view``, cameras on a sphere, or ``view-above``, as
the real scans were taken), ``models/`` (the fitted scorers, for experiment 3) and ``run.json``. Cells
are cached in ``results/exp1/cells/``, keyed by their code: a second run computes nothing.
"""

from __future__ import annotations

import time

import pandas as pd

from toolsub import datasets
from toolsub.actions import ACTIONS
from toolsub.experiments import methods, robust, shape
from toolsub.experiments.common import SCORE_COLUMNS, digest, network_config
from toolsub.experiments.fingerprint import ExperimentCode, write_run
from toolsub.experiments.runner import (Cell, Stopwatch, run_grid, run_record, with_model,
                                        write_frame, write_model_index)
from toolsub.experiments.settings import Settings
from toolsub.experiments.summary import (accuracy_statistics, accuracy_summary,
                                         timing_summary, write_statistics)
from toolsub.io.files import sha256_file
from toolsub.models.config import config_to_dict

#: The code of the cells and the driver; bump ``version`` when a result's meaning changes
#: without its code changing.
CODE = ExperimentCode(cells_module="toolsub.experiments.shape", driver_module=__name__,
                      version=2)
SQ_CHUNK = 25


def sq_cells(settings: Settings, seeds, data: str, code: str) -> list[Cell]:
    """SQ fits of every cloud the superquadric methods need (trained with ``seeds``), in
    chunks."""
    names = set(datasets.shape_test_objects().objects)
    for action in ACTIONS:
        for protocol in shape.PROTOCOLS:
            objects = datasets.shape_train(action, clean=protocol == "clean").objects
            for seed in seeds:
                names.update(objects[i] for i in shape.sq_training_rows(objects, seed,
                                                                         settings.quick))
    names = sorted(names)
    # Each cloud's content is part of the key: a cloud replaced (the reduced copy by the
    # full-size original, say) is fitted again.
    return [Cell("exp1", "sq-features", {
        "names": names[i:i + SQ_CHUNK], "data": data, "chunk": i // SQ_CHUNK,
        "clouds_sha": digest(*(sha256_file(datasets.cloud_path(n))
                               for n in names[i:i + SQ_CHUNK]))}, code=code)
        for i in range(0, len(names), SQ_CHUNK)]


def view_cells(settings: Settings, data: str, out, code: str, bank: str) -> list[Cell]:
    """Feature cells of one bank (:data:`robust.BANKS`): every training and test cloud, with
    its simulated views."""
    names = set(datasets.shape_test_objects().objects)
    for action in ACTIONS:
        names.update(datasets.shape_train(action).objects)
    return robust.feature_cells(names, data, out / "features", settings.quick, code=code,
                                bank=bank)


def grid(settings: Settings, chosen, data: str, out, sq_table, feature_files: dict,
         code: str) -> list[Cell]:
    """Every method cell: protocol x action x method x the method's seeds."""
    sq_digest = digest(sq_table.read_bytes()) if sq_table.is_file() else None
    released = datasets.data_root() / "published" / "manifest.json"
    released_sha = sha256_file(released) if released.is_file() else None
    features = {shape.BANK_PARAMS[bank]: list(files) for bank, files in feature_files.items()}
    cells = []
    for protocol in shape.PROTOCOLS:
        for action in ACTIONS:
            train = datasets.shape_train(action, clean=protocol == "clean")
            test = datasets.shape_test(action)
            base = {"protocol": protocol, "action": action, "data": data,
                    "data_sha": digest(train.features, train.labels, *train.objects),
                    "test_sha": digest(test.features, test.labels, *test.objects)}
            for method in chosen:
                if protocol not in method.protocols:
                    continue
                if settings.quick and protocol == "paper" and method.configs:
                    continue  # QUICK: the trained networks' code paths, on one protocol
                params = dict(base)
                if method.shape_input == "superquadric":
                    params.update(quick=settings.quick, sq_table=str(sq_table),
                                  sq_sha=sq_digest)
                else:
                    params.update(features)
                if method.released:
                    anchors = datasets.shape_anchor_examples(action, clean=protocol == "clean")
                    params.update(released_sha=released_sha,
                                  anchors_sha=digest(anchors.features, *anchors.objects))
                if "shape" in method.configs:
                    config, schedule = network_config(method.config("shape"), settings)
                    params.update(config=config_to_dict(config), schedule=schedule)
                for seed in method.seeds(settings.seeds):
                    cell = Cell("exp1", method.name, {**params, "seed": seed}, code=code)
                    if method.saves_model:
                        cell = with_model(cell, out / "models",
                                          f"{method.name}-{protocol}-{action}-seed{seed}")
                    cells.append(cell)
    return cells


def esf_seconds_per_object() -> float:
    """toolsub's ESF of the 30 test clouds, one thread: an ESF method's feature time."""
    from toolsub.features.esf import esf
    from toolsub.io.ply import read_points

    clouds = [read_points(datasets.cloud_path(n)) for n in datasets.shape_test_objects().objects]
    start = time.perf_counter()
    for cloud in clouds:
        esf(cloud, seed=0)
    return (time.perf_counter() - start) / len(clouds)


def descriptor_seconds_per_object(parts, quick: bool = False) -> float:
    """toolsub's descriptor step of ``parts`` on the 30 test clouds, one thread."""
    from toolsub.io.ply import read_points

    clouds = [read_points(datasets.cloud_path(n)) for n in datasets.shape_test_objects().objects]
    step = robust.descriptor_step(parts, quick)
    start = time.perf_counter()
    step(clouds)
    return (time.perf_counter() - start) / len(clouds)


def feature_seconds(chosen, sq_fits: pd.DataFrame, quick: bool = False) -> dict[str, float]:
    """Seconds per test object of each method's features (ESF draws, descriptor blocks, or
    the SQ fit)."""
    test_objects = set(datasets.shape_test_objects().objects)
    sq_time = sq_fits[sq_fits["name"].isin(test_objects)]["seconds"].mean() \
        if len(sq_fits) else float("nan")
    esf_time = esf_seconds_per_object()
    blocks = {m.descriptors: descriptor_seconds_per_object(m.descriptors, quick)
              for m in chosen if m.descriptors}
    return {m.name: sq_time if m.shape_input == "superquadric" else
            blocks[m.descriptors] if m.descriptors else
            esf_time * (robust.STABLE_DRAWS if m.uses_stable_esf else 1) for m in chosen}


def main(settings: Settings | None = None) -> None:
    settings = settings or Settings.from_env()
    driver_code = CODE.driver()  # the code as it was when the run began
    chosen = methods.for_experiment("exp1", settings.methods)
    out = settings.results / "exp1"
    data = str(datasets.data_root().resolve())
    code = CODE.cells()
    watch = Stopwatch()
    sq_table = out / "superquadric_features.csv"
    fits = pd.DataFrame({"name": [], "seconds": []})
    sq_seeds = sorted({s for m in chosen if m.shape_input == "superquadric"
                       for s in m.seeds(settings.seeds)})
    if sq_seeds:
        with watch("superquadric fits"):
            fits = run_grid(sq_cells(settings, sq_seeds, data, code), shape.work, out / "cells",
                            settings, stage="superquadric fits")
            write_frame(fits.sort_values("name"), sq_table)
    feature_files = {}
    if any(m.shape_input != "superquadric" for m in chosen):
        # Every ESF or descriptor method scores both banks' views of the test objects.
        for bank, stage in (("sphere", "stable ESF and views"),
                            ("above", "descriptors and views from above")):
            with watch(stage):
                cells = view_cells(settings, data, out, code, bank)
                run_grid(cells, shape.work, out / "cells", settings, stage=stage)
                feature_files[bank] = [c.params["file"] for c in cells]
    with watch("training and scoring"):
        cells = grid(settings, chosen, data, out, sq_table, feature_files, code)
        frame = run_grid(cells, shape.work, out / "cells", settings, stage="experiment 1")
        write_model_index(cells, out / "models")
    with watch("tables and statistics"):
        summary = write_tables(frame, out, feature_seconds(chosen, fits, settings.quick))
    configs = {m.name: config_to_dict(network_config(m.config("shape"), settings)[0])
               for m in chosen if "shape" in m.configs}
    write_run(run_record(settings, configs, watch.seconds, {
        "experiment": 1, "cells": frame.attrs.get("cells"), "data": data,
        "protocols": list(shape.PROTOCOLS), "robust": robust.settings_meta(settings.quick),
        "methods": [m.name for m in chosen], "cell_code": code}, code=driver_code),
        out / "run.json")
    print(summary[summary["action"] == "mean"].to_string(index=False))
    print(f"wrote {out}/ in {sum(watch.seconds.values()):.0f} s")


def write_tables(frame: pd.DataFrame, out, seconds: dict[str, float]) -> pd.DataFrame:
    """The results files of experiment 1 from its cells' rows; returns the summary."""
    is_view = frame["input"].ne("complete")
    views, frame = frame[is_view], frame[~is_view]
    scores = frame[SCORE_COLUMNS].sort_values(["protocol", "method", "action", "seed", "item"])
    write_frame(scores, out / "scores.csv")
    summary = accuracy_summary(scores)
    write_frame(summary, out / "summary.csv")
    if len(views):
        views = views[SCORE_COLUMNS + ["input", "view"]].astype({"view": int}).sort_values(
            ["input", "protocol", "method", "action", "seed", "item", "view"])
        write_frame(views, out / "views_scores.csv")
        write_frame(pd.concat([accuracy_summary(part).assign(input=kind)
                               for kind, part in views.groupby("input")], ignore_index=True),
                    out / "views_summary.csv")
    write_frame(timing_summary(frame, seconds), out / "timing.csv")
    write_statistics(accuracy_statistics(scores), out)
    return summary
