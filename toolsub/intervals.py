"""Bootstrap confidence intervals over the real objects for experiment 3's Hit@1, and for the
differences between variants, so that a reader sees which gaps are beyond noise (the studies'
reports use them alike).

>>> table = hit_intervals(metrics, variants)      # variant rows with hit@1_low, hit@1_high
>>> gap, low, high = difference_interval(metrics, a, b)
>>> differences_from(metrics, [a, c], b)         # [(a - b, low, high), (c - b, ...)]

The unit is a correct object of an action (every set of experiment 3 has one): the objects of
each action are resampled with replacement (the action keeps its number of objects), every
row of a resampled object (its sets over the extra draws and seeds) counting as often as it is
drawn. A variant's Hit@1 is the mean over its rows, as in the variants table; a difference is
taken on the same resampled objects for both variants (paired). :data:`RESAMPLES` draws from
:data:`SEED`; the interval is the 2.5th to 97.5th percentile.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

RESAMPLES = 2000
SEED = 0
LEVEL = 0.95
#: A variant: (shape features it is read at, source, condition of its fusion).
Variant = tuple[str, str, str]


def extra_draws(metrics: pd.DataFrame) -> pd.DataFrame:
    """The set metrics of the extra draws (draw 0, the paper's committed sets, left out),
    or all of them where there are none."""
    return metrics[metrics["draw"] > 0] if (metrics["draw"] > 0).any() else metrics


def unit_table(metrics: pd.DataFrame, variants: list[Variant], metric: str = "hit@1"
               ) -> tuple[pd.DataFrame, np.ndarray, np.ndarray]:
    """``(units, sums, counts)``: the (action, correct object) units, and per unit and
    variant the sum of ``metric`` over its rows and their number."""
    rows = extra_draws(metrics)
    rows = rows.assign(unit=rows["action"] + "\t" + rows["correct"].astype(str))
    units = rows[["action", "unit"]].drop_duplicates().sort_values("unit")
    position = {u: i for i, u in enumerate(units["unit"])}
    sums = np.zeros((len(units), len(variants)))
    counts = np.zeros((len(units), len(variants)))
    for k, (features, method, condition) in enumerate(variants):
        part = rows[(rows["features"] == features) & (rows["method"] == method) &
                    (rows["condition"] == condition)]
        grouped = part.groupby("unit")[metric].agg(["sum", "count"])
        where = [position[u] for u in grouped.index]
        sums[where, k] = grouped["sum"].to_numpy()
        counts[where, k] = grouped["count"].to_numpy()
    return units.reset_index(drop=True), sums, counts


def resample_weights(units: pd.DataFrame, resamples: int = RESAMPLES, seed: int = SEED
                     ) -> np.ndarray:
    """``(resamples, units)``: how often each unit is drawn, its action's units resampled
    with replacement."""
    rng = np.random.default_rng(seed)
    weights = np.zeros((resamples, len(units)))
    for _, index in units.groupby("action", sort=True).indices.items():
        drawn = rng.integers(0, len(index), size=(resamples, len(index)))
        for column in range(len(index)):
            np.add.at(weights, (np.arange(resamples), index[drawn[:, column]]), 1.0)
    return weights


def _bounds(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    tail = 100 * (1 - LEVEL) / 2
    with warnings.catch_warnings():
        # A variant without rows has no interval: NaN, without numpy's all-NaN warning.
        warnings.simplefilter("ignore", RuntimeWarning)
        return (np.nanpercentile(values, tail, axis=0),
                np.nanpercentile(values, 100 - tail, axis=0))


def _resampled(metrics: pd.DataFrame, variants: list[Variant], metric: str
               ) -> tuple[np.ndarray, np.ndarray]:
    """``(estimate per variant, (RESAMPLES, variants) resampled estimates)``, every variant
    on the same resampled objects."""
    units, sums, counts = unit_table(metrics, variants, metric)
    weights = resample_weights(units)
    with np.errstate(invalid="ignore", divide="ignore"):
        return sums.sum(axis=0) / counts.sum(axis=0), (weights @ sums) / (weights @ counts)


def hit_intervals(metrics: pd.DataFrame, variants: list[Variant], metric: str = "hit@1"
                  ) -> pd.DataFrame:
    """Per variant: ``features, method, condition``, the estimate and its interval."""
    estimate, boot = _resampled(metrics, variants, metric)
    low, high = _bounds(boot)
    return pd.DataFrame([{"features": f, "method": m, "condition": c, metric: estimate[k],
                          f"{metric}_low": low[k], f"{metric}_high": high[k]}
                         for k, (f, m, c) in enumerate(variants)])


def difference_interval(metrics: pd.DataFrame, a: Variant, b: Variant, metric: str = "hit@1"
                        ) -> tuple[float, float, float]:
    """``(a - b, low, high)``: the difference of the two variants' ``metric`` and its paired
    interval (the same resampled objects for both)."""
    return differences_from(metrics, [a], b, metric)[0]


def differences_from(metrics: pd.DataFrame, variants: list[Variant], baseline: Variant,
                     metric: str = "hit@1") -> list[tuple[float, float, float]]:
    """``(v - baseline, low, high)`` for each of ``variants``, every one paired with the
    baseline on the same resampled objects, from one pass over ``metrics`` (the intervals
    :func:`difference_interval` gives one by one)."""
    estimate, boot = _resampled(metrics, [baseline, *variants], metric)
    low, high = _bounds(boot[:, 1:] - boot[:, :1])
    return [(float(estimate[k + 1] - estimate[0]), float(low[k]), float(high[k]))
            for k in range(len(variants))]
