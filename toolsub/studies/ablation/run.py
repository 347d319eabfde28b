"""The training-fidelity ablation of experiment 1 (``make ablation``), a study beyond the paper.

    python -m toolsub.runs ablation                       # 10 seeds, every variant
    SEEDS=20 VARIANTS=pairing=same-label,redraw python -m toolsub.runs ablation
    QUICK=1 python -m toolsub.runs ablation               # code paths only

Each variant changes one factor of the baseline dual shape network (see
:mod:`toolsub.studies.ablation.variants`); every variant trains ``SEEDS`` seeds (default 10) per
action. The paper's schedule runs only when named (``VARIANTS=schedule=paper``): its 4000
epochs cost 4-5 minutes per fit here. Writes ``results/ablation/``: ``scores.csv``
(``method`` = variant), ``variants.csv`` (mean, SD, min, max over seeds of the six-action
accuracy, difference from the baseline and its paired p, per-action means, gap to the released
networks), ``best_of_n.csv`` (the expected accuracy when each action keeps its best of N seeds on
the test set, for the baseline and the most accurate variant), ``summary.csv``,
``material_variants.csv`` and ``material_scores.csv`` (the material study: the dual material
network on experiment 2's protocol, ``MATERIAL_SEEDS`` seeds (default: the run's) x ``FOLDS``
folds) and ``run.json``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from toolsub import datasets, published
from toolsub.errors import ToolsubError
from toolsub.experiments import shape_cells
from toolsub.studies.ablation import FOLDER
from toolsub.studies.ablation import variants as ablation
from toolsub.experiments.common import SCORE_COLUMNS
from toolsub.experiments.fingerprint import ExperimentCode
from toolsub.experiments.record import run_record, write_run
from toolsub.experiments.runner import run_grid
from toolsub.io.files import staged_files
from toolsub.io.writers import write_frame
from toolsub.progress import Stopwatch
from toolsub.experiments.settings import Settings
from toolsub.experiments.summary import accuracy_summary
from toolsub.features.spectra import first_derivative
from toolsub.features.steps import Features
from toolsub.metrics import grade
from toolsub.results import RUN_RECORD, SUMMARY, run_folder

#: The code of the cells and the driver; bump ``version`` when a result's meaning changes
#: without its code changing.
CODE = ExperimentCode(cells_module="toolsub.studies.ablation.variants", driver_module=__name__,
                      version=2)
#: Seeds per variant unless SEEDS says otherwise.
DEFAULT_SEEDS = 10
BEST_OF = (1, 2, 3, 5, 10)


def chosen_variants(names, variants, optional=ablation.OPTIONAL_VARIANTS) -> tuple:
    """The variants ``names`` (VARIANTS) picks from one study (default: all of it). A name
    that this study lacks (the material study has fewer variants) is skipped here; when only
    the other study's variants are named, this study runs its baseline alone."""
    known = {v.name for v in (*ablation.SHAPE_VARIANTS, *ablation.MATERIAL_VARIANTS,
                              *ablation.OPTIONAL_VARIANTS)}
    unknown = sorted(set(names) - known)
    if unknown:
        raise ToolsubError(f"VARIANTS: unknown {unknown}; the variants are "
                           f"{', '.join(sorted(known))}")
    here = [n for n in names if n in {v.name for v in (*variants, *optional)}]
    if names and not here:
        return (ablation.BASELINE,)
    return ablation.select(variants, here, optional)


def released_material_accuracy() -> float:
    """The released material networks' mean accuracy on the 58 readings (numpy only)."""
    test = datasets.material_test()
    x = Features("spectrum-derivative", first_derivative(test.spectra, test.wavelengths))
    table = datasets.action_table()
    return float(np.mean([(grade(published.load("material", a).score(x)) ==
                           table.labels(a, test.materials).astype(bool)).mean()
                          for a in datasets.action_table().actions]))


def released_accuracy() -> float:
    """The released shape networks' mean accuracy on the released tables (numpy only)."""
    accuracies = []
    for action in datasets.action_table().actions:
        test = datasets.shape_test(action)
        scores = shape_cells.published_scorer(action, "paper").score(Features("esf", test.features))
        accuracies.append(float((grade(scores) == test.labels.astype(bool)).mean()))
    return float(np.mean(accuracies))


def main(settings: Settings | None = None) -> None:
    settings = (settings or Settings.from_env()).with_default_seeds(DEFAULT_SEEDS)
    driver_code = CODE.driver()  # the code as it was when the run began
    out = run_folder(settings.results, FOLDER)
    data = str(datasets.data_root().resolve())
    code = CODE.cells()
    watch = Stopwatch()
    variants = chosen_variants(settings.variants, ablation.SHAPE_VARIANTS)
    with watch("shape networks"):
        cells = ablation.training_cells(variants, settings.seeds, data, settings.quick, code)
        frame = run_grid(cells, ablation.work, out / "cells", settings,
                         stage="experiment 1 ablation")
    material_seeds, folds = settings.material_plan(len(settings.seeds))
    material_variants = chosen_variants(settings.variants, ablation.MATERIAL_VARIANTS,
                                        optional=())
    with watch("material networks"):
        material_frame = run_grid(
            ablation.material_cells(material_variants, material_seeds, data, folds,
                                    settings.quick, code),
            ablation.material_work, out / "cells", settings, stage="material ablation")
    # The tables and the record are moved in whole at the end (the cells' cache stays inside).
    with staged_files(out, last=(RUN_RECORD,)) as staged:
        with watch("tables"):
            released, released_material = released_accuracy(), released_material_accuracy()
            table, best, material_table = write_tables(frame, material_frame, variants,
                                                       material_variants, released,
                                                       released_material, staged)
        write_run(run_record(settings, {}, watch.seconds, {
            "experiment": "ablation", "cells": frame.attrs.get("cells"), "data": data,
            "variants": [v.name for v in variants], "released_accuracy": released,
            "material_variants": [v.name for v in material_variants],
            "material_released_accuracy": released_material,
            "material_seeds": list(material_seeds), "folds": folds,
            "material_cells": material_frame.attrs.get("cells"), "cell_code": code},
            code=driver_code), staged / RUN_RECORD, previous=out / RUN_RECORD)
    shown = ["variant", "seeds", "accuracy", "sd", "difference", "p_paired"]
    print(table[shown].to_string(index=False))
    print(best.to_string(index=False))
    print(material_table[shown].to_string(index=False))
    print(f"wrote {out}/ in {sum(watch.seconds.values()):.0f} s")


def write_tables(frame, material_frame, variants, material_variants, released: float,
                 released_material: float, out):
    """The ablation's results files; returns ``(variants, best of N, material variants)``."""
    scores = frame[SCORE_COLUMNS + ["fit_seconds", "epochs"]].sort_values(
        ["method", "action", "seed", "item"])
    write_frame(scores, out / "scores.csv")
    table = ablation.variant_table(scores, variants, released)
    write_frame(table, out / "variants.csv")
    # Selection on the test set, for the baseline and for the most accurate variant.
    top = table.loc[table["accuracy"].idxmax(), "variant"]
    best = pd.concat([ablation.best_of_n(scores, name, BEST_OF)
                      for name in dict.fromkeys([ablation.BASELINE.name, top])],
                     ignore_index=True)
    write_frame(best, out / "best_of_n.csv")
    write_frame(accuracy_summary(scores), out / SUMMARY)
    material_scores = material_frame[SCORE_COLUMNS + ["fold", "material", "fit_seconds",
                                                      "epochs"]].sort_values(
        ["method", "action", "seed", "item"])
    write_frame(material_scores, out / "material_scores.csv")
    material_table = ablation.variant_table(material_scores, material_variants,
                                            released_material)
    write_frame(material_table, out / "material_variants.csv")
    return table, best, material_table
