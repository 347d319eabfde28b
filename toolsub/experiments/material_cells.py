"""Experiment 2 (material matching on the 58 unseen readings): the cell functions.

The methods are the registry's experiment-2 entries (:mod:`toolsub.experiments.methods`): a
network per action, a classifier for all actions scored through the action table, or the
authors' released networks.

Protocols. With SMM50 in ``data/smm50/``, ``paper``: train on the paper's recipe, test on the
58 readings. A data set of one's own readings (``material_labels.csv``), ``declared-split``:
train on its train readings, test on its test readings (split by object, as the table says).
Without it (as here), ``pooled-kfold``: the readings that are here (the everyday
objects' foam and plastic scans and the 58 readings) are pooled and split *by object* into K
folds, stratified by material; each of the 58 readings is scored by the model of the fold that
held its object out (objects that share a byte-identical reading count as one object). No
model is ever tested on an object it was trained on, and the 30 real-object readings of
experiment 3 are never trained on.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.experiments import methods
from toolsub.experiments.common import cell_config, release_tensorflow, score_rows
from toolsub.features.spectra import first_derivative
from toolsub.features.steps import Features


#: The protocol of each source of training readings (``MaterialTrainingSet.source``).
PROTOCOLS = {"smm50": "paper", "own": "declared-split", "released-readings": "pooled-kfold"}


def protocol_name() -> str:
    """``declared-split`` for a data set's own readings (``material_labels.csv``), ``paper``
    when SMM50 is present, else ``pooled-kfold``."""
    if datasets.has_own_readings():
        return PROTOCOLS["own"]
    return PROTOCOLS["smm50"] if datasets.smm50() is not None else PROTOCOLS["released-readings"]


def training_pool():
    """The readings training draws from: SMM50's recipe, or the readings here pooled."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", datasets.MaterialDataWarning)
        return datasets.material_training_set()


def reading_groups(readings) -> list[str]:
    """The unit a split must keep whole, per reading: its object, except that objects sharing
    a byte-identical spectrum are one unit. The 58 test readings hold such copies under
    different names (circle_wood, wood_comb and wood_spread_tooth; disc and
    plastic_green_square): splitting them would test on a reading that was trained on.
    Near-copies are not merged: a derivative correlation of 0.998 also joins a foam and a
    plastic object here, so no threshold tells copies from look-alikes."""
    parent = {o: o for o in readings.objects}

    def root(o):
        while parent[o] != o:
            parent[o] = parent[parent[o]]
            o = parent[o]
        return o

    first_with: dict[bytes, str] = {}
    for obj, spectrum in zip(readings.objects, readings.spectra):
        key = np.ascontiguousarray(spectrum).tobytes()
        if key in first_with:
            a, b = root(first_with[key]), root(obj)
            parent[max(a, b)] = min(a, b)
        else:
            first_with[key] = obj
    return [root(o) for o in readings.objects]


def object_folds(objects, materials, k: int, seed: int) -> dict[str, int]:
    """Fold of each object (or group of objects, see :func:`reading_groups`): within each
    material, they are shuffled (seeded) and dealt round-robin, so each fold holds every
    material where there are enough of them."""
    first_material = {}
    for obj, mat in zip(objects, materials):
        first_material.setdefault(obj, mat)
    rng = np.random.default_rng(seed)
    folds, offset = {}, 0
    for material in sorted(set(first_material.values())):
        members = sorted(o for o, m in first_material.items() if m == material)
        for i, obj in enumerate(rng.permutation(members)):
            folds[str(obj)] = (i + offset) % k
        offset += len(members)  # so that small materials do not all start in fold 0
    return folds


def config_for_table(config):
    """``config`` as the data set's action table needs it: a classifier's ``classes`` are the
    table's materials (5 in the paper's table; a data set may bring others)."""
    from dataclasses import replace

    classes = len(datasets.action_table().materials)
    if getattr(config, "classes", 1) > 1 and config.classes != classes:  # 1: a binary scorer
        return replace(config, classes=classes)
    return config


def split(p: dict):
    """``(train, test)`` readings of a cell: the training readings and the test readings
    (``paper``, ``declared-split``), or under ``pooled-kfold`` the pool without the cell's
    fold and the 58 readings that fold holds out."""
    pool = training_pool().readings
    test = datasets.material_test()
    if p["protocol"] != PROTOCOLS["released-readings"]:
        return pool, test   # the paper's recipe, or a data set's declared split
    groups = reading_groups(pool)
    group_of = dict(zip(pool.objects, groups))
    folds = object_folds(groups, pool.materials, p["folds"], p["seed"])
    train = pool.select([i for i, g in enumerate(groups) if folds[g] != p["fold"]])
    held = test.select([i for i, o in enumerate(test.objects)
                        if folds[group_of[o]] == p["fold"]])
    return train, held


def work(cell) -> pd.DataFrame:
    """Run one experiment-2 cell."""
    p = cell.params
    method = methods.get(cell.method)
    with datasets.using_data_root(p["data"]):
        if method.released:
            return _published(cell.method, p)
        train, test = split(p)
        step = material_step(method, train.wavelengths)
        x_train = step(train.spectra, train.wavelengths)
        x_test = step(test.spectra, test.wavelengths)
        table = datasets.action_table()
        start = time.perf_counter()
        if method.all_actions:
            return _classifier(method, p, train, test, x_train, x_test, table, start)
        action = p["action"]
        y_train = table.labels(action, train.materials)
        y_test = table.labels(action, test.materials)
        scorer = method.build("material", cell_config(p), p.get("schedule", "fast"), p["seed"],
                              action=action)
        scorer.fit(x_train, y_train, groups=train.objects)
        fit_seconds = time.perf_counter() - start
        release_tensorflow()
        if p.get("model"):
            Path(p["model"]).parent.mkdir(parents=True, exist_ok=True)
            scorer.save(p["model"], meta={"action": action, "protocol": p["protocol"],
                                          "fold": p.get("fold")})
        start = time.perf_counter()
        scores = scorer.score(x_test)
        per_object = (time.perf_counter() - start) / max(1, len(test))
    return score_rows(p["protocol"], cell.method, p["seed"], action, _items(test), y_test,
                      scores, material=test.materials, fold=p.get("fold", -1),
                      fit_seconds=fit_seconds, score_seconds_per_object=per_object)


def material_step(method, wavelengths):
    """The feature step of a material method on a wavelength grid: its declared step
    (``Method.material_step``), else the first derivative as the paper's networks take it."""
    from toolsub.features.step_meta import step_from_meta
    from toolsub.features.steps import DerivativeStep

    if method.material_step is None:
        return DerivativeStep(np.asarray(wavelengths, dtype=np.float64))
    return step_from_meta({**method.material_step,
                           "wavelengths": [float(w) for w in wavelengths]})


def _items(readings) -> list[str]:
    # The 58 experiment-2 readings are one per object: the object names the items.
    return list(readings.objects)


def _classifier(method, p, train, test, x_train, x_test, table, start) -> pd.DataFrame:
    frames = []
    # One fit for every action: it is built for the table's first, and read for each.
    classifier = method.build("material", cell_config(p), p.get("schedule", "fast"), p["seed"],
                              action=table.actions[0])
    classifier.fit(x_train, None, groups=train.objects, materials=train.materials)
    fit_seconds = time.perf_counter() - start
    release_tensorflow()
    if p.get("model"):
        Path(p["model"]).parent.mkdir(parents=True, exist_ok=True)
        classifier.save(p["model"], meta={"action": classifier.action_,
                                          "protocol": p["protocol"], "fold": p.get("fold")})
    probabilities = classifier.probabilities(x_test)
    predicted = np.array(classifier.materials_)[probabilities.argmax(axis=1)]
    for action in datasets.action_table().actions:
        suits = table.labels(action, classifier.materials_).astype(bool)
        # The classifier's decision is its most probable material; the score, the mass of
        # the suitable materials, ranks candidates (and agrees with the decision at 0.5 when
        # one material dominates).
        scores = probabilities[:, suits].sum(axis=1)
        labels = table.labels(action, test.materials)
        frames.append(score_rows(p["protocol"], method.name, p["seed"], action, _items(test),
                                 labels, scores, material=test.materials,
                                 fold=p.get("fold", -1), fit_seconds=fit_seconds,
                                 score_seconds_per_object=0.0,
                                 predicted_material=predicted,
                                 decision=table.labels(action, predicted)))
    return pd.concat(frames, ignore_index=True)


def _published(name: str, p) -> pd.DataFrame:
    from toolsub import published

    test = datasets.material_test()
    x = Features("spectrum-derivative", first_derivative(test.spectra, test.wavelengths))
    table = datasets.action_table()
    scorer = published.load("material", p["action"])
    start = time.perf_counter()
    scores = scorer.score(x)
    per_object = (time.perf_counter() - start) / len(test)
    labels = table.labels(p["action"], test.materials)
    return score_rows("released", name, 0, p["action"], _items(test), labels, scores,
                      material=test.materials, fold=-1, fit_seconds=0.0,
                      score_seconds_per_object=per_object)
