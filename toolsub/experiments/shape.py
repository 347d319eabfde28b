"""Experiment 1 (shape matching on the 30 unseen test objects): the cell functions.

The methods are entries of :mod:`toolsub.experiments.methods`; a cell trains (or loads) one
method for one protocol, action and seed and scores the test objects. What a method trains and
scores on is its ``shape_input``: the authors' ESF rows (as the paper's networks did), toolsub's
stable ESF of the clouds (:mod:`toolsub.experiments.robust`), the same with simulated views,
or superquadric parameters fitted to the clouds. Protocols: ``paper`` (the released training
tables as they are) and ``clean`` (no experiment-1 test object in training or anchors).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.experiments import methods, robust
from toolsub.experiments.common import release_tensorflow, score_rows
from toolsub.features.steps import Features

PROTOCOLS = ("paper", "clean")
#: QUICK=1: the SQ baseline is trained on this many (seeded) training objects per action.
QUICK_SQ_OBJECTS = 12


def work(cell) -> pd.DataFrame:
    """Run one experiment-1 cell: a feature batch, or one method's fit and scores."""
    p = cell.params
    with datasets.using_data_root(p["data"]):
        if cell.method in FEATURE_CELLS:
            return FEATURE_CELLS[cell.method](cell)
        method = methods.get(cell.method)
        train = datasets.shape_train(p["action"], clean=p["protocol"] == "clean")
        test = datasets.shape_test(p["action"])
        start = time.perf_counter()
        banks = {name: robust.FeatureBank.read(p[key]) for name, key in BANK_PARAMS.items()
                 if p.get(key)}
        X, y, groups, x_test = INPUTS[method.shape_input](train, test, method, banks, p)
        if method.released:
            scorer = published_scorer(p["action"], p["protocol"])
        else:
            scorer = method.build("shape", _config(p), p.get("schedule", "fast"), p["seed"])
            scorer.fit(X, y, groups=groups)
        fit_seconds = time.perf_counter() - start
        if p.get("model"):
            Path(p["model"]).parent.mkdir(parents=True, exist_ok=True)
            scorer.save(p["model"], meta={"action": p["action"], "protocol": p["protocol"],
                                          "cell": p.get("model_stem")})
        release_tensorflow()
        start = time.perf_counter()
        scores = scorer.score(x_test)
        per_object = (time.perf_counter() - start) / len(test)
        frame = score_rows(p["protocol"], cell.method, p["seed"], p["action"], test.objects,
                           test.labels, scores, fit_seconds=fit_seconds,
                           score_seconds_per_object=per_object, input="complete", view=-1)
        if method.shape_input != "superquadric":
            frame = pd.concat([frame] + [_view_rows(p, method, scorer, banks, test, kind)
                                         for kind in VIEW_INPUTS if kind in banks],
                              ignore_index=True)
    return frame


def _config(p: dict):
    from toolsub.models.config import config_from_dict

    return config_from_dict(p["config"]) if "config" in p else None


def _authors_esf(train, test, method, banks, p):
    return (Features("esf", train.features), train.labels, train.objects,
            Features("esf", test.features))


def _bank_inputs(train, test, method, banks, p):
    bank, kind = robust.method_bank(method, banks, p.get("quick", False))
    X, y, groups = robust.training_data(bank, train, method.uses_views, kind)
    return X, y, groups, robust.test_features(bank, test.objects, kind)


def _superquadric_inputs(train, test, method, banks, p):
    table = pd.read_csv(p["sq_table"]).set_index("name")
    columns = [c for c in table.columns if c.startswith("f")]
    keep = sq_training_rows(train.objects, p["seed"], p.get("quick", False))
    objects, labels = [train.objects[i] for i in keep], np.asarray(train.labels)[keep]
    return (Features("superquadric", table.loc[objects, columns].to_numpy(float)), labels,
            np.asarray(objects),
            Features("superquadric", table.loc[list(test.objects), columns].to_numpy(float)))


#: How each ``shape_input`` of the registry becomes ``(X, y, groups, x_test)``.
INPUTS = {"authors-esf": _authors_esf, "stable-esf": _bank_inputs,
          "stable-esf+views": _bank_inputs, "stable-esf+above": _bank_inputs,
          "descriptors+above": _bank_inputs, "superquadric": _superquadric_inputs}
#: The cell parameter holding each bank's files.
BANK_PARAMS = {"sphere": "features", "above": "above_features"}
#: The ``input`` of the rows scoring each bank's views of the test objects.
VIEW_INPUTS = {"sphere": "view", "above": "view-above"}


def _view_rows(p: dict, method, scorer, banks: dict, test, bank_name: str) -> pd.DataFrame:
    """Scores of the test objects' simulated views of one bank (the method's features of
    each view): how a scorer copes with partial clouds of objects it was never trained on.
    A method trained on ESF rows scores the ESF columns of either bank; a method trained on
    the above bank scores only that bank."""
    if method.views == "above" and bank_name != "above":
        return pd.DataFrame()  # its features are the above bank's
    bank, kind = robust.scoring_bank(method, banks, bank_name, p.get("quick", False))
    X, owner, views = bank.view_rows(list(test.objects))
    return score_rows(p["protocol"], method.name, p["seed"], p["action"],
                      np.asarray(test.objects)[owner], np.asarray(test.labels)[owner],
                      scorer.score(Features(kind, X)), fit_seconds=np.nan,
                      score_seconds_per_object=np.nan, input=VIEW_INPUTS[bank_name],
                      view=views)


def published_scorer(action: str, protocol: str):
    """The released network; under the clean protocol its anchor is recomputed without the
    test objects that the released anchor files hold."""
    from toolsub import published

    scorer = published.load("shape", action)
    if protocol == "clean":
        scorer = scorer.with_anchor(Features(
            "esf", datasets.shape_anchor_examples(action, clean=True).features))
    return scorer


def sq_training_rows(objects, seed: int, quick: bool) -> np.ndarray:
    """Rows of a training table the SQ baseline trains on: all, or a seeded few with QUICK."""
    if not quick:
        return np.arange(len(objects))
    count = min(QUICK_SQ_OBJECTS, len(objects))
    return np.sort(np.random.default_rng(seed).choice(len(objects), count, replace=False))


def _sq_features(cell) -> pd.DataFrame:
    """Two-part SQ models of the named clouds (seed 0), with the seconds each fit took."""
    from toolsub.features.superquadrics import fit_tool
    from toolsub.io.ply import read_points

    rows = []
    for name in cell.params["names"]:
        points = read_points(datasets.cloud_path(name))
        start = time.perf_counter()
        tool = fit_tool(points, seed=0)
        rows.append({"name": name, "seconds": time.perf_counter() - start,
                     "residual": tool.residual,
                     **{f"f{i}": v for i, v in enumerate(tool.features)}})
    return pd.DataFrame(rows)


#: Cells that compute features for the methods' cells (run before them).
FEATURE_CELLS = {"sq-features": _sq_features, "esf-views": robust.work_features,
                 "above-views": robust.work_features}
