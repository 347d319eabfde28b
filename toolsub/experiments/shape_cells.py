"""Experiment 1 (shape matching on the 30 unseen test objects): the cell functions.

The methods are entries of :mod:`toolsub.experiments.methods`; a cell trains (or loads) one
method for one protocol, action and seed and scores the test objects. What a method trains and
scores on is its feature specification (``method.features``,
:mod:`toolsub.experiments.shape_features`): the cell asks it for the training and test rows,
and saves it in the fitted model's manifest, so whoever loads the model (experiment 3,
``toolsub rank --models``) scores clouds through the same features. Protocols: ``paper`` (the
released training tables as they are) and ``clean`` (no experiment-1 test object in training
or anchors).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.experiments import methods
from toolsub.experiments.common import cell_config, release_tensorflow, score_rows
from toolsub.features.steps import Features

PROTOCOLS = ("paper", "clean")
#: The ``input`` of the rows scoring each bank's views of the test objects.
VIEW_INPUTS = {"sphere": "view", "above": "view-above"}
#: The manifest key of a fitted shape model's feature specification.
FEATURES_META = "shape_features"


def work(cell) -> pd.DataFrame:
    """Run one experiment-1 cell: one method's fit and its scores of the test objects (the
    feature cells run through their own functions, :mod:`~toolsub.experiments.shape_features`)."""
    p = cell.params
    with datasets.using_data_root(p["data"]):
        method = methods.get(cell.method)
        features = method.features
        train = datasets.shape_train(p["action"], clean=p["protocol"] == "clean")
        test = datasets.shape_test(p["action"])
        start = time.perf_counter()
        X, y, groups, x_test = features.inputs(train, test, p, p["seed"])
        if method.released:
            scorer = published_scorer(p["action"], p["protocol"])
        else:
            scorer = method.build("shape", cell_config(p), p.get("schedule", "fast"), p["seed"],
                                  action=p["action"])
            scorer.fit(X, y, groups=groups)
        fit_seconds = time.perf_counter() - start
        if p.get("model"):
            Path(p["model"]).parent.mkdir(parents=True, exist_ok=True)
            scorer.save(p["model"], meta={"action": p["action"], "protocol": p["protocol"],
                                          "cell": p.get("model_stem"),
                                          FEATURES_META: features.for_params(p).to_meta(),
                                          "quick": bool(p.get("quick", False))})
        release_tensorflow()
        start = time.perf_counter()
        scores = scorer.score(x_test)
        per_object = (time.perf_counter() - start) / len(test)
        frame = score_rows(p["protocol"], cell.method, p["seed"], p["action"], test.objects,
                           test.labels, scores, fit_seconds=fit_seconds,
                           score_seconds_per_object=per_object, input="complete", view=-1)
        views = [view_rows(p, method.name, features, scorer, test, bank)
                 for bank in features.view_banks]
    return pd.concat([frame] + views, ignore_index=True)


def view_rows(p: dict, name: str, features, scorer, test, bank: str) -> pd.DataFrame:
    """Scores of the test objects' simulated views of one bank: how a scorer copes with
    partial clouds of objects it was never trained on."""
    X, owner, views = features.view_features(bank, p, list(test.objects))
    return score_rows(p["protocol"], name, p["seed"], p["action"],
                      np.asarray(test.objects)[owner], np.asarray(test.labels)[owner],
                      scorer.score(X), fit_seconds=np.nan, score_seconds_per_object=np.nan,
                      input=VIEW_INPUTS[bank], view=views)


def published_scorer(action: str, protocol: str):
    """The released network; under the clean protocol its anchor is recomputed without the
    test objects that the released anchor files hold."""
    from toolsub import published

    scorer = published.load("shape", action)
    if protocol == "clean":
        scorer = scorer.with_anchor(Features(
            "esf", datasets.shape_anchor_examples(action, clean=True).features))
    return scorer
