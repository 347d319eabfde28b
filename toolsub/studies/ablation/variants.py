"""The training-fidelity ablation of experiment 1: which open factor moves a retrained shape
network's accuracy, and by how much (``make ablation``).

Each :class:`Variant` changes one factor of the baseline (the project's default: the paper's
pairing, 4000 pairs drawn once, head L2 lambda 1e-3, no dropout at scoring, the anchor from the
training positives, the fast schedule, the released training tables). The variants are data:
add a row to :data:`SHAPE_VARIANTS` to study another factor. Variants that differ only in how a
trained network is *scored* (dropout at scoring, the anchor) share one fit: a cell trains once
and scores every variant that shares its training, so the comparison between them is paired
by weights, not only by seed.

>>> cells = training_cells(SHAPE_VARIANTS, seeds=range(10), data=..., quick=False)
>>> frame = run_grid(cells, work, cache, settings)         # one row per variant x object
>>> variant_table(frame)                                    # mean, SD, difference, p
>>> best_of_n(frame, "baseline", [1, 3, 5, 10])             # the expected best seed of N
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from math import comb

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.actions import suitability_labels
from toolsub.experiments.common import (readings_digest, release_tensorflow, score_rows,
                                        table_digest)
from toolsub.experiments.runner import Cell
from toolsub.experiments.summary import correctness
from toolsub.features.steps import Features
from toolsub.models.config import SHAPE_DUAL, config_from_dict, config_to_dict, quick_config

#: Monte-Carlo dropout at scoring: passes averaged per object.
DROPOUT_PASSES = 30


@dataclass(frozen=True)
class Variant:
    """One row of the ablation: ``factor`` set to ``level``, everything else the baseline's.

    ``config``: overrides of the dual network's config (``dataclasses.replace`` fields);
    ``schedule``, ``protocol``: how it is trained; ``scoring``: ``"plain"`` or
    ``"mc-dropout"``; ``anchor``: ``"training"`` (mean embedding of the suitable training
    rows) or ``"released"`` (the authors' ``esf_<action>_embeddings.csv`` rows, as their
    scripts computed the anchor); ``seeds``: a fixed number of seeds for a costly variant
    (``None``: the run's seeds).
    """

    name: str
    factor: str
    level: str
    config: dict = field(default_factory=dict)
    schedule: str = "fast"
    protocol: str = "paper"
    scoring: str = "plain"
    anchor: str = "training"
    seeds: int | None = None

    def training_signature(self) -> tuple:
        """What a fit depends on: variants with the same signature share one fit."""
        return (tuple(sorted(self.config.items())), self.schedule, self.protocol)


BASELINE = Variant("baseline", "baseline", "toolsub's default")
SHAPE_VARIANTS = (
    BASELINE,
    Variant("pairing=same-label", "pairing", "same-label (released script)",
            config={"pairing": "same-label"}),
    Variant("pairs=1000", "pairs per epoch", "1000", config={"pairs_per_epoch": 1000}),
    Variant("pairs=16000", "pairs per epoch", "16000", config={"pairs_per_epoch": 16000}),
    Variant("redraw", "pair redraw", "new pairs every epoch", config={"redraw_pairs": True}),
    Variant("l2=0", "head L2 lambda", "0", config={"l2_head": 0.0}),
    Variant("l2=1e-2", "head L2 lambda", "1e-2", config={"l2_head": 1e-2}),
    Variant("mc-dropout", "dropout at scoring", f"mean of {DROPOUT_PASSES} passes",
            scoring="mc-dropout"),
    Variant("anchor=released", "anchor", "released embeddings files", anchor="released"),
    Variant("schedule=scaled", "schedule", "scaled (1e-3, 400 epochs)", schedule="scaled"),
    Variant("protocol=clean", "tables", "clean (no test object in training)",
            protocol="clean"),
    Variant("same-label+redraw", "combined", "same-label pairing, new pairs every epoch",
            config={"pairing": "same-label", "redraw_pairs": True}),
    Variant("same-label+mc-dropout", "combined",
            f"same-label pairing, mean of {DROPOUT_PASSES} dropout passes",
            config={"pairing": "same-label"}, scoring="mc-dropout"),
)
#: Run only when named (``VARIANTS=schedule=paper``): the paper's 4000 epochs take 4-5 minutes
#: per fit here, 4.5 CPU-hours for 10 seeds of the six actions. ``make bench-train`` compares
#: the paper and fast schedules over 5 seeds.
OPTIONAL_VARIANTS = (
    Variant("schedule=paper", "schedule", "paper (1e-4, 4000 epochs)", schedule="paper"),
)


#: The material study: the dual material network on experiment 2's protocol (the readings
#: here pooled and split by object; SMM50, the released networks' training set, is absent).
#: Every material fit takes about 13 s here (the 426-284-128 network on the pooled readings),
#: 180 per trained variant: the study keeps to the variants that share one fit.
MATERIAL_VARIANTS = (
    BASELINE,
    Variant("mc-dropout", "dropout at scoring", f"mean of {DROPOUT_PASSES} passes",
            scoring="mc-dropout"),
)


def select(variants, names, optional=OPTIONAL_VARIANTS) -> tuple[Variant, ...]:
    """The variants named (the baseline always included), or all of ``variants`` when none
    is; ``optional`` ones run only when named. A ValueError lists the known names."""
    if not names:
        return tuple(variants)
    variants = (*variants, *optional)
    known = {v.name: v for v in variants}
    unknown = sorted(set(names) - set(known))
    if unknown:
        raise ValueError(f"unknown variants {unknown}; the variants are {', '.join(known)}")
    return tuple(v for v in variants if v.name == BASELINE.name or v.name in names)


def _fits(variants, base_config, quick: bool):
    """Per training signature: ``(its variants, config, schedule name)``."""
    groups: dict[tuple, list[Variant]] = {}
    for variant in variants:
        groups.setdefault(variant.training_signature(), []).append(variant)
    for members in groups.values():
        first = members[0]
        config = replace(base_config, **first.config)
        schedule = first.schedule
        if quick:
            config, schedule = quick_config(config), "quick"
        config.schedules[schedule]  # an unknown schedule fails here, listing the known ones
        yield members, config, schedule


def training_cells(variants, seeds, data: str, quick: bool = False,
                   code: str = "") -> list[Cell]:
    """One cell per (training signature, action, seed), listing the variants it scores."""
    cells = []
    for members, config, schedule in _fits(variants, SHAPE_DUAL, quick):
        first = members[0]
        count = min(v.seeds or len(seeds) for v in members)
        for action in datasets.action_table().actions:
            train = datasets.shape_train(action, clean=first.protocol == "clean")
            anchors = datasets.shape_anchor_examples(action, clean=first.protocol == "clean")
            for seed in list(seeds)[:count]:
                cells.append(Cell("ablation", "dual", {
                    "action": action, "seed": int(seed), "protocol": first.protocol,
                    "data": data, "config": config_to_dict(config), "schedule": schedule,
                    "variants": [[v.name, v.scoring, v.anchor] for v in members],
                    "data_sha": table_digest(train),
                    "anchors_sha": table_digest(anchors, labels=False)}, code=code))
    return cells


def work(cell: Cell) -> pd.DataFrame:
    """Train one dual network and score the 30 test objects for each variant of the cell."""
    from toolsub.models import DualScorer

    p = cell.params
    with datasets.using_data_root(p["data"]):
        clean = p["protocol"] == "clean"
        train = datasets.shape_train(p["action"], clean=clean)
        test = datasets.shape_test(p["action"])
        start = time.perf_counter()
        scorer = DualScorer(config_from_dict(p["config"]), schedule=p["schedule"],
                            random_state=p["seed"])
        scorer.fit(Features("esf", train.features), train.labels, groups=train.objects)
        fit_seconds = time.perf_counter() - start
        release_tensorflow()
        x_test = Features("esf", test.features)
        frames = []
        for name, scoring, anchor in p["variants"]:
            scored = scorer if anchor != "released" else scorer.with_anchor(Features(
                "esf", datasets.shape_anchor_examples(p["action"], clean=clean).features))
            scores = _scores(scored, x_test, scoring, p["seed"])
            frames.append(score_rows(p["protocol"], name, p["seed"], p["action"],
                                     test.objects, test.labels, scores,
                                     fit_seconds=fit_seconds, epochs=len(
                                         scorer.history_.train_loss)))
    return pd.concat(frames, ignore_index=True)


def material_cells(variants, seeds, data: str, folds: int, quick: bool = False,
                   code: str = "") -> list[Cell]:
    """The material study's cells: per training signature, seed, fold and action."""
    from toolsub.experiments import material_cells as material
    from toolsub.models.config import MATERIAL_DUAL

    pool = material.training_pool().readings
    test = datasets.material_test()
    table = datasets.action_table()
    protocol = material.protocol_name()
    # With SMM50 there is one split (train on it, test on the 58); without it, K folds.
    fold_numbers = range(folds) if protocol == "pooled-kfold" else [-1]
    cells = []
    for members, config, schedule in _fits(variants, MATERIAL_DUAL, quick):
        for seed in seeds:
            for fold in fold_numbers:
                for action in datasets.action_table().actions:
                    cells.append(Cell("ablation", "material", {
                        "action": action, "seed": int(seed), "fold": fold, "folds": folds,
                        "protocol": protocol, "data": data,
                        "config": config_to_dict(config), "schedule": schedule,
                        "variants": [[v.name, v.scoring, v.anchor] for v in members],
                        "suits": sorted(table.suits[action]),
                        "data_sha": readings_digest(pool), "test_sha": readings_digest(test)},
                        code=code))
    return cells


def material_work(cell: Cell) -> pd.DataFrame:
    """Train one material dual network on a fold and score its held-out test readings."""
    from toolsub.experiments import material_cells as material
    from toolsub.features.spectra import first_derivative
    from toolsub.models import DualScorer

    p = cell.params
    with datasets.using_data_root(p["data"]):
        train, test = material.split(p)
        x_train = Features("spectrum-derivative",
                           first_derivative(train.spectra, train.wavelengths))
        x_test = Features("spectrum-derivative", first_derivative(test.spectra, test.wavelengths))
        y_train = suitability_labels(train.materials, p["suits"])
        y_test = suitability_labels(test.materials, p["suits"])
        start = time.perf_counter()
        scorer = DualScorer(config_from_dict(p["config"]), schedule=p["schedule"],
                            random_state=p["seed"])
        scorer.fit(x_train, y_train, groups=train.objects)
        fit_seconds = time.perf_counter() - start
        release_tensorflow()
        frames = []
        for name, scoring, _ in p["variants"]:
            frames.append(score_rows(p["protocol"], name, p["seed"], p["action"],
                                     list(test.objects), y_test,
                                     _scores(scorer, x_test, scoring, p["seed"]), fold=p["fold"],
                                     material=test.materials, fit_seconds=fit_seconds,
                                     epochs=len(scorer.history_.train_loss)))
    return pd.concat(frames, ignore_index=True)


def _scores(scorer, X, scoring: str, seed: int) -> np.ndarray:
    """A variant's scores: plain, or the mean of Monte-Carlo dropout passes."""
    if scoring == "mc-dropout":
        return scorer.suitability_with_dropout(X, DROPOUT_PASSES, seed)
    return scorer.score(X)


# --- tables ------------------------------------------------------------------------------------

def seed_accuracies(scores: pd.DataFrame) -> pd.DataFrame:
    """Accuracy per variant, action and seed (the 30 test objects)."""
    graded = correctness(scores)
    return graded.groupby(["method", "action", "seed"], as_index=False)["correct"].mean() \
        .rename(columns={"method": "variant", "correct": "accuracy"})


def variant_table(scores: pd.DataFrame, variants=SHAPE_VARIANTS,
                  released: float | None = None) -> pd.DataFrame:
    """Per variant: seeds, the mean over seeds of the six-action mean accuracy, its SD over
    seeds, the difference from the baseline with a paired t-test over the seeds both ran,
    per-action means, and the gap to the released networks (``released``)."""
    from scipy import stats as scipy_stats

    per_seed = seed_accuracies(scores)
    means = per_seed.groupby(["variant", "seed"])["accuracy"].mean()
    per_action = per_seed.groupby(["variant", "action"])["accuracy"].mean().unstack()
    base = means.loc[BASELINE.name] if BASELINE.name in means.index.get_level_values(0) \
        else None
    rows = []
    for v in variants:
        if v.name not in means.index.get_level_values(0):
            continue
        m = means.loc[v.name]
        row = {"variant": v.name, "factor": v.factor, "level": v.level, "seeds": len(m),
               "accuracy": m.mean(), "sd": m.std(ddof=1) if len(m) > 1 else np.nan,
               "min": m.min(), "max": m.max(), "difference": np.nan, "p_paired": np.nan}
        if base is not None and v.name != BASELINE.name:
            shared = m.index.intersection(base.index)
            row["difference"] = m.mean() - base.loc[m.index.intersection(base.index)].mean() \
                if len(shared) else np.nan
            row["p_paired"] = scipy_stats.ttest_rel(m.loc[shared], base.loc[shared]).pvalue \
                if len(shared) > 2 else np.nan
        row["gap_to_released"] = np.nan if released is None else released - m.mean()
        rows.append({**row, **{a: per_action.loc[v.name].get(a, np.nan) for a in datasets.action_table().actions}})
    return pd.DataFrame(rows)


def expected_best_of(values, n: int) -> float:
    """The expected maximum of ``n`` values drawn without replacement from ``values``
    (exact, from their order statistics)."""
    v = np.sort(np.asarray(values, dtype=float))
    m = len(v)
    if not 1 <= n <= m:
        raise ValueError(f"best of {n} needs 1 <= n <= {m} values")
    weights = np.array([comb(i, n - 1) for i in range(m)], dtype=float) / comb(m, n)
    return float(weights @ v)


def best_of_n(scores: pd.DataFrame, variant: str, ns) -> pd.DataFrame:
    """Selection on the test set, made explicit: the six-action mean accuracy when each
    action's network is the best of ``n`` seeds on the 30 test objects (its expectation over
    which ``n`` of the run's seeds are drawn), against the mean of one seed (``n = 1``)."""
    per_seed = seed_accuracies(scores)
    part = per_seed[per_seed["variant"] == variant]
    seeds = part["seed"].nunique()
    rows = []
    for n in ns:
        if n > seeds:
            continue
        per_action = {a: expected_best_of(g["accuracy"], n) for a, g in part.groupby("action")}
        rows.append({"variant": variant, "n": n, "seeds": seeds,
                     "accuracy": float(np.mean(list(per_action.values()))), **per_action})
    return pd.DataFrame(rows)
