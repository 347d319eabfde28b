"""Experiment 1: shape matching on the 30 unseen test objects (``make exp1``).

    python -m experiments.exp1            # settings from the environment (see below)
    SEEDS=3 JOBS=2 SCHEDULE=paper python -m experiments.exp1
    QUICK=1 python -m experiments.exp1    # one seed, a few epochs: every code path, fast

Writes ``results/exp1/``: ``scores.csv`` (protocol, method, seed, action, item, label, score),
``summary.csv`` (accuracy per protocol x method x action, mean and SD over seeds),
``timing.csv`` (seconds per object), ``anova.csv``, ``posthoc.csv``, ``tukey.csv``,
``significant.csv`` (post-hoc differences at p < 0.01), ``superquadric_features.csv``,
``features/`` (toolsub's stable ESF of the clouds and their simulated views, for the robust
methods), ``views_scores.csv`` and ``views_summary.csv`` (every network scoring the simulated
views of the 30 test objects: accuracy on partial clouds), ``models/`` (the fitted networks, for experiment 3) and
``run.json``. Cells are cached in ``results/exp1/cells/``: a second run computes nothing.
"""

from __future__ import annotations

import os
import time

import pandas as pd

from toolsub import datasets
from toolsub.actions import ACTIONS
from toolsub.errors import ToolsubError
from toolsub.experiments import robust, shape
from toolsub.experiments.common import SCORE_COLUMNS, digest, network_config
from toolsub.experiments.runner import (Cell, Settings, Stopwatch, run_grid, run_record,
                                        with_model, write_frame, write_json,
                                        write_model_index)
from toolsub.io.files import sha256_file
from toolsub.experiments.summary import (accuracy_statistics, accuracy_summary,
                                         timing_summary, write_statistics)
from toolsub.models import SHAPE_DUAL, SHAPE_SIMPLE
from toolsub.models.config import config_to_dict

#: Networks trained per seed; the other methods are deterministic and run once.
NETWORKS = {"dual": SHAPE_DUAL, "simple": SHAPE_SIMPLE,
            **{m: {"dual": SHAPE_DUAL, "simple": SHAPE_SIMPLE}[robust.base_method(m)]
               for m in robust.METHODS}}
SQ_CHUNK = 25


def sq_cells(settings: Settings, data: str) -> list[Cell]:
    """SQ fits of every cloud the baseline needs, in chunks."""
    names = set(datasets.shape_test_objects().objects)
    for action in ACTIONS:
        for protocol in shape.PROTOCOLS:
            objects = datasets.shape_train(action, clean=protocol == "clean").objects
            for seed in settings.seeds:
                names.update(objects[i] for i in shape.sq_training_rows(objects, seed,
                                                                         settings.quick))
    names = sorted(names)
    # Each cloud's content is part of the key: a cloud replaced (the reduced copy by the
    # full-size original, say) is fitted again.
    return [Cell("exp1", "sq-features", {
        "names": names[i:i + SQ_CHUNK], "data": data, "chunk": i // SQ_CHUNK,
        "clouds_sha": digest(*(sha256_file(datasets.cloud_path(n))
                               for n in names[i:i + SQ_CHUNK]))})
        for i in range(0, len(names), SQ_CHUNK)]


def chosen_methods() -> tuple[str, ...]:
    """``METHODS=dual,simple`` runs only those (default: all)."""
    names = tuple(m.strip() for m in os.environ.get("METHODS", "").split(",") if m.strip())
    unknown = sorted(set(names) - set(shape.METHODS))
    if unknown:
        raise ToolsubError(f"METHODS: unknown {unknown}; the methods are "
                           f"{', '.join(shape.METHODS)}")
    return names or shape.METHODS


def view_cells(settings: Settings, data: str, out) -> list[Cell]:
    """Stable-ESF cells of every training and test cloud, with their simulated views."""
    names = set(datasets.shape_test_objects().objects)
    for action in ACTIONS:
        names.update(datasets.shape_train(action).objects)
    return robust.feature_cells(names, data, out / "features", settings.quick)


def grid(settings: Settings, data: str, out, sq_table, feature_files=()) -> list[Cell]:
    methods = chosen_methods()
    configs = {m: network_config(c, settings) for m, c in NETWORKS.items() if m in methods}
    sq_digest = digest(sq_table.read_bytes()) if sq_table.is_file() else None
    released = datasets.data_root() / "published" / "manifest.json"
    released_sha = sha256_file(released) if released.is_file() else None
    cells = []
    for protocol in shape.PROTOCOLS:
        for action in ACTIONS:
            train = datasets.shape_train(action, clean=protocol == "clean")
            test = datasets.shape_test(action)
            anchors = datasets.shape_anchor_examples(action, clean=protocol == "clean") \
                if "published" in methods else None
            base = {"protocol": protocol, "action": action, "data": data,
                    "data_sha": digest(train.features, train.labels, *train.objects),
                    "test_sha": digest(test.features, test.labels, *test.objects)}
            for seed in settings.seeds:
                for method, (config, schedule) in configs.items():
                    if settings.quick and method in robust.METHODS and protocol == "paper":
                        continue  # QUICK: the robust methods' code paths, on one protocol
                    extra = {"features": list(feature_files)} if feature_files else {}
                    cell = Cell("exp1", method, {**base, "seed": seed,
                                                 "config": config_to_dict(config),
                                                 "schedule": schedule, **extra})
                    cells.append(with_model(cell, out / "models",
                                            f"{method}-{protocol}-{action}-seed{seed}"))
                if "superquadric" in methods:
                    cells.append(Cell("exp1", "superquadric", {
                        **base, "seed": seed, "quick": settings.quick,
                        "sq_table": str(sq_table), "sq_sha": sq_digest}))
            if "published" in methods:
                cells.append(Cell("exp1", "published", {
                    **base, "seed": 0, "released_sha": released_sha,
                    "anchors_sha": digest(anchors.features, *anchors.objects),
                    **({"features": list(feature_files)} if feature_files else {})}))
    return cells


def esf_seconds_per_object() -> float:
    """toolsub's ESF of the 30 test clouds, one thread: the shape networks' feature time."""
    from toolsub.features.esf import esf
    from toolsub.io.ply import read_points

    clouds = [read_points(datasets.cloud_path(n)) for n in datasets.shape_test_objects().objects]
    start = time.perf_counter()
    for cloud in clouds:
        esf(cloud, seed=0)
    return (time.perf_counter() - start) / len(clouds)


def main() -> None:
    settings = Settings.from_env()
    out = settings.results / "exp1"
    data = str(datasets.data_root().resolve())
    watch = Stopwatch()
    sq_table = out / "superquadric_features.csv"
    fits = pd.DataFrame({"name": [], "seconds": []})
    if "superquadric" in chosen_methods():
        with watch("superquadric fits"):
            fits = run_grid(sq_cells(settings, data), shape.work, out / "cells", settings,
                            stage="superquadric fits")
            write_frame(fits.sort_values("name"), sq_table)
    feature_files = []
    if set(robust.METHODS) & set(chosen_methods()):
        with watch("stable ESF and views"):
            cells = view_cells(settings, data, out)
            run_grid(cells, shape.work, out / "cells", settings, stage="stable ESF and views")
            feature_files = [c.params["file"] for c in cells]
    with watch("training and scoring"):
        cells = grid(settings, data, out, sq_table, feature_files)
        frame = run_grid(cells, shape.work, out / "cells", settings, stage="experiment 1")
        write_model_index(cells, out / "models")
    with watch("tables and statistics"):
        is_view = frame["input"].eq("view") if "input" in frame.columns else \
            pd.Series(False, index=frame.index)
        views, frame = frame[is_view], frame[~is_view]
        scores = frame[SCORE_COLUMNS].sort_values(["protocol", "method", "action", "seed",
                                                   "item"])
        write_frame(scores, out / "scores.csv")
        summary = accuracy_summary(scores)
        write_frame(summary, out / "summary.csv")
        if len(views):
            views = views[SCORE_COLUMNS + ["view"]].astype({"view": int}).sort_values(
                ["protocol", "method", "action", "seed", "item", "view"])
            write_frame(views, out / "views_scores.csv")
            write_frame(accuracy_summary(views), out / "views_summary.csv")
        test_objects = set(datasets.shape_test_objects().objects)
        sq_test = fits[fits["name"].isin(test_objects)]["seconds"].mean()
        esf_time = esf_seconds_per_object()
        timing = timing_summary(frame, {"dual": esf_time, "simple": esf_time,
                                        "published": esf_time, "superquadric": sq_test,
                                        **{m: esf_time * robust.STABLE_DRAWS
                                           for m in robust.METHODS}})
        write_frame(timing, out / "timing.csv")
        write_statistics(accuracy_statistics(scores), out)
    configs = {m: config_to_dict(network_config(c, settings)[0]) for m, c in NETWORKS.items()}
    write_json(run_record(settings, configs, watch.seconds,
                          {"experiment": 1, "cells": frame.attrs.get("cells"), "data": data,
                           "protocols": list(shape.PROTOCOLS),
                           "robust": robust.settings_meta(settings.quick),
                           "methods": list(chosen_methods())}), out / "run.json")
    means = summary[summary["action"] == "mean"]
    print(means.to_string(index=False))
    print(f"wrote {out}/ in {sum(watch.seconds.values()):.0f} s")


if __name__ == "__main__":
    main()
