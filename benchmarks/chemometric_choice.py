"""The chemometric material classifier's chain and C, chosen on training readings only, then
measured once on held-out readings (``.venv/bin/python benchmarks/chemometric_choice.py``).

1. The choice. Experiment 2's training pool (:func:`toolsub.experiments.material_cells.training_pool`)
   without the 58 experiment-2 test readings and the 30 real objects' readings (by object name
   and by byte-identical spectrum; without SMM50 the pool holds the 58, so they are taken out
   here). :func:`~toolsub.models.chemometric.choose_chemometric` cross-validates the declared
   grid (``CHOICE_CHAINS`` x ``CHOICE_CS``) on it, 5 folds grouped by object
   (:func:`~toolsub.experiments.material_cells.reading_groups`), and the chosen chain and C are
   printed before anything held out is read.
2. The held-out measures of that one classifier, which change nothing above: (a) trained on
   the training side, on the 58 test readings; (a') experiment 2's own pooled-kfold protocol
   (the 58 are in the pool, each scored by the fold model that held its object out;
   :func:`toolsub.experiments.material_cells.split`), seeds 0 and 1; (b) on the 30 real objects,
   trained on the training side and on the whole pool (the 58 are not real objects, and
   experiment 3's material models train on them).

Without ``--held-out`` it stops after the choice (run that first and write the choice down).
Prints tables only; it writes no file.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from readme_block import Report
from toolsub import datasets
from toolsub.experiments import material_cells as material
from toolsub.features.chemometrics import ChemometricStep
from toolsub.models.chemometric import (CHOICE_CHAINS, CHOICE_CS, ChemometricScorer,
                                        accuracies, choose_chemometric)

FOLDS = 5
SEED = 0
EXP2_SEEDS = (0, 1)


def spectrum_keys(spectra) -> set[bytes]:
    return {np.ascontiguousarray(s, dtype=np.float64).tobytes() for s in spectra}


def training_side():
    """The pool's readings that are neither one of the 58 test readings nor a real object's."""
    pool = material.training_pool().readings
    test, real = datasets.material_test(), datasets.real_objects()
    held_names = set(test.objects) | set(real.names)
    held_spectra = spectrum_keys(test.spectra) | spectrum_keys(real.spectra)
    keep = [i for i, (obj, s) in enumerate(zip(pool.objects, pool.spectra))
            if obj not in held_names and np.ascontiguousarray(s).tobytes() not in held_spectra]
    train = pool.select(keep)
    assert not spectrum_keys(train.spectra) & held_spectra
    return pool, train


def fit_chosen(best, readings) -> tuple[ChemometricStep, ChemometricScorer]:
    step = ChemometricStep(readings.wavelengths, chain=best["chain_entries"])
    clf = ChemometricScorer("cut", C=best["C"], random_state=SEED)
    clf.fit(step(readings.spectra, readings.wavelengths), materials=readings.materials)
    return step, clf


def measured(step, clf, spectra, wavelengths, materials) -> dict:
    return accuracies(clf.predict_material(step(spectra, wavelengths)), materials)


def exp2_protocol(best) -> dict:
    """Experiment 2's pooled-kfold measure of the chosen classifier, over ``EXP2_SEEDS``."""
    per_seed = []
    for seed in EXP2_SEEDS:
        predicted, truth = [], []
        for fold in range(FOLDS):
            train, held = material.split({"protocol": "pooled-kfold", "folds": FOLDS,
                                          "seed": seed, "fold": fold})
            step, clf = fit_chosen(best, train)
            predicted += clf.predict_material(step(held.spectra, held.wavelengths))
            truth += list(held.materials)
        per_seed.append(accuracies(predicted, truth))
    return {k: float(np.mean([r[k] for r in per_seed])) for k in per_seed[0]}


def markdown(frame) -> str:
    """A DataFrame as a Markdown table, numbers to three places (no tabulate needed)."""
    cells = [[f"{v:.3f}" if isinstance(v, float) else str(v) for v in row]
             for row in frame.itertuples(index=False)]
    header = [str(c).removeprefix("suitability_") if str(c) != "suitability_accuracy"
              else "mean suitability" for c in frame.columns]
    return "\n".join(["| " + " | ".join(header) + " |",
                      "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in cells])


def line(name: str, r: dict) -> str:
    return (f"| {name} | {r['material_accuracy']:.3f} | {r['suitability_accuracy']:.3f} | " +
            " | ".join(f"{r[k]:.3f}" for k in r if k.startswith("suitability_") and
                       k != "suitability_accuracy") + " |")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--held-out", action="store_true",
                        help="after the choice, measure the chosen classifier on held-out data")
    args = parser.parse_args(argv)
    pool, train = training_side()
    groups = material.reading_groups(train)
    counts = {str(m): int(n) for m, n in zip(*np.unique(train.materials, return_counts=True))}
    report = Report("chemometric-choice")
    report.line(f"Training side: {len(train.objects)} readings of {len(set(groups))} objects "
                f"{counts} (pool {len(pool.objects)}).\n")
    start = time.perf_counter()
    best, table = choose_chemometric(train, train.materials, groups, CHOICE_CHAINS, CHOICE_CS,
                                     folds=FOLDS, seed=SEED)
    seconds = time.perf_counter() - start
    report.line(markdown(table.drop(columns=["seconds"])))
    report.line(f"\nChoice: {len(table)} candidates x {FOLDS} folds in {seconds:.1f} s; "
                f"chosen (training-side CV only): chain {best['chain']}, C = {best['C']:g}.")
    report.write()
    if args.held_out:
        held_out(best, pool, train)


def held_out(best, pool, train) -> None:
    """The held-out measures of the chosen classifier (they choose nothing)."""
    test, real = datasets.material_test(), datasets.real_objects()
    step, clf = fit_chosen(best, train)
    _, whole = fit_chosen(best, pool)
    actions = [k.removeprefix("suitability_") for k in accuracies(["foam"], ["foam"])
               if k.startswith("suitability_") and k != "suitability_accuracy"]
    print("| held out | material acc. | mean suitability acc. | " + " | ".join(actions) + " |")
    print("|---|---:|---:|" + "---:|" * len(actions))
    print(line("(a) 58 exp-2 readings, trained on the training side", measured(
        step, clf, test.spectra, test.wavelengths, test.materials)))
    print(line(f"(a') 58 exp-2 readings, exp-2 pooled-kfold protocol, seeds {EXP2_SEEDS}",
               exp2_protocol(best)))
    print(line("(b) 30 real objects, trained on the training side", measured(
        step, clf, real.spectra, real.wavelengths, real.materials)))
    print(line("(b') 30 real objects, trained on the whole pool", measured(
        step, whole, real.spectra, real.wavelengths, real.materials)))
    print(f"\nclasses of the training-side model: {list(clf.materials_)}; of the whole-pool "
          f"model: {list(whole.materials_)}")


if __name__ == "__main__":
    main()
