"""Scorers on small made-up problems that a correct implementation learns and a broken one
cannot (labels that follow the data), plus their saving, loading and numpy scoring."""

from dataclasses import replace

import numpy as np
import pytest

from toolsub.errors import DataFormatError, ToolsubError
from toolsub.models import (MATERIAL_MULTICLASS, SHAPE_DUAL, SHAPE_SIMPLE, DualScorer,
                            NotFittedError, Schedule, load_scorer)
from toolsub.models.pairs import draw_pairs
from toolsub.models.simple import MulticlassScorer, SimpleScorer

TOY_SCHEDULES = {"fast": Schedule(epochs=80, batch_size=50, learning_rate=1e-2,
                                  validation_fraction=0.25, patience=15),
                 "paper": Schedule(epochs=25, batch_size=50, learning_rate=1e-2)}
TOY_DUAL = replace(SHAPE_DUAL, hidden=(16, 8), pairs_per_epoch=400, schedules=TOY_SCHEDULES,
                   dropout=0.1)
TOY_SIMPLE = replace(SHAPE_SIMPLE, hidden=(16, 8), schedules=TOY_SCHEDULES, dropout=0.1)
TOY_MULTICLASS = replace(MATERIAL_MULTICLASS, hidden=(16, 8), schedules=TOY_SCHEDULES,
                         dropout=0.1)


def toy_tools(rng, centres, n_objects=60, per_object=2):
    """Suitable tools sit around one centre, unsuitable ones around three others; each object
    has a few noisy rows (like several scans of one tool)."""
    d = centres.shape[1]
    kinds = rng.integers(0, 4, n_objects)
    kinds[:n_objects // 3] = 0
    X, y, groups = [], [], []
    for obj, kind in enumerate(kinds):
        base = centres[kind] + rng.normal(scale=0.7, size=d)
        for _ in range(per_object):
            X.append(base + rng.normal(scale=0.3, size=d))
            y.append(int(kind == 0))
            groups.append(f"object_{obj}")
    return np.array(X), np.array(y), np.array(groups)


@pytest.fixture(scope="module")
def toy():
    rng = np.random.default_rng(42)
    centres = rng.normal(scale=3.0, size=(4, 12))
    X, y, groups = toy_tools(rng, centres)
    X_test, y_test, _ = toy_tools(np.random.default_rng(7), centres, n_objects=40, per_object=1)
    return X, y, groups, X_test, y_test


@pytest.fixture(scope="module")
def fitted_dual(toy):
    X, y, groups, _, _ = toy
    return DualScorer(TOY_DUAL, random_state=3).fit(X, y, groups=groups)


# --- pairs ---------------------------------------------------------------------------------

def test_paper_pairs_are_balanced_and_follow_the_paper():
    labels = np.array([1, 1, 1, 0, 0, 1, 0, 1])
    pairs, targets = draw_pairs(labels, 1000, np.random.default_rng(0))
    assert targets.mean() == 0.5 and (pairs[:, 0] != pairs[:, 1]).all()
    both = (labels[pairs[:, 0]] == 1) & (labels[pairs[:, 1]] == 1)
    np.testing.assert_array_equal(targets == 1, both)
    negatives = pairs[targets == 0]
    assert ((labels[negatives[:, 0]] == 0) & (labels[negatives[:, 1]] == 0)).any()


def test_same_label_pairs_count_two_unsuitable_tools_as_positive():
    labels = np.array([1, 1, 1, 0, 0, 1, 0, 1])
    pairs, targets = draw_pairs(labels, 1000, np.random.default_rng(0), "same-label")
    same = labels[pairs[:, 0]] == labels[pairs[:, 1]]
    np.testing.assert_array_equal(targets == 1, same)
    assert ((labels[pairs[targets == 1, 0]] == 0)).any()


def test_pairs_are_seeded_and_need_both_classes():
    labels = np.array([1, 1, 0, 0, 1])
    a = draw_pairs(labels, 100, np.random.default_rng(5))
    b = draw_pairs(labels, 100, np.random.default_rng(5))
    np.testing.assert_array_equal(a[0], b[0])
    with pytest.raises(ValueError, match="at least 2 suitable"):
        draw_pairs(np.array([1, 0, 0]), 10, np.random.default_rng(0))
    with pytest.raises(ValueError, match="pairing"):
        draw_pairs(labels, 10, np.random.default_rng(0), "random")


def test_object_split_keeps_objects_whole():
    from toolsub.models.training import object_split

    groups = np.repeat(np.arange(20), 3)
    labels = np.repeat(np.arange(20) % 2, 3)
    train, val = object_split(groups, 0.25, np.random.default_rng(0), labels=labels)
    assert not set(groups[train]) & set(groups[val])
    assert len(train) + len(val) == 60 and set(labels[val]) == {0, 1}


# --- the dual network ----------------------------------------------------------------------

@pytest.mark.slow
def test_dual_scorer_learns_the_toy_problem(toy, fitted_dual):
    _, _, _, X_test, y_test = toy
    scores = fitted_dual.score(X_test)
    assert scores.shape == (40,) and ((scores >= 0) & (scores <= 1)).all()
    assert (fitted_dual.predict(X_test) == (y_test == 1)).mean() >= 0.9
    assert fitted_dual.anchor_.shape == (8,)
    assert fitted_dual.history_.best_epoch < len(fitted_dual.history_.train_loss)


@pytest.mark.slow
def test_dual_scorer_cannot_learn_shuffled_labels(toy):
    X, y, groups, X_test, y_test = toy
    shuffled = np.random.default_rng(0).permutation(y)
    scorer = DualScorer(replace(TOY_DUAL, schedules={"paper": TOY_SCHEDULES["paper"]}),
                        schedule="paper", random_state=3).fit(X, shuffled, groups=groups)
    assert (scorer.predict(X_test) == (y_test == 1)).mean() < 0.85


@pytest.mark.slow
def test_same_seed_same_scores_other_seed_other_weights(toy, fitted_dual):
    X, y, groups, X_test, _ = toy
    again = DualScorer(TOY_DUAL, random_state=3).fit(X, y, groups=groups)
    np.testing.assert_array_equal(again.score(X_test), fitted_dual.score(X_test))
    other = DualScorer(TOY_DUAL, random_state=4).fit(X, y, groups=groups)
    assert not np.array_equal(other.score(X_test), fitted_dual.score(X_test))


@pytest.mark.slow
def test_numpy_scores_equal_keras(toy, fitted_dual):
    import keras

    _, _, _, X_test, _ = toy
    dual, base = fitted_dual.to_keras()
    scaled = fitted_dual.scaler_.transform(X_test).astype(np.float32)
    embedded = np.asarray(base(scaled, training=False))
    np.testing.assert_allclose(embedded, fitted_dual.embed(X_test), atol=1e-5)
    head = dual.get_layer("head_model")
    anchor = np.repeat(fitted_dual.anchor_[None, :], len(X_test), axis=0)
    keras_scores = np.asarray(head(keras.ops.square(anchor - embedded)))[:, 0]
    np.testing.assert_allclose(keras_scores, fitted_dual.score(X_test), atol=1e-5)


@pytest.mark.slow
def test_keras_model_saves_to_keras_format(tmp_path, fitted_dual, toy):
    import keras

    dual, _ = fitted_dual.to_keras()
    dual.save(tmp_path / "dual.keras")
    again = keras.saving.load_model(tmp_path / "dual.keras")
    x = fitted_dual.scaler_.transform(toy[3][:5]).astype(np.float32)
    np.testing.assert_allclose(np.asarray(again([x, x[::-1]])), np.asarray(dual([x, x[::-1]])),
                               atol=1e-6)


@pytest.mark.slow
def test_save_and_load_round_trip(tmp_path, fitted_dual, toy):
    path = tmp_path / "cut.npz"
    fitted_dual.save(path)
    for loaded in (DualScorer.load(path), load_scorer(path)):
        np.testing.assert_array_equal(loaded.score(toy[3]), fitted_dual.score(toy[3]))
        assert loaded.config == fitted_dual.config
        assert loaded.history_ == fitted_dual.history_  # losses per epoch survive too
    with pytest.raises(DataFormatError, match="holds a 'dual' scorer"):
        SimpleScorer.load(path)
    (tmp_path / "bad.npz").write_bytes(path.read_bytes()[:200])
    with pytest.raises(DataFormatError, match="bad.npz"):
        load_scorer(tmp_path / "bad.npz")


@pytest.mark.slow
def test_unfitted_and_bad_input(fitted_dual):
    with pytest.raises(NotFittedError):
        DualScorer(TOY_DUAL).score(np.zeros((2, 12)))
    with pytest.raises(ValueError, match=r"expected \(n, 12\)"):
        fitted_dual.score(np.zeros((2, 5)))
    with pytest.raises(ValueError, match="NaN"):
        fitted_dual.score(np.full((1, 12), np.nan))


# --- built from arrays ----------------------------------------------------------------------

def network_arrays(scorer: DualScorer) -> dict:
    """The arguments of DualScorer.from_arrays that rebuild ``scorer``."""
    return {"config": scorer.config, "scaler": scorer.scaler_,
            "base_kernels": list(scorer.base_.kernels), "base_biases": list(scorer.base_.biases),
            "head_kernel": scorer.head_kernel_, "head_bias": scorer.head_bias_,
            "anchor_embeddings": scorer.anchor_embeddings_}


@pytest.mark.slow
def test_dual_scorer_from_arrays_scores_as_the_original(fitted_dual, toy, tmp_path):
    built = DualScorer.from_arrays(**network_arrays(fitted_dual), random_state=3)
    np.testing.assert_array_equal(built.score(toy[3]), fitted_dual.score(toy[3]))
    np.testing.assert_array_equal(built.anchor_, fitted_dual.anchor_)
    assert built.get_params() == fitted_dual.get_params()
    keras_column = {**network_arrays(fitted_dual), "head_kernel": fitted_dual.head_kernel_[:, None]}
    np.testing.assert_array_equal(DualScorer.from_arrays(**keras_column).score(toy[3]),
                                  fitted_dual.score(toy[3]))
    built.save(tmp_path / "built.npz")
    np.testing.assert_array_equal(load_scorer(tmp_path / "built.npz").score(toy[3]),
                                  fitted_dual.score(toy[3]))


def _with(arrays: dict, **changes) -> dict:
    return {**arrays, **changes}


def _spoilt_kernel(kernels, value):
    first = np.array(kernels[0], copy=True)
    first[0, 0] = value
    return [first, *kernels[1:]]


def _zero_scale(scaler):
    return replace(scaler, scale=np.where(np.arange(12) == 4, 0.0, scaler.scale))


# (what goes wrong, the message that says so, the spoilt arguments)
BAD_ARRAYS = [
    ("one layer", "layer widths", lambda a: _with(a, base_kernels=a["base_kernels"][:1],
                                                  base_biases=a["base_biases"][:1])),
    ("a bias short", "kernels but", lambda a: _with(a, base_biases=a["base_biases"][:1])),
    ("no chain", "does not take 12 inputs",
     lambda a: _with(a, base_kernels=[a["base_kernels"][0][:5], *a["base_kernels"][1:]])),
    ("short head", "head or the anchor", lambda a: _with(a, head_kernel=a["head_kernel"][:3])),
    ("two biases", "head or the anchor", lambda a: _with(a, head_bias=np.zeros(2))),
    ("no anchor", "anchor embeddings must be",
     lambda a: _with(a, anchor_embeddings=np.zeros((0, 8)))),
    ("NaN weight", "NaN or infinite",
     lambda a: _with(a, base_kernels=_spoilt_kernel(a["base_kernels"], np.nan))),
    ("infinite anchor", "NaN or infinite",
     lambda a: _with(a, anchor_embeddings=np.full((2, 8), np.inf))),
    ("zero scale", "zero or negative scale", lambda a: _with(a, scaler=_zero_scale(a["scaler"]))),
    ("short scale", "one mean and one scale",
     lambda a: _with(a, scaler=replace(a["scaler"], scale=a["scaler"].scale[:3]))),
    ("tuple scaler", "must be a Standardiser",
     lambda a: _with(a, scaler=(a["scaler"].mean, a["scaler"].scale))),
    ("text head", "not numeric", lambda a: _with(a, head_kernel=np.array(["x"] * 8))),
]


@pytest.mark.parametrize("message, spoil", [pytest.param(m, f, id=i) for i, m, f in BAD_ARRAYS])
@pytest.mark.slow
def test_from_arrays_refuses_arrays_it_cannot_score_with(fitted_dual, message, spoil):
    arrays = spoil(network_arrays(fitted_dual))
    with pytest.raises(DataFormatError, match=f"weights.h5: .*{message}"):
        DualScorer.from_arrays(**arrays, source="weights.h5")
    with pytest.raises(ToolsubError, match="<input>"):
        DualScorer.from_arrays(**arrays)


# --- baselines -----------------------------------------------------------------------------

@pytest.mark.slow
def test_simple_scorer_learns_and_round_trips(tmp_path, toy):
    X, y, groups, X_test, y_test = toy
    scorer = SimpleScorer(TOY_SIMPLE, random_state=1).fit(X, y, groups=groups)
    assert (scorer.predict(X_test) == (y_test == 1)).mean() >= 0.9
    scorer.save(tmp_path / "s.npz")
    np.testing.assert_array_equal(load_scorer(tmp_path / "s.npz").score(X_test),
                                  scorer.score(X_test))


@pytest.mark.slow
def test_multiclass_scorer_scores_the_mass_of_suitable_materials(tmp_path):
    rng = np.random.default_rng(0)
    materials = ["plastic", "paper", "wood", "metal", "foam"]
    centres = rng.normal(scale=3.0, size=(5, 10))
    labels = rng.integers(0, 5, 300)
    X = centres[labels] + rng.normal(scale=0.5, size=(300, 10))
    names = [materials[i] for i in labels]
    suits = np.isin(names, ["wood", "metal"]).astype(int)
    clf = MulticlassScorer("hit", TOY_MULTICLASS, random_state=0).fit(
        X[:200], suits[:200], materials=names[:200])
    assert (np.array(clf.predict_material(X[200:])) == np.array(names[200:])).mean() >= 0.9
    probs = clf.probabilities(X[200:])
    np.testing.assert_allclose(probs.sum(axis=1), 1, atol=1e-9)
    hit = [clf.materials_.index(m) for m in ("wood", "metal")]
    np.testing.assert_allclose(clf.score(X[200:]), probs[:, hit].sum(axis=1))
    truth = np.isin(np.array(names[200:]), ["wood", "metal"])
    assert (clf.predict(X[200:]) == truth).mean() >= 0.9
    clf.save(tmp_path / "m.npz")
    again = load_scorer(tmp_path / "m.npz")
    assert again.action == again.action_ == "hit"
    np.testing.assert_array_equal(again.score(X[200:]), clf.score(X[200:]))
    with pytest.raises(ValueError, match="not in the action table"):
        MulticlassScorer("hit", TOY_MULTICLASS).fit(X[:10], None, materials=["glass"] * 10)
    with pytest.raises(ValueError, match="y disagrees"):
        MulticlassScorer("hit", TOY_MULTICLASS).fit(X[:10], 1 - suits[:10],
                                                    materials=names[:10])


# --- options the training-fidelity ablation measures -----------------------------------------

@pytest.mark.slow
def test_redrawn_pairs_train_another_network_from_the_same_seed(toy, fitted_dual):
    X, y, groups, X_test, y_test = toy
    redrawn = DualScorer(replace(TOY_DUAL, redraw_pairs=True), random_state=3).fit(
        X, y, groups=groups)
    again = DualScorer(replace(TOY_DUAL, redraw_pairs=True), random_state=3).fit(
        X, y, groups=groups)
    np.testing.assert_array_equal(redrawn.score(X_test), again.score(X_test))
    assert not np.allclose(redrawn.score(X_test), fitted_dual.score(X_test))
    assert ((redrawn.score(X_test) >= 0.5) == y_test).mean() > 0.8     # it still learns
    with pytest.raises(ValueError, match="pairs_per_epoch"):
        replace(TOY_DUAL, pairs_per_epoch=1)


@pytest.mark.slow
def test_monte_carlo_dropout_averages_stochastic_passes(toy, fitted_dual):
    _, _, _, X_test, _ = toy
    plain = fitted_dual.score(X_test)
    mc = fitted_dual.suitability_with_dropout(X_test, passes=40, seed=1)
    np.testing.assert_array_equal(mc, fitted_dual.suitability_with_dropout(X_test, 40, 1))
    assert ((mc >= 0) & (mc <= 1)).all() and not np.allclose(mc, plain)
    assert np.corrcoef(mc, plain)[0, 1] > 0.9
    # With the dropout rate at zero the passes are the plain network.
    stack = fitted_dual.base_
    scaled = fitted_dual.scaler_.transform(np.asarray(X_test))
    np.testing.assert_array_equal(stack.with_dropout(scaled, 0.0, np.random.default_rng(0)),
                                  stack(scaled))
