"""Experiment 1 (shape matching on the 30 unseen test objects): the cell functions.

Methods: ``dual`` (retrained dual network), ``simple`` (Simple NN), ``superquadric``
(Abelha et al.'s SQ models with a nearest-neighbour vote), ``published`` (the authors'
released networks), and beyond the paper ``dual+stable``, ``dual+views`` and ``simple+views``
(:mod:`toolsub.experiments.robust`: toolsub's averaged ESF of the clouds, and simulated
views). Protocols: ``paper`` (the released training tables as they are) and
``clean`` (no experiment-1 test object in training or anchors). Every method sees the authors'
ESF rows, as the paper's networks did, except the robust methods, which describe the clouds
themselves; the SQ baseline fits the clouds themselves.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.experiments import robust
from toolsub.experiments.common import release_tensorflow, score_rows
from toolsub.features.steps import Features

PROTOCOLS = ("paper", "clean")
METHODS = ("dual", "simple", "superquadric", "published", *robust.METHODS)
#: Methods that train a network per seed.
NETWORK_METHODS = ("dual", "simple", *robust.METHODS)
#: QUICK=1: the SQ baseline is trained on this many (seeded) training objects per action.
QUICK_SQ_OBJECTS = 24


def work(cell) -> pd.DataFrame:
    """Run one experiment-1 cell (dispatch on its method)."""
    p = cell.params
    with datasets.using_data_root(p["data"]):
        if cell.method == "sq-features":
            return _sq_features(p["names"])
        if cell.method == "esf-views":
            return robust.work_features(cell)
        train = datasets.shape_train(p["action"], clean=p["protocol"] == "clean")
        test = datasets.shape_test(p["action"])
        start = time.perf_counter()
        bank = robust.FeatureBank.read(p["features"]) if p.get("features") else None
        if cell.method in NETWORK_METHODS:
            if cell.method in robust.METHODS:
                X, y, groups = robust.training_data(cell.method, bank, train)
                x_test = robust.test_features(bank, test.objects)
            else:
                X, y, groups = Features("esf", train.features), train.labels, train.objects
                x_test = Features("esf", test.features)
            scorer = _network(robust.base_method(cell.method), p)
            scorer.fit(X, y, groups=groups)
            fit_seconds = time.perf_counter() - start
            Path(p["model"]).parent.mkdir(parents=True, exist_ok=True)
            scorer.save(p["model"], meta={"action": p["action"], "protocol": p["protocol"],
                                          "cell": p.get("model_stem")})
            release_tensorflow()
        elif cell.method == "superquadric":
            scorer, x_test = _superquadric(train, test, p)
            fit_seconds = time.perf_counter() - start
        elif cell.method == "published":
            scorer = published_scorer(p["action"], p["protocol"])
            fit_seconds = 0.0
            x_test = Features("esf", test.features)
        else:
            raise ValueError(f"unknown experiment-1 method {cell.method!r}")
        start = time.perf_counter()
        scores = scorer.score(x_test)
        per_object = (time.perf_counter() - start) / len(test)
        frame = score_rows(p["protocol"], cell.method, p["seed"], p["action"], test.objects,
                           test.labels, scores, fit_seconds=fit_seconds,
                           score_seconds_per_object=per_object, input="complete", view=-1)
        if bank is not None and cell.method != "superquadric":
            frame = pd.concat([frame, _view_rows(p, cell.method, scorer, bank, test)],
                              ignore_index=True)
    return frame


def _view_rows(p: dict, method: str, scorer, bank, test) -> pd.DataFrame:
    """Scores of the test objects' simulated views (toolsub's stable ESF of each view): how
    a scorer copes with partial clouds of objects it was never trained on."""
    X, owner, views = bank.view_rows(list(test.objects))
    return score_rows(p["protocol"], method, p["seed"], p["action"],
                      np.asarray(test.objects)[owner], np.asarray(test.labels)[owner],
                      scorer.score(Features("esf", X)), fit_seconds=np.nan,
                      score_seconds_per_object=np.nan, input="view", view=views)


def _network(method: str, p: dict):
    from toolsub.models import DualScorer, SimpleScorer
    from toolsub.models.config import config_from_dict

    cls = DualScorer if method == "dual" else SimpleScorer
    return cls(config_from_dict(p["config"]), schedule=p["schedule"], random_state=p["seed"])


def published_scorer(action: str, protocol: str):
    """The released network; under the clean protocol its anchor is recomputed without the
    test objects that the released anchor files hold."""
    from toolsub import published

    scorer = published.load("shape", action)
    if protocol == "clean":
        scorer = scorer.with_anchor(Features(
            "esf", datasets.shape_anchor_examples(action, clean=True).features))
    return scorer


def _superquadric(train, test, p: dict):
    from toolsub.models import SuperquadricScorer

    table = pd.read_csv(p["sq_table"]).set_index("name")
    columns = [c for c in table.columns if c.startswith("f")]
    keep = sq_training_rows(train.objects, p["seed"], p.get("quick", False))
    objects, labels = [train.objects[i] for i in keep], np.asarray(train.labels)[keep]
    X = table.loc[objects, columns].to_numpy(float)
    scorer = SuperquadricScorer().fit(Features("superquadric", X), labels)
    return scorer, Features("superquadric", table.loc[list(test.objects), columns].to_numpy(float))


def sq_training_rows(objects, seed: int, quick: bool) -> np.ndarray:
    """Rows of a training table the SQ baseline trains on: all, or a seeded few with QUICK."""
    if not quick:
        return np.arange(len(objects))
    count = min(QUICK_SQ_OBJECTS, len(objects))
    return np.sort(np.random.default_rng(seed).choice(len(objects), count, replace=False))


def _sq_features(names: list[str]) -> pd.DataFrame:
    """Two-part SQ models of the named clouds (seed 0), with the seconds each fit took."""
    from toolsub.features.superquadrics import fit_tool
    from toolsub.io.ply import read_points

    rows = []
    for name in names:
        points = read_points(datasets.cloud_path(name))
        start = time.perf_counter()
        tool = fit_tool(points, seed=0)
        rows.append({"name": name, "seconds": time.perf_counter() - start,
                     "residual": tool.residual,
                     **{f"f{i}": v for i, v in enumerate(tool.features)}})
    return pd.DataFrame(rows)
