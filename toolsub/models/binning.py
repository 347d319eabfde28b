"""Weighted bin thresholds for scikit-learn's histogram gradient boosting, in one call a feature.

>>> with fast_weighted_binning():
...     model.fit(Z, y, sample_weight=weight)     # the same trees, in a fraction of the time

Given sample weights, scikit-learn (1.8 and 1.9) finds each feature's bin thresholds with one
call of its weighted percentile per threshold: 254 calls a feature, each sorting the column
and building its cumulative weights again, which is most of a boosted scorer's fit on the
study's tables (and a single call with every rank still loops over the ranks in Python).
:func:`averaged_percentiles` makes the same sort, the same cumulative weights and, for all
ranks at once, the same comparisons and means, so :func:`weighted_thresholds` returns the
thresholds scikit-learn would have found, value for value.

The replacement is scoped to the ``with`` block, made only on the scikit-learn versions whose
binning it was checked against (:data:`CHECKED_VERSIONS`; elsewhere the block changes
nothing), and ``tests/test_binning.py`` checks it against scikit-learn's own function on
columns with ties, zero weights, missing values and few distinct values.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager

import numpy as np

#: scikit-learn versions (major.minor) whose ``_find_binning_thresholds`` this reproduces.
CHECKED_VERSIONS = ("1.8", "1.9")
_lock = threading.Lock()
#: While any block is open: how many, and scikit-learn's own function (restored by the last).
_PATCH: dict = {"depth": 0, "original": None}


def _binning_module():
    """scikit-learn's binning module."""
    from sklearn.ensemble._hist_gradient_boosting import binning

    return binning


def checked_version() -> bool:
    """Whether the installed scikit-learn is one whose binning this reproduces."""
    import sklearn

    return ".".join(sklearn.__version__.split(".")[:2]) in CHECKED_VERSIONS


def weighted_thresholds(col_data: np.ndarray, max_bins: int, sample_weight=None) -> np.ndarray:
    """The bin thresholds of one feature, as scikit-learn's ``_find_binning_thresholds``
    finds them, with every weighted percentile taken at once."""
    original = _PATCH["original"] or _binning_module()._find_binning_thresholds
    if sample_weight is None:
        return original(col_data, max_bins)
    # Missing values and zero weights take no part; the rest in the order of their values.
    present = ~np.isnan(col_data)
    values, weights = col_data[present], sample_weight[present]
    weighted = weights != 0
    values, weights = values[weighted], weights[weighted]
    order = np.argsort(values)
    values, weights = values[order], weights[order]
    if len(np.unique(values)) <= max_bins:
        # Few distinct values: midpoints, which the original finds without percentiles.
        return original(col_data, max_bins, sample_weight)
    ranks = np.linspace(0, 100, num=max_bins + 1)[1:-1]
    thresholds = np.unique(averaged_percentiles(values, weights, ranks))
    np.clip(thresholds, a_min=None, a_max=_binning_module().ALMOST_INF, out=thresholds)
    return thresholds


def averaged_percentiles(values: np.ndarray, weights: np.ndarray, ranks: np.ndarray
                         ) -> np.ndarray:
    """Weighted percentiles of ``values`` at ``ranks`` (0-100), "averaged inverted CDF": the
    value where the cumulative weight reaches the rank, or, where it lands exactly on a value,
    the mean of that value and the next one with weight. The operations of scikit-learn's
    ``_weighted_percentile(..., average=True)`` for one column, for all ranks at once (its
    sort, its cumulative sum, then per rank the same comparisons and means)."""
    values = np.asarray(values, dtype=np.float64)
    weights = np.asarray(weights, dtype=np.float64)
    sorted_idx = np.argsort(values[:, None], axis=0)[:, 0]
    cdf = np.cumsum(weights[sorted_idx])
    target = np.asarray(ranks, dtype=np.float64) / 100 * cdf[-1]
    at_zero = target == 0
    target[at_zero] = np.nextafter(target[at_zero], target[at_zero] + 1)
    last = len(sorted_idx) - 1
    index = np.clip(np.searchsorted(cdf, target), 0, last)
    here = sorted_idx[index]
    above = (cdf[index] - target) > np.finfo(np.float64).eps
    after = np.clip(index + 1, 0, last)
    nxt = sorted_idx[after]
    for k in np.flatnonzero(weights[nxt] == 0):
        # The next value has no weight: the next one past the same cumulative weight.
        step = np.searchsorted(cdf, cdf[index[k]], side="right")
        nxt[k] = sorted_idx[index[k] if step > last else step]
    return np.where(above, values[here], (values[here] + values[nxt]) / 2)


@contextmanager
def fast_weighted_binning():
    """Within the block, scikit-learn's histogram gradient boosting finds weighted bin
    thresholds with :func:`weighted_thresholds` (the same thresholds, faster); outside it, and
    on versions not checked, scikit-learn is as it was. Blocks may nest and may be open in
    several threads at once: the first to open makes the replacement, the last to close
    undoes it."""
    if not checked_version():
        yield
        return
    binning = _binning_module()
    with _lock:
        if _PATCH["depth"] == 0:
            _PATCH["original"] = binning._find_binning_thresholds
            binning._find_binning_thresholds = weighted_thresholds
        _PATCH["depth"] += 1
    try:
        yield
    finally:
        with _lock:
            _PATCH["depth"] -= 1
            if _PATCH["depth"] == 0:
                binning._find_binning_thresholds = _PATCH["original"]
                _PATCH["original"] = None
