"""The chemometric feature step and material classifier on made-up spectra (no data/ needed):
grid and meta refusals, batch = single, saving, the action table, tool models, the choice."""

import numpy as np
import pytest

from toolsub.actions import ActionTable, default_table
from toolsub.errors import DataFormatError, ToolsubError
from toolsub.features.chemometrics import ChemometricStep
from toolsub.features.step_meta import step_from_meta
from toolsub.features.steps import SCIO_WAVELENGTHS, DerivativeStep, FeatureKindError, Features
from toolsub.models import ChemometricScorer, load_scorer
from toolsub.models.chemometric import accuracies, choose_chemometric
from toolsub.modelset import ModelSet
from toolsub.toolmodel import Candidate, ModalityModel, ToolModel

W = SCIO_WAVELENGTHS
MATERIALS = ("plastic", "paper", "wood", "metal", "foam")


def readings(seed=0, objects_per_material=4, per_object=3):
    """Each material has a bump at its own wavelength; each object shifts it a little; each
    reading has its own level and gain (what SNV removes) and noise."""
    rng = np.random.default_rng(seed)
    spectra, materials, groups = [], [], []
    for m, name in enumerate(MATERIALS):
        for o in range(objects_per_material):
            centre = 780 + 60 * m + rng.normal(0, 3)
            base = 0.4 + 0.3 * np.exp(-0.5 * ((W - centre) / 20) ** 2)
            for _ in range(per_object):
                gain, level = rng.uniform(0.7, 1.3), rng.uniform(-0.1, 0.1)
                spectra.append(gain * base + level + rng.normal(0, 2e-3, len(W)))
                materials.append(name)
                groups.append(f"{name}_{o}")
    return np.array(spectra), np.array(materials), np.array(groups)


class Readings:
    def __init__(self, spectra):
        self.spectra, self.wavelengths = spectra, W


@pytest.fixture(scope="module")
def data():
    return readings()


@pytest.fixture(scope="module")
def step():
    return ChemometricStep(W, chain=("snv", "sg1"))


@pytest.fixture(scope="module")
def fitted(data, step):
    spectra, materials, groups = data
    return ChemometricScorer("hit", C=1.0).fit(step(spectra, W), groups=groups,
                                               materials=materials)


# --- the step ------------------------------------------------------------------------------

def test_step_refuses_another_grid_as_the_derivative_step_does(step, data):
    spectra = data[0][:2]
    for grid in (W + 0.5, np.arange(740.0, 1070.0)):
        with pytest.raises(FeatureKindError) as ours:
            step(spectra[:, :len(grid)], grid, source="scan.csv")
        with pytest.raises(FeatureKindError) as theirs:
            DerivativeStep(W).check_grid(grid, source="scan.csv")
        assert str(ours.value) == str(theirs.value)
    step(spectra, W + 1e-4)          # rounding in an export is within tolerance


def test_step_refuses_spectra_it_cannot_transform(step, data):
    with pytest.raises(DataFormatError, match="NaN"):
        step(np.full(len(W), np.nan), W)
    with pytest.raises(DataFormatError, match="flat spectrum"):
        step(np.full(len(W), 0.5), W)              # SNV of a flat line divides by zero


def test_one_spectrum_is_transformed_as_in_a_batch(data):
    spectra = data[0][:7]
    for chain in (("derivative",), ("snv",), ("sg1",), ("snv", "sg1"), ("snv", "sg2"),
                  ({"name": "sg0", "window": 5, "polyorder": 1}, "derivative")):
        step = ChemometricStep(W, chain=chain)
        batch = step(spectra, W).values
        assert batch.shape == (7, len(W)) and step.width() == len(W)
        for i in (0, 3, 6):
            np.testing.assert_array_equal(step(spectra[i], W).values[0], batch[i])


def test_derivative_chain_is_the_papers_input(data):
    spectra = data[0][:4]
    np.testing.assert_array_equal(ChemometricStep(W)(spectra, W).values,
                                  DerivativeStep(W)(spectra, W).values)


def test_snv_and_sg_are_what_they_say(data):
    x = data[0][:3]
    snv = ChemometricStep(W, chain=("snv",))(x, W).values
    expected = (x - x.mean(axis=1, keepdims=True)) / x.std(axis=1, keepdims=True)
    np.testing.assert_allclose(snv, expected, atol=1e-12)
    ramp = 0.002 * (W - 740) + 0.1                 # slope 0.002 per band
    sg1 = ChemometricStep(W, chain=("sg1",))(ramp, W).values[0]
    np.testing.assert_allclose(sg1[20:-20], 0.002, rtol=1e-9)


def test_kind_names_the_chain_and_meta_round_trips(step):
    assert step.kind == "spectrum-chemometric:snv+sg1(w=11,p=2)"
    again = step_from_meta(step.to_meta())
    assert isinstance(again, ChemometricStep) and again == step and again.kind == step.kind
    assert ChemometricStep(W, ("snv", "sg2")).kind != ChemometricStep(W, ("snv", "sg1")).kind


def good_meta():
    return ChemometricStep(W, chain=("snv", {"name": "sg1", "window": 7, "polyorder": 3})) \
        .to_meta()


@pytest.mark.parametrize("spoil", [
    lambda m: m.update(kind="spectrum-chemometric:snv"),            # not its chain's kind
    lambda m: m.update(kind="spectrum-chemometric"),
    lambda m: m.update(extra=1),
    lambda m: m.update(chain=[]),
    lambda m: m.update(chain=None),
    lambda m: m.update(chain="snv;rm -rf"),
    lambda m: m.update(chain=["msc"]),                              # would need a reference
    lambda m: m.update(chain=["snv"] * 9),
    lambda m: m.update(chain=[{"name": "sg1", "window": 8, "polyorder": 2}]),
    lambda m: m.update(chain=[{"name": "sg1", "window": 7, "polyorder": 7}]),
    lambda m: m.update(chain=[{"name": "sg2", "window": 7, "polyorder": 1}]),
    lambda m: m.update(chain=[{"name": "sg1", "window": True, "polyorder": 1}]),
    lambda m: m.update(chain=[{"name": "sg1", "window": 7.0, "polyorder": 2}]),
    lambda m: m.update(chain=[{"name": "sg1", "window": 10**9 + 1, "polyorder": 2}]),
    lambda m: m.update(chain=[{"name": "sg1", "window": 7, "polyorder": 2, "mode": "x"}]),
    lambda m: m.update(chain=[{"name": "snv", "window": 7}]),
    lambda m: m.update(chain=[["snv"]]),
    lambda m: m.update(wavelengths=None),
    lambda m: m.update(wavelengths="740-1070"),
    lambda m: m.update(wavelengths=[740.0]),
    lambda m: m.update(wavelengths=m["wavelengths"][::-1]),
    lambda m: m.update(wavelengths=[740.0, float("nan"), 742.0]),
    lambda m: m.update(wavelengths=[740.0, True, 742.0]),
    lambda m: m.update(wavelengths=[740.0, 741.0, 743.0, 744.0, 745.0, 746.0, 747.0]),
    lambda m: m.update(wavelengths=[740.0, 741.0, 742.0]),          # narrower than the window
])
def test_from_meta_refuses_unusable_meta(spoil):
    meta = good_meta()
    spoil(meta)
    with pytest.raises(ValueError):
        step_from_meta(meta)


def test_from_meta_refuses_what_is_not_an_object():
    for meta in (None, [], "spectrum-chemometric"):
        with pytest.raises(ValueError):
            ChemometricStep.from_meta(meta)


# --- the scorer ----------------------------------------------------------------------------

def test_classifier_learns_the_materials(data, step, fitted):
    spectra, materials, _ = data
    test_spectra, test_materials, _ = readings(seed=1, objects_per_material=2, per_object=1)
    assert fitted.materials_ == MATERIALS
    assert np.mean(np.array(fitted.predict_material(step(test_spectra, W))) ==
                   test_materials) >= 0.9


def test_suitability_is_the_mass_of_the_suitable_materials(data, step, fitted):
    X = step(data[0][::5], W)
    p = fitted.probabilities(X)
    np.testing.assert_allclose(p.sum(axis=1), 1.0)
    suits = np.array([m in default_table().suits["hit"] for m in fitted.materials_])
    np.testing.assert_allclose(fitted.score(X), p[:, suits].sum(axis=1))
    np.testing.assert_array_equal(fitted.predict(X), suits[p.argmax(axis=1)].astype(int))
    np.testing.assert_array_equal(fitted.predict(X, threshold=0.5),
                                  (fitted.score(X) >= 0.5).astype(int))


def test_another_table_gives_another_suitability(data, step):
    spectra, materials, _ = data
    table = ActionTable(actions=("stir",), materials=MATERIALS,
                        suits={"stir": frozenset({"foam"})})
    clf = ChemometricScorer("stir", table=table).fit(step(spectra, W), materials=materials)
    X = step(spectra, W)
    np.testing.assert_allclose(clf.score(X), clf.probabilities(X)[:, -1])
    assert clf.predict(X).mean() == pytest.approx(np.mean(materials == "foam"), abs=0.05)


def test_numpy_scoring_is_scikit_learns(data, step):
    from sklearn.linear_model import LogisticRegression

    spectra, materials, _ = data
    X = step(spectra, W)
    for keep in (slice(None), np.isin(materials, ["wood", "foam"])):    # 5 classes and 2
        clf = ChemometricScorer("cut", C=0.5).fit(X.rows(keep), materials=materials[keep])
        z = clf.scaler_.transform(X.values[keep])
        ref = LogisticRegression(C=0.5, max_iter=10_000).fit(
            z, [clf.materials_.index(m) for m in materials[keep]])
        np.testing.assert_allclose(clf.probabilities(X.rows(keep)), ref.predict_proba(z),
                                   atol=1e-10)


def test_scores_one_at_a_time_as_in_a_batch(data, step, fitted):
    X = step(data[0][:9], W)
    batch = fitted.score(X)
    for i in range(9):
        assert fitted.score(X.rows([i]))[0] == batch[i]


def test_seeded_fits_are_identical(data, step):
    spectra, materials, _ = data
    a = ChemometricScorer("poke", random_state=3).fit(step(spectra, W), materials=materials)
    b = ChemometricScorer("poke", random_state=3).fit(step(spectra, W), materials=materials)
    np.testing.assert_array_equal(a.coef_, b.coef_)
    np.testing.assert_array_equal(a.intercept_, b.intercept_)


def test_fit_refuses_what_it_cannot_learn(data, step):
    spectra, materials, _ = data
    X = step(spectra, W)
    with pytest.raises(ValueError, match="two materials"):
        ChemometricScorer("hit").fit(X.rows(materials == "wood"),
                                     materials=materials[materials == "wood"])
    with pytest.raises(ValueError, match="not in the action table"):
        ChemometricScorer("hit").fit(X, materials=np.where(materials == "wood", "glass",
                                                           materials))
    with pytest.raises(ValueError, match="disagrees"):
        ChemometricScorer("hit").fit(X, np.zeros(len(X)), materials=materials)
    with pytest.raises(ValueError, match="C must be"):
        ChemometricScorer("hit", C=0).fit(X, materials=materials)
    with pytest.raises(FeatureKindError):
        ChemometricScorer("hit", feature_kind=X.kind).fit(
            Features("spectrum-derivative", X.values), materials=materials)


def test_a_scorer_refuses_features_of_another_chain(data, fitted):
    other = ChemometricStep(W, chain=("snv", "sg2"))
    with pytest.raises(FeatureKindError):
        fitted.score(other(data[0][:2], W))
    with pytest.raises(ToolsubError):
        ModalityModel(fitted, other)


def test_save_load_round_trip_scores_the_same(data, step, fitted, tmp_path):
    X = step(data[0], W)
    fitted.save(tmp_path / "hit.npz")
    again = load_scorer(tmp_path / "hit.npz")
    assert isinstance(again, ChemometricScorer) and again.materials_ == fitted.materials_
    assert again.feature_kind_ == step.kind and again.C == 1.0
    np.testing.assert_array_equal(again.score(X), fitted.score(X))
    assert again.predict_material(X) == fitted.predict_material(X)
    with np.load(tmp_path / "hit.npz", allow_pickle=False) as stored:   # arrays only
        assert {"coef", "intercept", "scaler_mean", "scaler_scale"} <= set(stored.files)


@pytest.mark.parametrize("spoil", [
    lambda a, m: a.update(coef=a["coef"][:, :-1]),
    lambda a, m: a.update(intercept=a["intercept"][:-1]),
    lambda a, m: a.update(coef=np.full_like(a["coef"], np.nan)),
    lambda a, m: m.update(materials="plastic"),
    lambda a, m: m.update(materials=m["materials"][:-1]),
    lambda a, m: m.update(materials=["wood"] * len(m["materials"])),
    lambda a, m: m.update(suits=[1] * len(m["suits"])),
    lambda a, m: m.update(suits=m["suits"][:-1]),
    lambda a, m: m.pop("action_"),
    lambda a, m: m.update(params={**m["params"], "evil": 1}),
])
def test_load_refuses_a_spoiled_file(fitted, tmp_path, spoil):
    from toolsub.io.npz_store import load_npz, save_npz

    fitted.save(tmp_path / "good.npz")
    arrays, meta = load_npz(tmp_path / "good.npz")
    spoil(arrays, meta)
    save_npz(tmp_path / "bad.npz", arrays, meta)
    with pytest.raises(DataFormatError):
        load_scorer(tmp_path / "bad.npz")


# --- tool models ---------------------------------------------------------------------------

def test_tool_model_scores_candidates_with_spectra_and_round_trips(data, step, fitted,
                                                                   tmp_path):
    spectra = data[0]
    model = ToolModel("hit", material=ModalityModel(fitted, step))
    candidates = [Candidate(f"tool{i}", spectrum=spectra[i], wavelengths=W)
                  for i in range(0, len(spectra), 6)]
    scores = model.score(candidates)
    np.testing.assert_array_equal(scores.material, fitted.score(step(spectra[::6], W)))
    assert scores.basis[0] == "material only" or np.isnan(scores.shape).all()
    with pytest.raises(FeatureKindError):
        model.score([Candidate("shifted", spectrum=spectra[0], wavelengths=W + 2)])
    folder = ModelSet([model], name="chemo").save(tmp_path / "set")
    again = ModelSet.load(folder)["hit"]
    assert again.material.step == step
    np.testing.assert_array_equal(again.score(candidates).material, scores.material)


# --- the choice ----------------------------------------------------------------------------

def test_choice_reports_every_candidate_and_picks_the_best(data):
    spectra, materials, groups = data
    chains = (("derivative",), ("snv", "sg1"))
    best, table = choose_chemometric(Readings(spectra), materials, groups, chains,
                                     (0.1, 10.0), folds=3, seed=0)
    assert list(table["chain"]) == ["derivative", "derivative", "snv+sg1(w=11,p=2)",
                                    "snv+sg1(w=11,p=2)"]
    assert list(table["C"]) == [0.1, 10.0, 0.1, 10.0]
    actions = default_table().actions
    np.testing.assert_allclose(table["suitability_accuracy"],
                               table[[f"suitability_{a}" for a in actions]].mean(axis=1))
    assert best["suitability_accuracy"] == table["suitability_accuracy"].max()
    assert best["chain_entries"] in chains and best["C"] in (0.1, 10.0)
    again, same = choose_chemometric(Readings(spectra), materials, groups, chains,
                                     (0.1, 10.0), folds=3, seed=0)
    assert again["chain"] == best["chain"] and again["C"] == best["C"]
    np.testing.assert_array_equal(same["material_accuracy"], table["material_accuracy"])


def test_accuracies_follow_the_table():
    r = accuracies(["wood", "foam", "metal"], ["metal", "foam", "plastic"])
    assert r["material_accuracy"] == pytest.approx(1 / 3)
    # wood for metal differs on poke only; metal for plastic on flip, hit and rake.
    assert [r[f"suitability_{a}"] for a in default_table().actions] == \
        pytest.approx([1, 2 / 3, 2 / 3, 2 / 3, 2 / 3, 1])
    assert r["suitability_accuracy"] == pytest.approx(np.mean([1, 2 / 3, 2 / 3, 2 / 3, 2 / 3, 1]))


def test_estimator_contract():
    import sklearn.base

    from toolsub.models import NotFittedError

    clf = ChemometricScorer("hit", C=3.0, random_state=2)
    assert sklearn.base.clone(clf).get_params() == clf.get_params()
    assert not hasattr(clf, "classes_")
    with pytest.raises(NotFittedError):
        clf.score(np.zeros((1, len(W))))
