"""toolsub.models.binning: the weighted bin thresholds are scikit-learn's, value for value."""

import numpy as np
import pytest
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.ensemble._hist_gradient_boosting import binning as sk_binning

from toolsub.models import binning

checked = pytest.mark.skipif(not binning.checked_version(),
                             reason="the thresholds are compared on the checked versions only")


def columns(rng):
    """Columns of the kinds the boosted scorer meets, and harder ones."""
    n = 400
    yield "continuous", rng.normal(size=n), rng.uniform(0.1, 3, n)
    yield "ties", rng.integers(0, 400, n).astype(float), rng.choice([0.5, 1.0, 2.0], n)
    yield "object weights", np.repeat(rng.normal(size=n // 5), 5), \
        np.repeat(rng.uniform(0.2, 1, n // 5), 5)
    weights = rng.uniform(0, 1, n)
    weights[rng.random(n) < 0.3] = 0.0
    yield "zero weights", rng.normal(size=n), weights
    values = rng.normal(size=n)
    values[rng.random(n) < 0.1] = np.nan
    yield "missing values", values, rng.uniform(0.5, 1.5, n)
    yield "few distinct values", rng.integers(0, 20, n).astype(float), rng.uniform(0.1, 1, n)
    yield "equal weights", rng.exponential(size=n), np.full(n, 0.25)
    yield "one heavy row", rng.normal(size=n), np.r_[1000.0, np.ones(n - 1)]


@checked
@pytest.mark.parametrize("max_bins", [255, 16])
def test_thresholds_are_scikit_learns(max_bins):
    rng = np.random.default_rng(7)
    for what, values, weights in columns(rng):
        theirs = sk_binning._find_binning_thresholds(values, max_bins, weights)
        mine = binning.weighted_thresholds(values, max_bins, weights)
        assert mine.dtype == theirs.dtype, what
        np.testing.assert_array_equal(mine, theirs, err_msg=what)
    unweighted = rng.normal(size=300)
    np.testing.assert_array_equal(binning.weighted_thresholds(unweighted, max_bins),
                                  sk_binning._find_binning_thresholds(unweighted, max_bins))


@checked
def test_percentiles_with_weightless_values_are_scikit_learns():
    """Values of zero weight next to a percentile (the threshold skips to the next value with
    weight), which the binning never passes but the percentile function handles."""
    from sklearn.utils.stats import _weighted_percentile

    rng = np.random.default_rng(11)
    values = np.sort(rng.integers(0, 60, 300).astype(float))
    weights = rng.uniform(0.5, 2.0, 300)
    weights[rng.random(300) < 0.4] = 0.0
    ranks = np.linspace(0, 100, 257)[1:-1]
    np.testing.assert_array_equal(
        binning.averaged_percentiles(values, weights, ranks),
        [_weighted_percentile(values, weights, r, average=True) for r in ranks])


@checked
def test_a_fit_inside_the_block_makes_the_same_trees():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(300, 3))
    y = (X[:, 0] + 0.5 * X[:, 1] ** 2 + rng.normal(scale=0.5, size=300) > 0.5).astype(int)
    weight = rng.uniform(0.2, 2.0, 300)

    def fitted():
        model = HistGradientBoostingClassifier(max_iter=8, early_stopping=False,
                                               random_state=0)
        return model.fit(X, y, sample_weight=weight).decision_function(X)

    plain = fitted()
    with binning.fast_weighted_binning():
        assert sk_binning._find_binning_thresholds is binning.weighted_thresholds
        fast = fitted()
    np.testing.assert_array_equal(fast, plain)


def test_the_block_restores_scikit_learn_even_on_an_error():
    original = sk_binning._find_binning_thresholds
    for _ in range(2):    # and can be entered again afterwards
        with pytest.raises(RuntimeError):
            with binning.fast_weighted_binning():
                raise RuntimeError("a fit failed")
        assert sk_binning._find_binning_thresholds is original


def test_blocks_nest_and_the_last_to_close_restores():
    original = sk_binning._find_binning_thresholds
    with binning.fast_weighted_binning():
        with binning.fast_weighted_binning():
            pass
        if binning.checked_version():
            assert sk_binning._find_binning_thresholds is binning.weighted_thresholds
    assert sk_binning._find_binning_thresholds is original


def test_an_unchecked_version_is_left_alone(monkeypatch):
    original = sk_binning._find_binning_thresholds
    monkeypatch.setattr(binning, "CHECKED_VERSIONS", ())
    with binning.fast_weighted_binning():
        assert sk_binning._find_binning_thresholds is original
