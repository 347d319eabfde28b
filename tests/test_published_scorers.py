"""The authors' released networks as scorers (needs data/)."""

import numpy as np
import pytest

from toolsub import datasets, published
from toolsub.actions import ACTIONS
from toolsub.models import DualScorer, load_scorer

pytestmark = pytest.mark.data


@pytest.mark.parametrize("action", ACTIONS)
def test_published_shape_scorer_reproduces_anchor_and_hand_computed_scores(action):
    scorer = DualScorer.from_published("shape", action)
    examples = datasets.shape_anchor_examples(action).features
    released = published.read_released("shape", action)
    np.testing.assert_allclose(scorer.embed(examples), released.anchor_embeddings, atol=1e-5)

    test = datasets.shape_test(action)
    scores = scorer.score(test.features)
    for i in (0, 7, 13, 21, 29):  # by hand, from the released arrays
        h = (test.features[i] - released.scaler.mean) / released.scaler.scale
        for layer in released.weights.base:
            h = np.tanh(h @ layer.kernel.astype(np.float64) + layer.bias)
        anchor = released.anchor_embeddings.astype(np.float64).mean(axis=0)
        z = ((anchor - h) ** 2) @ released.weights.head.kernel[:, 0] + \
            released.weights.head.bias[0]
        assert scores[i] == pytest.approx(1 / (1 + np.exp(-z)), abs=1e-5)


def test_published_scorers_accuracy_on_the_experiment_sets():
    # The released models reproduce the paper's ballpark: shape 81 %, material 85 % there.
    from toolsub.actions import suitable_materials
    from toolsub.features.spectra import first_derivative

    shape = [np.mean(DualScorer.from_published("shape", a).predict(datasets.shape_test(a)
             .features) == (datasets.shape_test(a).labels == 1)) for a in ACTIONS]
    scans = datasets.material_test()
    x = first_derivative(scans.spectra, scans.wavelengths)
    material = [np.mean(DualScorer.from_published("material", a).predict(x) ==
                        np.isin(scans.materials, list(suitable_materials(a)))) for a in ACTIONS]
    assert np.mean(shape) == pytest.approx(0.794, abs=0.001)
    assert np.mean(material) == pytest.approx(0.848, abs=0.001)


def test_published_scorer_saves_and_loads(tmp_path):
    scorer = DualScorer.from_published("material", "poke")
    scorer.save(tmp_path / "poke.npz")
    x = np.random.default_rng(0).normal(scale=1e-3, size=(4, 331))
    np.testing.assert_array_equal(load_scorer(tmp_path / "poke.npz").score(x), scorer.score(x))


def test_released_weights_in_the_keras3_architecture_reproduce_the_anchors():
    scorer = DualScorer.from_published("shape", "scoop")
    _, base = scorer.to_keras()
    examples = datasets.shape_anchor_examples("scoop").features
    scaled = scorer.scaler_.transform(examples).astype(np.float32)
    released = published.read_released("shape", "scoop")
    np.testing.assert_allclose(np.asarray(base(scaled, training=False)),
                               released.anchor_embeddings, atol=1e-5)
