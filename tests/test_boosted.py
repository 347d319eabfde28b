"""The boosted scorer (toolsub.models.boosted): gradient-boosted trees that weigh every object
and both labels alike, saved as plain arrays and scored from them."""

import numpy as np
import pytest

from toolsub.errors import DataFormatError
from toolsub.io.npz_store import load_npz, save_npz
from toolsub.models import load_scorer
from toolsub.models.boosted import BoostedScorer
from toolsub.models.linear import LinearScorer


def either_or(rng, objects=120, views=3):
    """Objects suitable when the first feature is high *or* the second is: a rule no single
    linear boundary in the first two features draws as well as two trees do."""
    centres = rng.uniform(-1, 1, (objects, 3))
    labels = ((centres[:, 0] > 0.4) | (centres[:, 1] > 0.4)).astype(int)
    rows = np.repeat(centres, views, axis=0) + rng.normal(0, 0.05, (objects * views, 3))
    return rows, np.repeat(labels, views), np.repeat(np.arange(objects), views)


def test_it_learns_an_either_or_rule_a_linear_model_cannot(rng):
    X, y, groups = either_or(rng)
    Xt, yt, _ = either_or(np.random.default_rng(1))
    boosted = BoostedScorer(trees=60).fit(X, y, groups=groups)
    linear = LinearScorer().fit(X, y, groups=groups)
    boosted_accuracy = ((boosted.score(Xt) > 0.5) == yt).mean()
    linear_accuracy = ((linear.score(Xt) > 0.5) == yt).mean()
    assert boosted_accuracy > 0.9 and boosted_accuracy > linear_accuracy + 0.03


def test_the_walk_over_the_arrays_is_scikit_learns_decision(rng):
    from sklearn.ensemble import HistGradientBoostingClassifier
    from threadpoolctl import threadpool_limits

    X, y, groups = either_or(rng, objects=60)
    scorer = BoostedScorer(trees=25, leaves=7, min_leaf=5).fit(X, y, groups=groups)
    # The same trees refitted in scikit-learn on the standardised rows and weights.
    from toolsub.models.weights import object_weights

    weight, objects = object_weights(y, groups, len(X))
    Z = scorer.scaler_.transform(X)
    model = HistGradientBoostingClassifier(max_iter=25, max_leaf_nodes=7, min_samples_leaf=5,
                                           l2_regularization=1.0, early_stopping=False,
                                           random_state=0)
    with threadpool_limits(limits=1, user_api="openmp"):     # as the scorer fits
        model.fit(Z, y, sample_weight=weight * objects / 2)
    Xt = np.random.default_rng(5).uniform(-1.5, 1.5, (200, 3))
    np.testing.assert_allclose(scorer.score(Xt), model.predict_proba(scorer.scaler_.transform(
        Xt))[:, 1], rtol=1e-12, atol=1e-12)


def test_the_same_rows_give_the_same_trees_and_a_row_scores_alike_in_any_batch(rng):
    X, y, groups = either_or(rng, objects=60)
    first = BoostedScorer(trees=30).fit(X, y, groups=groups)
    second = BoostedScorer(trees=30).fit(X, y, groups=groups)
    np.testing.assert_array_equal(first.score(X), second.score(X))
    np.testing.assert_array_equal(first.score(X[:7]), first.score(X)[:7])


def test_objects_weigh_alike_however_many_views_they_have(rng):
    X, y, groups = either_or(rng, objects=80, views=1)
    once = BoostedScorer(trees=20, min_leaf=1).fit(X, y, groups=groups)
    repeats = np.where(np.arange(len(X)) % 3 == 0, 5, 1)
    more = BoostedScorer(trees=20, min_leaf=1).fit(np.repeat(X, repeats, axis=0),
                                                   np.repeat(y, repeats),
                                                   groups=np.repeat(groups, repeats))
    np.testing.assert_allclose(more.score(X), once.score(X), rtol=1e-6, atol=1e-6)
    rows = BoostedScorer(trees=20, min_leaf=1).fit(np.repeat(X, repeats, axis=0),
                                                   np.repeat(y, repeats))
    assert not np.allclose(rows.score(X), once.score(X), rtol=1e-3, atol=1e-3)


def test_it_round_trips_and_refuses_corrupt_trees(rng, tmp_path):
    X, y, groups = either_or(rng, objects=60)
    scorer = BoostedScorer(trees=15, leaves=5).fit(X, y, groups=groups)
    scorer.save(tmp_path / "scoop.npz")
    again = load_scorer(tmp_path / "scoop.npz")
    assert isinstance(again, BoostedScorer) and again.trees == 15 and again.leaves == 5
    np.testing.assert_array_equal(again.score(X), scorer.score(X))
    arrays, meta = load_npz(tmp_path / "scoop.npz")
    leaf = arrays["tree_leaf"].astype(bool)
    for name, change in (("tree_left", lambda a: np.zeros_like(a)),       # a loop back to the root
                         ("tree_feature", lambda a: a + 99),               # beyond the scaler
                         ("tree_feature", lambda a: np.where(leaf, 99, a)),  # a leaf's, too
                         ("tree_left", lambda a: a.astype(float)),         # not whole numbers
                         ("tree_value", lambda a: a[:, None]),             # not flat
                         ("tree_value", lambda a: a[:-1])):                # lengths differ
        bad = {**arrays, name: change(arrays[name])}
        save_npz(tmp_path / "bad.npz", bad, meta)
        with pytest.raises(DataFormatError, match="bad.npz"):
            load_scorer(tmp_path / "bad.npz")


@pytest.mark.parametrize("params", [{"trees": 0}, {"trees": 2.5}, {"leaves": 1},
                                    {"learning_rate": 0}, {"l2": -1}, {"min_leaf": True}])
def test_bad_hyperparameters_are_refused(params, rng):
    X, y, groups = either_or(rng, objects=20)
    with pytest.raises(ValueError, match="must be"):
        BoostedScorer(**params).fit(X, y, groups=groups)


def test_one_label_alone_is_refused(rng):
    X, _, groups = either_or(rng, objects=20)
    with pytest.raises(ValueError, match="suitable and unsuitable"):
        BoostedScorer().fit(X, np.ones(len(X), dtype=int), groups=groups)
