"""The training-fidelity ablation of experiment 1 (``make exp1-ablation``).

    python -m experiments.exp1_ablation                      # 10 seeds, every variant
    SEEDS=20 VARIANTS=pairing=same-label,redraw python -m experiments.exp1_ablation
    QUICK=1 python -m experiments.exp1_ablation              # a few epochs: code paths only

Each variant changes one factor of the baseline dual shape network (see
:mod:`toolsub.experiments.ablation`); every variant trains ``SEEDS`` seeds (default 10) per
action. The paper's schedule runs only when named (``VARIANTS=schedule=paper``): its 4000
epochs cost 4-5 minutes per fit here. Writes ``results/exp1_ablation/``: ``scores.csv``
(``method`` = variant), ``variants.csv`` (mean, SD, min, max over seeds of the six-action
accuracy, difference from the baseline and its paired p, per-action means, gap to the released
networks), ``best_of_n.csv`` (the expected accuracy when each action keeps its best of N seeds on
the test set, for the baseline and the most accurate variant), ``summary.csv`` (per variant and action), ``material_variants.csv`` and
``material_scores.csv`` (the material study: the dual material network on experiment 2's
protocol, ``MATERIAL_SEEDS`` seeds (default: the run's) x ``FOLDS`` folds (default 3)) and
``run.json``. Cells are cached in
``results/exp1_ablation/cells/``.
"""

from __future__ import annotations

import os

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.errors import ToolsubError
from toolsub.experiments import ablation
from toolsub.experiments.common import SCORE_COLUMNS
from toolsub.experiments.runner import (Settings, Stopwatch, run_grid, run_record, write_frame,
                                        write_json)
from toolsub.experiments.summary import accuracy_summary

#: Seeds per variant unless SEEDS says otherwise (the issue's "at least 10").
DEFAULT_SEEDS = 10
BEST_OF = (1, 2, 3, 5, 10)


def chosen_variants(variants, optional=ablation.OPTIONAL_VARIANTS) -> tuple:
    """The variants VARIANTS names (comma-separated; default: all). A name that one study
    lacks (the material study has fewer variants) is skipped there."""
    names = [n.strip() for n in os.environ.get("VARIANTS", "").split(",") if n.strip()]
    known = {v.name for v in (*ablation.SHAPE_VARIANTS, *ablation.MATERIAL_VARIANTS,
                              *ablation.OPTIONAL_VARIANTS)}
    unknown = sorted(set(names) - known)
    if unknown:
        raise ToolsubError(f"VARIANTS: unknown {unknown}; the variants are "
                           f"{', '.join(sorted(known))}")
    here = [n for n in names if n in {v.name for v in (*variants, *optional)}]
    if names and not here:  # only the other study's variants were named: its baseline alone
        return (ablation.BASELINE,)
    return ablation.select(variants, here, optional)


def material_settings(settings: Settings) -> tuple[tuple[int, ...], int]:
    """Seeds (``MATERIAL_SEEDS``, default: the run's) and folds (``FOLDS``, default 3; 2
    with QUICK) of the material study."""
    try:
        count = int(os.environ.get("MATERIAL_SEEDS", len(settings.seeds)))
        folds = int(os.environ.get("FOLDS", "2" if settings.quick else "3"))
    except ValueError:
        raise ToolsubError("MATERIAL_SEEDS and FOLDS must be whole numbers") from None
    if folds < 2 or count < 1:
        raise ToolsubError("FOLDS must be at least 2 and MATERIAL_SEEDS at least 1")
    return tuple(range(count)), folds


def released_material_accuracy() -> float:
    """The released material networks' mean accuracy on the 58 readings (numpy only)."""
    from toolsub.actions import default_table
    from toolsub import published
    from toolsub.features.spectra import first_derivative

    test = datasets.material_test()
    x = ablation.Features("spectrum-derivative", first_derivative(test.spectra,
                                                                  test.wavelengths))
    table = default_table()
    accuracies = []
    for action in ablation.ACTIONS:
        labels = np.isin(test.materials, list(table.suits[action]))
        predicted = published.load("material", action).score(x) >= 0.5
        accuracies.append(float((predicted == labels).mean()))
    return float(np.mean(accuracies))


def released_accuracy() -> float:
    """The released shape networks' mean accuracy on the released tables (numpy only)."""
    from toolsub.experiments import shape

    scores = []
    for action in ablation.ACTIONS:
        test = datasets.shape_test(action)
        scorer = shape.published_scorer(action, "paper")
        predicted = scorer.score(ablation.Features("esf", test.features)) >= 0.5
        scores.append(float((predicted == test.labels.astype(bool)).mean()))
    return sum(scores) / len(scores)


def main() -> None:
    environ = dict(os.environ)
    quick = environ.get("QUICK", "") not in ("", "0")
    if not environ.get("SEEDS") and not quick:
        environ["SEEDS"] = str(DEFAULT_SEEDS)
    settings = Settings.from_env(environ)
    out = settings.results / "exp1_ablation"
    data = str(datasets.data_root().resolve())
    watch = Stopwatch()
    variants = chosen_variants(ablation.SHAPE_VARIANTS)
    with watch("shape networks"):
        cells = ablation.training_cells(variants, settings.seeds, data, settings.quick)
        frame = run_grid(cells, ablation.work, out / "cells", settings,
                         stage="experiment 1 ablation")
    material_seeds, folds = material_settings(settings)
    material_variants = chosen_variants(ablation.MATERIAL_VARIANTS, optional=())
    with watch("material networks"):
        material_frame = run_grid(
            ablation.material_cells(material_variants, material_seeds, data, folds,
                                    settings.quick),
            ablation.material_work, out / "cells", settings, stage="material ablation")
    with watch("tables"):
        scores = frame[SCORE_COLUMNS + ["fit_seconds", "epochs"]].sort_values(
            ["method", "action", "seed", "item"])
        write_frame(scores, out / "scores.csv")
        released = released_accuracy()
        table = ablation.variant_table(scores, variants, released)
        write_frame(table, out / "variants.csv")
        # Selection on the test set, for the baseline and for the most accurate variant.
        top = table.loc[table["accuracy"].idxmax(), "variant"]
        best = pd.concat([ablation.best_of_n(scores, name, BEST_OF)
                          for name in dict.fromkeys([ablation.BASELINE.name, top])],
                         ignore_index=True)
        write_frame(best, out / "best_of_n.csv")
        write_frame(accuracy_summary(scores), out / "summary.csv")
        material_scores = material_frame[SCORE_COLUMNS + ["fold", "material", "fit_seconds",
                                                          "epochs"]].sort_values(
            ["method", "action", "seed", "item"])
        write_frame(material_scores, out / "material_scores.csv")
        released_material = released_material_accuracy()
        material_table = ablation.variant_table(material_scores, material_variants,
                                                released_material)
        write_frame(material_table, out / "material_variants.csv")
    write_json(run_record(settings, {}, watch.seconds, {
        "experiment": "exp1-ablation", "cells": frame.attrs.get("cells"), "data": data,
        "variants": [v.name for v in variants], "released_accuracy": released,
        "material_variants": [v.name for v in material_variants],
        "material_released_accuracy": released_material, "material_seeds": list(material_seeds),
        "folds": folds, "material_cells": material_frame.attrs.get("cells")}),
        out / "run.json")
    print(table[["variant", "seeds", "accuracy", "sd", "difference", "p_paired"]]
          .to_string(index=False))
    print(best.to_string(index=False))
    print(material_table[["variant", "seeds", "accuracy", "sd", "difference", "p_paired"]]
          .to_string(index=False))
    print(f"wrote {out}/ in {sum(watch.seconds.values()):.0f} s")


if __name__ == "__main__":
    main()
