"""The linear scorer (toolsub.models.linear): logistic regression that weighs every object and
both labels alike, saved without pickle."""

import numpy as np
import pytest

from toolsub.errors import DataFormatError
from toolsub.io.npz_store import load_npz, save_npz
from toolsub.models import load_scorer
from toolsub.models.linear import LinearScorer


def toy(rng, objects=40, views=4):
    """Objects whose first feature decides suitability; each with a few noisy views."""
    labels = (np.arange(objects) % 4 == 0).astype(int)            # a quarter suitable
    centres = np.column_stack([labels * 2.0 - 1.0, rng.normal(size=objects)])
    rows = np.repeat(centres, views, axis=0) + rng.normal(0, 0.3, (objects * views, 2))
    return rows, np.repeat(labels, views), np.repeat(np.arange(objects), views)


def test_it_learns_which_feature_speaks_for_the_action(rng):
    X, y, groups = toy(rng)
    scorer = LinearScorer().fit(X, y, groups=groups)
    scores = scorer.score(X)
    assert ((scores > 0.5) == y).mean() > 0.95
    weights = scorer.weights()
    assert weights[0] > 1.0 and abs(weights[1]) < 0.5 * weights[0]


def test_objects_weigh_alike_however_many_views_they_have(rng):
    X, y, groups = toy(rng, objects=20, views=1)
    once = LinearScorer().fit(X, y, groups=groups)
    # Some objects given many more rows (the same row repeated): the same model, because an
    # object's rows share its weight (in the fit and in the standardisation).
    repeats = np.where(np.arange(len(X)) % 3 == 0, 7, 1)
    more = LinearScorer().fit(np.repeat(X, repeats, axis=0), np.repeat(y, repeats),
                              groups=np.repeat(groups, repeats))
    np.testing.assert_allclose(more.coef_, once.coef_, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(more.score(X), once.score(X), rtol=1e-4, atol=1e-6)
    # Without the groups each row is an object of its own, and the repeated ones count more.
    rows = LinearScorer().fit(np.repeat(X, repeats, axis=0), np.repeat(y, repeats))
    assert not np.allclose(rows.coef_, once.coef_, rtol=1e-3)


def test_it_round_trips_and_refuses_a_corrupt_file(rng, tmp_path):
    X, y, groups = toy(rng)
    scorer = LinearScorer(C=0.5).fit(X, y, groups=groups)
    scorer.save(tmp_path / "cut.npz")
    again = load_scorer(tmp_path / "cut.npz")
    assert isinstance(again, LinearScorer) and again.C == 0.5
    np.testing.assert_array_equal(again.score(X), scorer.score(X))
    arrays, meta = load_npz(tmp_path / "cut.npz")
    arrays["coef"] = arrays["coef"][:1]
    save_npz(tmp_path / "bad.npz", arrays, meta)
    with pytest.raises(DataFormatError, match="bad.npz"):
        load_scorer(tmp_path / "bad.npz")


@pytest.mark.parametrize("C", [0, -1.0, "1", True, 1e9])
def test_a_bad_regularisation_is_refused(C, rng):
    X, y, groups = toy(rng)
    with pytest.raises(ValueError, match="C must be"):
        LinearScorer(C=C).fit(X, y, groups=groups)


def test_one_label_alone_is_refused(rng):
    X, _, groups = toy(rng)
    with pytest.raises(ValueError, match="suitable and unsuitable"):
        LinearScorer().fit(X, np.ones(len(X), dtype=int), groups=groups)
