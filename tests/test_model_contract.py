"""The model layer's contracts: scikit-learn estimators, immutable configs, and both distances
and pairings actually trained (the first layer's formulations: tests/test_row_network.py)."""

from dataclasses import replace

import numpy as np
import pytest
import sklearn.base
import sklearn.exceptions
import sklearn.utils.validation
from sklearn.model_selection import GroupKFold, cross_val_score

from toolsub.errors import ToolsubError
from toolsub.features.steps import FeatureKindError, Features
from toolsub.models import (MATERIAL_DUAL, SHAPE_DUAL, DualScorer, Schedule, SimpleScorer,
                            SuperquadricNeighbourVoteScorer, load_scorer)
from toolsub.models.config import (Schedules, UnknownScheduleError, config_from_dict,
                                   config_to_dict)
from toolsub.models.simple import MulticlassScorer
from test_models import TOY_DUAL, TOY_SCHEDULES, TOY_SIMPLE, toy_tools

FAST_TOY = {"fast": Schedule(epochs=30, batch_size=50, learning_rate=1e-2,
                             validation_fraction=0.25, patience=10)}


@pytest.fixture(scope="module")
def toy():
    rng = np.random.default_rng(11)
    centres = rng.normal(scale=3.0, size=(4, 12))
    X, y, groups = toy_tools(rng, centres)
    X_test, y_test, _ = toy_tools(np.random.default_rng(12), centres, n_objects=40,
                                  per_object=1)
    return X, y, groups, X_test, y_test


# --- configs -----------------------------------------------------------------------------

def test_configs_are_hashable_and_immutable():
    assert hash(SHAPE_DUAL) == hash(replace(SHAPE_DUAL))
    assert len({SHAPE_DUAL, MATERIAL_DUAL, replace(SHAPE_DUAL)}) == 2
    with pytest.raises(TypeError):
        SHAPE_DUAL.schedules["fast"] = Schedule(1, 1, 1.0)  # type: ignore[index]
    with pytest.raises(AttributeError):
        SHAPE_DUAL.schedules._items = ()
    assert isinstance(replace(SHAPE_DUAL, hidden=[4, 2]).hidden, tuple)


@pytest.mark.slow
def test_unknown_schedule_lists_the_known_ones():
    with pytest.raises(UnknownScheduleError, match="'paper', 'fast', 'scaled'") as info:
        SHAPE_DUAL.schedules["slow"]
    assert isinstance(info.value, ToolsubError)
    X, y, groups = toy_tools(np.random.default_rng(0), np.eye(4, 12) * 3)
    with pytest.raises(UnknownScheduleError, match="slow"):
        DualScorer(TOY_DUAL, schedule="slow").fit(X, y, groups=groups)


def test_saved_config_records_its_class():
    data = config_to_dict(MATERIAL_DUAL)
    assert data["class"] == "DualConfig"
    assert config_from_dict(data) == MATERIAL_DUAL
    assert config_from_dict(config_to_dict(TOY_SIMPLE)) == TOY_SIMPLE
    with pytest.raises(ValueError, match="config class"):
        config_from_dict({**data, "class": "Mystery"})
    assert Schedules(TOY_SCHEDULES) == TOY_SCHEDULES


# --- scikit-learn --------------------------------------------------------------------------

@pytest.mark.parametrize("scorer", [DualScorer(TOY_DUAL, random_state=5),
                                    SimpleScorer(TOY_SIMPLE, random_state=2),
                                    SuperquadricNeighbourVoteScorer(k=3),
                                    MulticlassScorer("hit")])
def test_get_params_set_params_and_clone(scorer):
    params = scorer.get_params()
    twin = sklearn.base.clone(scorer)
    assert type(twin) is type(scorer) and twin.get_params() == params
    twin.set_params(random_state=99)
    assert twin.random_state == 99 and scorer.get_params()["random_state"] == \
        params["random_state"]
    assert sklearn.base.is_classifier(scorer)


def test_cross_validation_by_object_works(toy):
    X, y, groups, _, _ = toy
    accuracies = cross_val_score(SuperquadricNeighbourVoteScorer(k=5), X, y, groups=groups,
                                 cv=GroupKFold(n_splits=3), scoring="accuracy")
    assert accuracies.shape == (3,) and (accuracies > 0.8).all()
    auc = cross_val_score(SuperquadricNeighbourVoteScorer(k=5), X, y, groups=groups,
                          cv=GroupKFold(n_splits=3), scoring="roc_auc")
    assert (auc > 0.8).all()


def test_score_is_suitability_and_accuracy_is_its_own_method(toy):
    X, y, _, X_test, _ = toy
    scorer = SuperquadricNeighbourVoteScorer(k=3).fit(X, y)
    np.testing.assert_array_equal(scorer.score(X_test), scorer.suitability(X_test))
    assert scorer.accuracy(X, y) == np.mean(scorer.predict(X) == y)
    assert scorer.accuracy(X, y, sample_weight=y) == np.mean(scorer.predict(X)[y == 1] == 1)
    with pytest.raises(TypeError):
        scorer.score(X, y)


@pytest.mark.parametrize("unfitted", [DualScorer(TOY_DUAL), SimpleScorer(TOY_SIMPLE),
                                      SuperquadricNeighbourVoteScorer(), MulticlassScorer("hit")])
def test_an_unfitted_scorer_has_no_classes(unfitted):
    # scikit-learn reads classes_ as a sign of a fitted estimator.
    assert not hasattr(unfitted, "classes_")
    with pytest.raises(sklearn.exceptions.NotFittedError):
        sklearn.utils.validation.check_is_fitted(unfitted)


def test_fitting_and_loading_set_classes(toy, tmp_path):
    X, y, _, _, _ = toy
    scorer = SuperquadricNeighbourVoteScorer(k=3).fit(X, y)
    np.testing.assert_array_equal(scorer.classes_, [0, 1])
    sklearn.utils.validation.check_is_fitted(scorer)
    scorer.save(tmp_path / "sq.npz")
    np.testing.assert_array_equal(load_scorer(tmp_path / "sq.npz").classes_, [0, 1])
    refused = SuperquadricNeighbourVoteScorer()
    with pytest.raises(ValueError):
        refused.fit(X, y * 2)
    assert not hasattr(refused, "classes_")  # a refused fit leaves it unfitted


def test_y_is_suitability_for_every_scorer(toy):
    X, y, groups, _, _ = toy
    with pytest.raises(ValueError, match="0/1 suitability"):
        SuperquadricNeighbourVoteScorer().fit(X, np.where(y == 1, "good", "bad"))
    with pytest.raises(ValueError, match="0/1 suitability"):
        SimpleScorer(TOY_SIMPLE).fit(X, y * 2)


def test_fitted_feature_kind_is_enforced_and_saved(toy, tmp_path):
    X, y, groups, X_test, _ = toy
    scorer = SuperquadricNeighbourVoteScorer(k=3).fit(Features("superquadric", X), y)
    assert scorer.feature_kind_ == "superquadric"
    with pytest.raises(FeatureKindError):
        scorer.score(X_test)
    scorer.save(tmp_path / "sq.npz")
    again = load_scorer(tmp_path / "sq.npz")
    np.testing.assert_array_equal(again.score(Features("superquadric", X_test)),
                                  scorer.score(Features("superquadric", X_test)))
    with pytest.raises(FeatureKindError):
        SuperquadricNeighbourVoteScorer(feature_kind="esf").fit(Features("superquadric", X), y)


@pytest.mark.parametrize("variant", [
    replace(TOY_DUAL, distance="absolute", schedules=FAST_TOY),     # the material network
    replace(TOY_DUAL, pairing="same-label", schedules=FAST_TOY),    # the released shape script
])
@pytest.mark.slow
def test_material_distance_and_same_label_pairing_train(toy, variant):
    X, y, groups, X_test, y_test = toy
    scorer = DualScorer(variant, random_state=0).fit(X, y, groups=groups)
    assert (scorer.predict(X_test) == y_test).mean() >= 0.85
    shuffled = np.random.default_rng(1).permutation(y)
    chance = DualScorer(variant, random_state=0).fit(X, shuffled, groups=groups)
    assert (chance.predict(X_test) == y_test).mean() < 0.85
