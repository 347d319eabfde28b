"""The authors' released networks as scorers and as tool models (needs data/)."""

import subprocess
import sys

import numpy as np
import pytest

from toolsub import datasets, published
from toolsub.actions import ACTIONS, suitable_materials
from toolsub.features.spectra import first_derivative
from toolsub.features.steps import FeatureKindError, Features
from toolsub.models import DualScorer, load_scorer

pytestmark = pytest.mark.data


@pytest.mark.parametrize("action", ACTIONS)
def test_published_shape_scorer_reproduces_anchor_and_hand_computed_scores(action):
    scorer = published.load("shape", action)
    examples = Features("esf", datasets.shape_anchor_examples(action).features)
    np.testing.assert_allclose(scorer.embed(examples), scorer.anchor_embeddings_, atol=1e-5)

    test = datasets.shape_test(action)
    scores = scorer.score(Features("esf", test.features))
    for i in (0, 7, 13, 21, 29):  # by hand, from the released arrays
        h = (test.features[i] - scorer.scaler_.mean) / scorer.scaler_.scale
        for kernel, bias in zip(scorer.base_.kernels, scorer.base_.biases):
            h = np.tanh(h @ kernel.astype(np.float64) + bias)
        anchor = scorer.anchor_embeddings_.astype(np.float64).mean(axis=0)
        z = ((anchor - h) ** 2) @ scorer.head_kernel_ + scorer.head_bias_[0]
        assert scores[i] == pytest.approx(1 / (1 + np.exp(-z)), abs=1e-5)


def material_cells(scheme: str) -> tuple[int, int]:
    """Correct (action, reading) cells of the released material networks on the 58 readings."""
    scans = datasets.material_test()
    x = Features("spectrum-derivative",
                 first_derivative(scans.spectra, scans.wavelengths, scheme=scheme))
    correct = sum(int((published.load("material", a).predict(x) ==
                       np.isin(scans.materials, list(suitable_materials(a)))).sum())
                  for a in ACTIONS)
    return correct, len(ACTIONS) * len(scans)


def test_published_accuracy_is_the_authors():
    shape = [np.mean(published.load("shape", a).predict(
        Features("esf", datasets.shape_test(a).features)) == datasets.shape_test(a).labels)
        for a in ACTIONS]
    assert np.mean(shape) == pytest.approx(0.794, abs=0.001)
    # The authors' forward-difference derivative: 296 of 348 cells = 0.851.
    assert material_cells("forward") == (296, 348)


def test_central_differences_are_not_what_the_released_networks_expect():
    correct, total = material_cells("central")
    assert correct != 296 and correct / total == pytest.approx(0.848, abs=0.001)


@pytest.mark.parametrize("action", ACTIONS)
def test_released_scalers_bear_the_forward_derivative(action):
    # A repeated last band gives the last two features identical statistics, bit for bit.
    scaler = published.load("material", action).scaler_
    assert scaler.mean[-1] == scaler.mean[-2] and scaler.scale[-1] == scaler.scale[-2]
    # And the derivative of real readings, standardised, sits where the training data did.
    scans = datasets.material_test()
    z = scaler.transform(first_derivative(scans.spectra, scans.wavelengths))
    assert np.median(np.abs(z.mean(axis=0))) < 1.5
    assert np.median(z.std(axis=0)) == pytest.approx(1.0, rel=0.7)


def test_raw_spectra_cannot_reach_a_material_network():
    scorer = published.load("material", "hit")
    spectra = datasets.material_test().spectra
    with pytest.raises(FeatureKindError, match="spectrum-derivative"):
        scorer.score(spectra)
    with pytest.raises(FeatureKindError, match="not 'esf'"):
        scorer.score(Features("esf", spectra))


def test_published_scorer_saves_and_loads(tmp_path):
    scorer = published.load("material", "poke")
    scorer.save(tmp_path / "poke.npz")
    x = Features("spectrum-derivative", np.random.default_rng(0).normal(scale=1e-3, size=(4, 331)))
    loaded = load_scorer(tmp_path / "poke.npz")
    np.testing.assert_array_equal(loaded.score(x), scorer.score(x))
    assert loaded.feature_kind_ == "spectrum-derivative"
    with pytest.raises(FeatureKindError):
        loaded.score(x.values)


@pytest.mark.parametrize("modality", ["shape", "material"])
def test_a_released_network_rebuilt_from_its_arrays_scores_the_same(modality):
    scorer = published.load(modality, "cut")
    rebuilt = DualScorer.from_arrays(
        scorer.config, scorer.scaler_, scorer.base_.kernels, scorer.base_.biases,
        scorer.head_kernel_, scorer.head_bias_, scorer.anchor_embeddings_,
        feature_kind=scorer.feature_kind_, schedule="paper")
    x = Features(scorer.feature_kind_,
                 datasets.shape_test("cut").features if modality == "shape" else
                 first_derivative(*_scans()))
    np.testing.assert_array_equal(rebuilt.score(x), scorer.score(x))
    assert rebuilt.get_params() == scorer.get_params()


def _scans():
    scans = datasets.material_test()
    return scans.spectra, scans.wavelengths


def test_released_weights_in_the_keras3_architecture_reproduce_the_anchors():
    scorer = published.load("shape", "scoop")
    _, base = scorer.to_keras()
    examples = datasets.shape_anchor_examples("scoop").features
    scaled = scorer.scaler_.transform(examples).astype(np.float32)
    np.testing.assert_allclose(np.asarray(base(scaled, training=False)),
                               scorer.anchor_embeddings_, atol=1e-5)


def test_tool_models_score_real_objects_without_tensorflow():
    code = """
import sys
import numpy as np
from toolsub import datasets, published
from toolsub.io.ply import read_points
from toolsub.toolmodel import Candidate
real = datasets.real_objects()
candidates = [Candidate(n, points=read_points(p), spectrum=s, wavelengths=real.wavelengths)
              for n, p, s in zip(real.names[:6], real.cloud_paths, real.spectra)]
candidates.append(Candidate("no-reading", esf=real.esf[6]))
scores = published.model_set()["scoop"].score(candidates)
assert np.isfinite(scores.shape).all() and np.isnan(scores.material[-1])
assert scores.basis[-1] == "shape only" and scores.basis[0] == "shape x material"
np.testing.assert_allclose(scores.combined[:6], scores.shape[:6] * scores.material[:6])
assert "tensorflow" not in sys.modules and "keras" not in sys.modules
print("ok", scores.to_frame().shape)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ok (7, 6)")
