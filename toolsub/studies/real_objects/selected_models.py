"""``make models``: the model set of the variant selected for real objects, for ``toolsub rank
--models toolsub``.

    python -m toolsub.runs models              # seed: the first of SEEDS (0)
    python -m toolsub.runs models --seed 2 --out my-models/

The variant is the one the real-object study (``make real-objects``) selected on
training-side data (``results/real_objects/variants.csv``,
:mod:`toolsub.studies.real_objects.criterion`): its shape scorers as the study trained them
(clean protocol: no experiment-1 test object in training), its material scorers, and its
fusion with the Platt maps the study fitted. The set is exactly what the study measured at
that seed; its manifest records the variant, the seed and the measured numbers
(``training_data``), so a ranking says what made it. The released networks stay ``--models
published``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from toolsub import datasets, published
from toolsub.errors import MissingDataError, ToolsubError
from toolsub.io.limits import check_seed
from toolsub.experiments import exp3, methods
from toolsub.studies.real_objects import criterion
from toolsub.studies.real_objects import FOLDER
from toolsub.studies.real_objects.run import study_indexes
from toolsub.experiments.settings import Settings
from toolsub.modelset import ModelSet
from toolsub.toolmodel import ModalityModel, ToolModel
from toolsub.results import read_table, run_file


def selected_variant(results: Path) -> pd.Series:
    """The selected row of the study's variants table (``results/real_objects/variants.csv``)."""
    path = run_file(results, FOLDER, "variants.csv")
    if not path.is_file():
        raise MissingDataError(f"{path} is missing: run `make real-objects` first")
    table = pd.read_csv(path)
    chosen = table[table["selected"]]
    if len(chosen) != 1:
        raise MissingDataError(f"{path} marks {len(chosen)} selected variants, not one: run "
                               f"`make real-objects` again")
    return chosen.iloc[0]


def seed_numbers(results: Path, row: pd.Series, seed: int) -> dict:
    """Experiment 3's numbers of this variant at this seed: rank, Hit@1 and Hit@5 under its
    fusion, mean over the extra draws (all draws where there are none)."""
    metrics = read_table(results, FOLDER, "set_metrics.csv")
    part = metrics[(metrics["features"] == row["features"]) &
                   (metrics["method"] == row["source"]) & (metrics["seed"] == seed) &
                   (metrics["condition"] == criterion.FUSION_CONDITIONS[row["fusion"]])]
    if (part["draw"] > 0).any():
        part = part[part["draw"] > 0]
    return {"seed": int(seed), "draws": int(part["draw"].nunique()),
            **{k: float(part[k].mean()) for k in ("hit@1", "hit@5", "rank")}}


def selected_model_set(settings: Settings, seed: int) -> ModelSet:
    """The selected variant's model set at ``seed``, its fusion and provenance set."""
    row = selected_variant(settings.results)
    source = methods.source(row["source"])
    shape_method = methods.get(source.shape)
    if not source.seeded:
        seed = 0
    platt = read_table(settings.results, FOLDER, "platt.csv")
    fusions = {a: criterion.fusion_for(row["fusion"], platt, source.shape,
                                       seed if shape_method.seeded else 0, a) for a in datasets.action_table().actions}
    models = exp3.source_model_set(source, seed, published.model_set(),
                                   study_indexes(settings), fusions)
    if models is None:
        raise MissingDataError(f"the models of {source.name} seed {seed} are not all in "
                               f"{settings.results}: run `make real-objects` with that seed")
    provenance = {"variant": source.name, "label": source.label, "seed": int(seed),
                  "shape_method": source.shape,
                  "fusion": row["fusion"], "features": row["features"],
                  "selected_by": "training-side selection criterion (the mean of the "
                                 "simulated-set shape Hit@1 on views from above of the "
                                 "experiment-1 test objects and on views of the held-out "
                                 "household objects made in code)",
                  "experiment3": seed_numbers(settings.results, row, seed)}
    out = ModelSet(name=f"toolsub: {source.name} seed {seed}")
    for action in models.actions:
        model = models[action]
        shape = ModalityModel(model.shape.scorer, model.shape.step,
                              {**model.shape.training_data, "provenance": provenance})
        out.add(ToolModel(action, shape, model.material, model.fusion))
    return out


def main(settings: Settings | None = None, argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m toolsub.runs models",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=None,
                        help="which seed's models (default: the first of SEEDS)")
    parser.add_argument("--out", type=Path, default=None,
                        help="the folder to write (default: data/toolsub-models)")
    args = parser.parse_args(argv)
    settings = settings or Settings.from_env()
    try:
        seed = settings.seeds[0] if args.seed is None else check_seed(args.seed, "--seed")
    except ValueError as exc:
        raise ToolsubError(str(exc)) from None
    models = selected_model_set(settings, seed)
    folder = models.save(args.out or datasets.toolsub_models_dir())
    print(f"wrote {folder}: {models.name}, actions {', '.join(models.actions)}")
