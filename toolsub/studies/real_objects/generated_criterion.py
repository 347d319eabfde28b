"""The criterion on objects made in code: every study shape method's scores of the views of the
household objects that no method trains on, from the models the study saved.

Every :data:`~toolsub.studies.real_objects.generated.HELD_OUT_EVERY`-th object of each family
(by its index in the family, so more objects change no object's side) is held out: the
methods on the generated objects train on the others, and every study method scores the
held-out objects' views as it scores a cloud (its own features of each view: the above bank's
descriptor blocks, the ESF of the stable step, or the generated rows), labelled by the
household study's tests of function. The rows join the study's ``shape/views_scores.csv`` with
``input`` = :data:`INPUT`; :func:`toolsub.studies.real_objects.criterion.criterion` makes the
same sets of them as of the test objects' views. Nothing here reads a real object.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.experiments import methods
from toolsub.experiments.common import release_tensorflow, score_rows
from toolsub.experiments.runner import Cell, read_model_index, run_grid
from toolsub.experiments.shape_features import FeaturePlan
from toolsub.features.steps import Features
from toolsub.io.files import sha256_file
from toolsub.results import MODELS
from toolsub.shape_methods import DESCRIPTOR_PARTS, descriptor_step
from toolsub.studies.household.labels import ACTIONS
from toolsub.studies.real_objects.banks import BankFeatures, FeatureBank, save_arrays
from toolsub.studies.real_objects.generated import GeneratedViews, held_out_views

#: The ``input`` of the held-out generated views' rows in ``views_scores.csv``.
INPUT = "view-generated"
#: Held-out views a descriptor cell describes.
CHUNK = 64


def descriptor_cells(plan: FeaturePlan, generated: list[str], code: str) -> list[Cell]:
    """Cells that compute the above bank's descriptor blocks of every held-out view (run by
    this module's ``code``)."""
    step = descriptor_step(DESCRIPTOR_PARTS, plan.quick)
    names = held_out_views(generated)[0]
    cells = []
    for i in range(0, len(names), CHUNK):
        params = {"generated": generated, "start": i, "stop": min(i + CHUNK, len(names)),
                  "step": step.to_meta(), "chunk": i // CHUNK,
                  "generated_sha": [sha256_file(f) for f in generated]}
        key = Cell(plan.experiment, "generated-descriptors", params, code=code).key
        path = plan.out / "features" / f"generated-descriptors-{key}.npz"
        cells.append(Cell(plan.experiment, "generated-descriptors",
                          {**params, "file": str(path), "outputs": [str(path)]}, code=code))
    return cells


def work_descriptors(cell: Cell) -> pd.DataFrame:
    from toolsub.features.step_meta import step_from_meta

    p = cell.params
    names, view, _, clouds = held_out_views(p["generated"])
    step = step_from_meta(p["step"])
    part = slice(p["start"], p["stop"])
    rows = [step.row(c, str(n)) for c, n in zip(clouds[part], names[part])]
    save_arrays(p["file"], names=names[part], views=view[part], features=np.array(rows))
    return pd.DataFrame({"name": names[part], "view": view[part]})


def view_features(features, params: dict, descriptors: list[str]) -> Features:
    """A method's features of every held-out view, in :func:`held_out_views`' order."""
    if isinstance(features, GeneratedViews):
        return features.held_out_features(params)
    bank = FeatureBank.read(descriptors)
    if isinstance(features, BankFeatures) and features.bank == "above":
        return Features(descriptor_step(features.parts, params.get("quick", False)).kind,
                        bank.columns(features.parts).features)
    return Features("esf", bank.columns(("esf",)).features)    # a method on ESF rows


def cells(settings, plan_params: dict, index: dict[str, Path], code: str) -> list[Cell]:
    """One cell per study shape method and seed whose models the study saved."""
    out = []
    for method in methods.for_experiment("exp1", settings.methods, study="real-objects"):
        for seed in method.seeds(settings.seeds):
            models = {a: str(index[f"{method.name}-clean-{a}-seed{seed}"]) for a in ACTIONS
                      if f"{method.name}-clean-{a}-seed{seed}" in index}
            if not models:
                continue
            out.append(Cell("real-objects", "generated-criterion", {
                **plan_params, "method": method.name, "seed": seed, "models": models,
                "models_sha": {a: sha256_file(m) for a, m in models.items()}}, code=code))
    return out


def work(cell: Cell) -> pd.DataFrame:
    """One method and seed: each action's saved model scores every held-out view."""
    from toolsub.models import load_scorer

    p = cell.params
    method = methods.get(p["method"])
    names, view, labels, _ = held_out_views(p["generated"])
    features = view_features(method.features, p, p["descriptors"])
    frames = []
    with datasets.using_data_root(p["data"]):
        for action, path in p["models"].items():
            scorer = load_scorer(path)
            frames.append(score_rows("clean", method.name, p["seed"], action, names,
                                     labels[:, ACTIONS.index(action)], scorer.score(features),
                                     fit_seconds=np.nan, score_seconds_per_object=np.nan,
                                     input=INPUT, view=view))
            release_tensorflow()
    return pd.concat(frames, ignore_index=True)


def run(settings, out: Path, feature_code: str, code: str, tally: dict | None = None
        ) -> tuple[pd.DataFrame, dict]:
    """``(rows, run.json fields)``: every saved study model's scores of the held-out views
    (``out``: the study's shape folder, where its models and feature cells are;
    ``feature_code``: the code of the study's feature cells, whose generated objects these
    are; ``code``: this module's)."""
    data = str(datasets.data_root().resolve())
    plan = FeaturePlan(settings, data, out, feature_code, experiment="real-objects",
                       tally={} if tally is None else tally)
    generated = GeneratedViews().prepare(plan)
    stage = "features: held-out generated views"
    grid = descriptor_cells(plan, generated["generated"], code)
    plan.count(stage, run_grid(grid, work_descriptors, plan.cache(), settings, stage=stage))
    params = {**generated, "data": data, "descriptors": [c.params["file"] for c in grid]}
    index = read_model_index(out / MODELS)
    frame = run_grid(cells(settings, params, index, code), work, out / "cells", settings,
                     stage="real objects: held-out generated objects")
    return frame, {"cells": frame.attrs.get("cells"), "held_out_views": int(len(
        held_out_views(generated["generated"])[0]))}

