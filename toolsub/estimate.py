"""How good is a newly trained model? A grouped, seeded cross-validated estimate.

>>> from toolsub.estimate import cross_validated_estimate, summary_line, warning_line
>>> estimate = cross_validated_estimate(fitted_scorer, X, y, groups=names, seed=0)
>>> estimate["auc"], estimate["median_rank"]
>>> print(summary_line(estimate, "shape")); warning_line(estimate, "shape", "ladle")

``toolsub train`` calls it after the final fit, on the features that fit used (no feature is
recomputed), and stores the result in the model's ``training_data`` under
:data:`ESTIMATE_KEY`, which the model set's manifest already carries; ``toolsub rank`` shows
it for the action it ranks.

The procedure, chosen to be cheap (a few fits) and honest about few examples:

- **Groups.** Every object (a cloud, or the readings of one object) is one group, and a group
  is never split between training and held-out rows.
- **Folds.** ``K = min(5, suitable groups, unsuitable groups)`` stratified folds: the suitable
  groups, shuffled with ``seed``, are dealt round-robin to the folds, and so are the
  unsuitable ones, so every fold holds out at least one of each. With fewer than
  :data:`MIN_PER_CLASS` groups of either class no estimate is made and the record says so.
- **Refits.** Each fold fits a fresh scorer of the same class with the same parameters
  (config, schedule, seed) as the final model, on the fold's training rows.
- **Measures**, per fold on its held-out rows, by the fold's model: the AUC (the chance that a
  held-out suitable row scores above a held-out unsuitable one, ties counted half), and each
  held-out suitable row's *rank among the held-out unsuitable rows* (1 + the number of them
  scoring at least as high: 1 means above all of them). The record keeps the mean AUC over
  the folds, the median rank, and the fraction of held-out suitable rows ranked first.
- **Against a pool of other shapes** (``pool``: for ``toolsub train``, every training cloud of
  the data set that was not given, :func:`toolsub.train.default_pool`). The negatives a user
  gives are the shapes they thought of; a robot meets others. Each fold's model also scores
  the pool, and each held-out suitable row is placed among it: its rank in the whole pool, and
  the chance that it would rank first (Hit@1) and in the top 5 (Hit@5) in a set of
  :data:`POOL_SET_SIZE` objects drawn from the pool beside it, as experiment 3's sets are
  (exact, from the hypergeometric law, with ties counted as experiment 3 counts them: a share
  of the places they share, :func:`toolsub.metrics.set_metrics_of_sets`). The
  pool may hold shapes that do suit the action: the numbers are then a floor. A pool Hit@1
  below :data:`WEAK_POOL_HIT` is reported as weak.

Same inputs and seed, same numbers (the scorers are seeded, the folds too), however many
processes fit the folds: a network's folds (seconds each) are shared by worker processes, one
per core (``workers``, :func:`fold_workers`, :func:`run_folds`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: The key of the estimate in a ModalityModel's ``training_data`` (and so in the manifest).
ESTIMATE_KEY = "estimate"
#: At most this many folds (a fold is one more fit of the network: 2-5 s with "fast").
MAX_FOLDS = 5
#: Fewer suitable or unsuitable groups than this: no estimate (a fold's AUC would rest on
#: one or two objects and the refits on one).
MIN_PER_CLASS = 3
#: A mean held-out AUC below this is reported as weak.
WEAK_AUC = 0.7
METHOD = "grouped stratified cross-validation"
#: The size of the sets the pool measures imagine: the suitable object and nine pool shapes,
#: as experiment 3's sets of 10.
POOL_SET_SIZE = 10
#: A pool Hit@1 below this is reported as weak: in half the sets of ten a robot meets, a
#: suitable object would not come first.
WEAK_POOL_HIT = 0.5


def fold_of_rows(y, groups, seed: int, max_folds: int = MAX_FOLDS) -> np.ndarray | None:
    """The fold (0..K-1) of every row, or None when there are fewer than
    :data:`MIN_PER_CLASS` suitable or unsuitable groups. A group is suitable when any of its
    rows is; all rows of a group share its fold."""
    y = np.asarray(y).astype(int)
    groups = np.asarray([str(g) for g in groups])
    names, inverse = np.unique(groups, return_inverse=True)   # sorted: independent of order
    suitable = np.zeros(len(names), dtype=bool)
    np.logical_or.at(suitable, inverse, y == 1)
    n_good, n_bad = int(suitable.sum()), int((~suitable).sum())
    if min(n_good, n_bad) < MIN_PER_CLASS:
        return None
    folds = min(max_folds, n_good, n_bad)
    rng = np.random.default_rng(seed)
    group_fold = np.empty(len(names), dtype=int)
    for members in (np.flatnonzero(suitable), np.flatnonzero(~suitable)):
        shuffled = rng.permutation(members)
        group_fold[shuffled] = np.arange(len(shuffled)) % folds
    return group_fold[inverse]


def cross_validated_estimate(scorer, X, y, groups=None, seed: int = 0,
                             progress: Callable[[str], None] | None = None,
                             measured=None, pool=None, pool_source: str = "",
                             workers: int = 1) -> dict:
    """The estimate (a JSON-safe dict) of how ``scorer``'s class and parameters rank unseen
    objects, refitting a copy per fold on ``X`` (a ``Features`` matrix or an array), ``y``
    (0/1) and ``groups`` (the object of each row; default: every row its own). ``scorer`` may
    be fitted or not: only its class and ``get_params()`` are used. ``progress`` gets a line
    per fold. ``measured`` (a boolean per row; default every row): the held-out rows that are
    scored, the others only train (an object's simulated views: the estimate then ranks
    the held-out objects themselves, one row each, as the default model's does). ``pool``
    (rows of other shapes, one per object, or None) adds the measures against a pool,
    ``pool_source`` saying in words where it came from. ``workers``: how many worker processes
    fit the folds (:func:`run_folds`; 1: this process; for fits that take seconds, see
    :func:`fold_workers`); the record is the same for any number."""
    y = np.asarray(y).astype(int)
    groups = np.arange(len(y)) if groups is None else np.asarray(groups)
    fold = fold_of_rows(y, groups, seed)
    measured = np.ones(len(y), dtype=bool) if measured is None else np.asarray(measured, bool)
    counts = _group_counts(y, groups)
    if fold is None:
        return {"status": "too few examples", "method": METHOD, **counts,
                "needs": f"at least {MIN_PER_CLASS} suitable and {MIN_PER_CLASS} unsuitable "
                         f"objects"}
    params = scorer.get_params(deep=False)
    pool_rows = None if pool is None or len(pool) == 0 else pool
    tasks, labels = [], []
    for k in range(int(fold.max()) + 1):
        held, kept = np.flatnonzero((fold == k) & measured), np.flatnonzero(fold != k)
        tasks.append(FoldTask(type(scorer), params, _rows(X, kept), y[kept], groups[kept],
                              _rows(X, held), pool_rows))
        labels.append(y[held])
    aucs, ranks, negatives, higher, tied = [], [], [], [], []
    for held_y, (scores, pool_scores) in zip(labels, run_folds(tasks, workers, progress)):
        good, bad = scores[held_y == 1], scores[held_y == 0]
        aucs.append(auc(good, bad))
        ranks.extend(int(1 + (bad >= s).sum()) for s in good)
        negatives.append(int(len(bad)))
        if pool_scores is not None:
            higher.extend(int((pool_scores > s).sum()) for s in good)
            tied.extend(int((pool_scores == s).sum()) for s in good)
    ranks = np.array(ranks)
    auc_mean = float(np.mean(aucs))
    record = {"status": "ok", "method": METHOD, **counts, "folds": len(aucs),
              "seed": int(seed), "auc": round(auc_mean, 4),
              "fold_auc": [round(float(a), 4) for a in aucs],
              "median_rank": float(np.median(ranks)),
              "ranked_first": round(float(np.mean(ranks == 1)), 4),
              "held_out_negatives": negatives, "weak_below_auc": WEAK_AUC,
              "weak": bool(auc_mean < WEAK_AUC)}
    if pool_rows is not None:
        record["pool"] = pool_measures(np.array(higher), np.array(tied), len(pool_rows),
                                       pool_source)
        record["weak"] = record["weak"] or record["pool"]["weak"]
    return record


# --- the folds' fits, in this process or shared with workers ----------------------------------

@dataclass(frozen=True)
class FoldTask:
    """One fold's work, all it needs to run in another process: a fresh ``scorer_class``
    (``params``) fitted on the training rows ``X``, ``y``, ``groups``, then scoring the
    held-out rows ``held`` and the ``pool`` (or None)."""

    scorer_class: type
    params: dict
    X: object
    y: np.ndarray
    groups: np.ndarray
    held: object
    pool: object = None


def fit_fold(task: FoldTask) -> tuple[np.ndarray, np.ndarray | None]:
    """``(scores of the held-out rows, scores of the pool or None)`` of one fold's model."""
    model = task.scorer_class(**task.params).fit(task.X, task.y, groups=task.groups)
    scores = np.asarray(model.score(task.held), dtype=np.float64)
    pool = None if task.pool is None else np.asarray(model.score(task.pool), dtype=np.float64)
    return scores, pool


def fold_workers(folds: int = MAX_FOLDS, cores: int | None = None) -> int:
    """How many processes to fit ``folds`` folds whose fits each take seconds (a network's:
    see :mod:`toolsub.workers`): one per usable core (``cores``: default, those this process
    may run on), at most one per fold."""
    from toolsub.workers import usable_cores

    return max(1, min(int(usable_cores() if cores is None else cores), int(folds)))


def run_folds(tasks: list[FoldTask], workers: int = 1,
              progress: Callable[[str], None] | None = None) -> list:
    """:func:`fit_fold` of every task, in the tasks' order, shared by up to ``workers``
    worker processes (:func:`toolsub.workers.in_workers`): the same results, only sooner.
    ``progress`` gets a line as each fold ends."""
    from toolsub.workers import in_workers

    done = None if progress is None else \
        (lambda k: progress(f"estimate: fold {k + 1} of {len(tasks)}"))
    return in_workers(fit_fold, tasks, workers, done)


def pool_measures(higher: np.ndarray, tied: np.ndarray, size: int, source: str = "") -> dict:
    """The pool part of an estimate from, per held-out suitable row, how many of the ``size``
    pool shapes scored above it (``higher``) and as high (``tied``): its median rank in the
    pool (1 + higher + tied / 2, experiment 3's rank) and its expected Hit@1 and Hit@5 in sets
    of :data:`POOL_SET_SIZE` drawn from the pool."""
    higher, tied = np.asarray(higher, dtype=int), np.asarray(tied, dtype=int)
    others = min(POOL_SET_SIZE - 1, size)
    hits = np.array([_expected_hits(h, t, size, others) for h, t in zip(higher, tied)])
    if len(hits) == 0:
        hits = np.full((1, 2), np.nan)
    hit1, hit5 = (float(np.mean(hits[:, 0])), float(np.mean(hits[:, 1])))
    return {"objects": int(size), "source": source, "set_size": others + 1,
            "median_rank": float(np.median(1 + higher + tied / 2)) if len(higher)
            else float("nan"),
            "hit@1": round(hit1, 4), "hit@5": round(hit5, 4),
            "weak_below_hit@1": WEAK_POOL_HIT, "weak": bool(hit1 < WEAK_POOL_HIT)}


def _expected_hits(higher: int, tied: int, size: int, others: int) -> tuple[float, float]:
    """The expected Hit@1 and Hit@5 of an object when ``others`` of ``size`` pool shapes are
    drawn beside it, ``higher`` of them scoring above it and ``tied`` as high: over every
    count ``h`` above and ``t`` tied among those drawn (hypergeometric: first the ``h`` of the
    higher ones, then the ``t`` of the tied among the rest), experiment 3's
    ``clip((k - h) / (t + 1), 0, 1)``."""
    from scipy.stats import hypergeom

    h = np.arange(others + 1)
    p_h = hypergeom(size, higher, others).pmf(h)
    out = np.zeros(2)
    for count, p in zip(h, p_h):
        if p == 0:
            continue
        t = np.arange(others - count + 1)
        # None left to draw: no tied one among them for sure (scipy's law of no draws is NaN).
        p_t = hypergeom(size - higher, tied, others - count).pmf(t) if others > count else \
            np.ones(1)
        for i, k in enumerate((1, 5)):
            out[i] += p * float(np.sum(p_t * np.clip((k - count) / (t + 1), 0.0, 1.0)))
    return float(out[0]), float(out[1])


def auc(good: np.ndarray, bad: np.ndarray) -> float:
    """The chance that a suitable row scores above an unsuitable one (ties count half): the
    Mann-Whitney AUC of the two score arrays."""
    good, bad = np.asarray(good, dtype=float)[:, None], np.asarray(bad, dtype=float)[None, :]
    return float(((good > bad).sum() + 0.5 * (good == bad).sum()) / (good.size * bad.size))


def _rows(X, index):
    """Rows of a ``Features`` matrix (its kind kept) or of an array."""
    return X.rows(index) if hasattr(X, "rows") else np.asarray(X)[index]


def _group_counts(y, groups) -> dict:
    """How many rows, suitable objects and unsuitable objects the training data holds."""
    names = {}
    for label, group in zip(y, map(str, groups)):
        names[group] = max(names.get(group, 0), int(label))
    good = sum(names.values())
    return {"rows": int(len(y)), "positives": good, "negatives": len(names) - good}


# --- words for the user ------------------------------------------------------------------------

def summary_line(estimate: dict | None, modality: str) -> str | None:
    """One sentence on an estimate (None when there is none to report), e.g. for ``toolsub
    train``'s last lines and ``toolsub rank``'s notes."""
    if not isinstance(estimate, dict):
        return None
    if estimate.get("status") == "skipped":
        return f"{modality}: no estimate of quality (skipped: trained with --no-estimate)"
    if estimate.get("status") != "ok":
        return (f"{modality}: no estimate of quality: {estimate.get('positives', '?')} suitable "
                f"and {estimate.get('negatives', '?')} unsuitable objects, "
                f"{estimate.get('needs', 'too few')} are needed to tell")
    negatives = estimate.get("held_out_negatives") or []
    shown = f"{min(negatives)}" if negatives and min(negatives) == max(negatives) else \
        f"{min(negatives)}-{max(negatives)}" if negatives else "?"
    line = (f"{modality}: cross-validated estimate ({estimate.get('folds')} folds by object, "
            f"seed {estimate.get('seed')}): AUC {_number(estimate.get('auc'), 2)}; a held-out "
            f"suitable object ranks {_number(estimate.get('median_rank'), 1)} (median) among "
            f"{shown} held-out unsuitable {'one' if shown == '1' else 'ones'} (1: above them "
            f"all), first in {_percent(estimate.get('ranked_first'))}")
    pool = estimate.get("pool")
    if isinstance(pool, dict):
        line += (f"; among {pool.get('objects')} other shapes ({pool.get('source') or 'a pool'})"
                 f" it ranks {_number(pool.get('median_rank'), 0)} (median), and in a set of "
                 f"{pool.get('set_size')} drawn from them it would come first in "
                 f"{_percent(pool.get('hit@1'))} and in the top 5 in "
                 f"{_percent(pool.get('hit@5'))}")
    return line


def warning_line(estimate: dict | None, modality: str, action: str) -> str | None:
    """One line of warning when the estimate is weak or could not be made, else None."""
    if not isinstance(estimate, dict) or estimate.get("status") == "skipped":
        return None
    if estimate.get("status") != "ok":
        return (f"the {modality} model of {action!r} has too few training objects to estimate "
                f"how well it ranks (at least {MIN_PER_CLASS} suitable and {MIN_PER_CLASS} "
                f"unsuitable): its ranking may be no better than chance")
    pool = estimate.get("pool") if isinstance(estimate.get("pool"), dict) else {}
    if isinstance(estimate.get("auc"), (int, float)) and \
            estimate["auc"] < estimate.get("weak_below_auc", WEAK_AUC):
        return (f"the {modality} model of {action!r} is weak: cross-validated AUC "
                f"{_number(estimate.get('auc'), 2)} (below {estimate.get('weak_below_auc')}); "
                f"give it more, or more varied, examples")
    if pool.get("weak"):
        return (f"the {modality} model of {action!r} will rank poorly among shapes it was not "
                f"shown: a held-out suitable object would come first in only "
                f"{_percent(pool.get('hit@1'), 1)} of sets of {pool.get('set_size')} drawn "
                f"from {pool.get('objects')} other shapes (below "
                f"{_percent(pool.get('weak_below_hit@1'))}); give it unsuitable examples like "
                f"the shapes it will meet, or more suitable ones")
    return None


def _number(value, digits: int) -> str:
    return f"{value:.{digits}f}" if isinstance(value, (int, float)) else "?"


def _percent(value, digits: int = 0) -> str:
    return f"{100 * value:.{digits}f} %" if isinstance(value, (int, float)) else "?"
