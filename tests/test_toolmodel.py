"""Tool models and model sets on small models made here (no data/ needed)."""

import json

import numpy as np
import pytest

from toolsub.errors import DataFormatError, ToolsubError, UnknownActionError
from toolsub.features.esf import esf
from toolsub.features.spectra import first_derivative
from toolsub.features.steps import (SCIO_WAVELENGTHS, DerivativeStep, EsfStep,
                                    FeatureKindError, Features, MemoisedSpectralStep,
                                    MemoisedStep, with_esf_draws)
from toolsub.models import SuperquadricNeighbourVoteScorer
from toolsub.modelset import ModelSet
from toolsub.toolmodel import Candidate, ModalityModel, ToolModel, fingerprint


def box(rng, size, n=600):
    return (rng.uniform(-0.5, 0.5, size=(n, 3)) * size).astype(np.float32)


def spectrum(level, slope):
    return level + slope * (SCIO_WAVELENGTHS - 740) / 330


@pytest.fixture(scope="module")
def model():
    """Long thin boxes suit the action; their material has a rising spectrum."""
    rng = np.random.default_rng(0)
    sizes = [(4, 0.5, 0.5)] * 6 + [(1, 1, 1)] * 6
    clouds = [box(rng, s) for s in sizes]
    y = np.array([1] * 6 + [0] * 6)
    shape_step = EsfStep(seed=3)
    shape = SuperquadricNeighbourVoteScorer(k=3).fit(shape_step(clouds), y)
    spectra = np.array([spectrum(0.5, 0.2 if label else -0.2) + rng.normal(0, 1e-3, 331)
                        for label in y])
    material_step = DerivativeStep(SCIO_WAVELENGTHS)
    material = SuperquadricNeighbourVoteScorer(k=3).fit(
        material_step(spectra, SCIO_WAVELENGTHS), y)
    return ToolModel("stir", ModalityModel(shape, shape_step, fingerprint(np.zeros((12, 2)), y)),
                     ModalityModel(material, material_step))


def candidates(rng):
    return [Candidate("spoon", points=box(rng, (4, 0.4, 0.5)), spectrum=spectrum(0.4, 0.2),
                      wavelengths=SCIO_WAVELENGTHS),
            Candidate("cube", points=box(rng, (1, 1, 1)), spectrum=spectrum(0.4, -0.2),
                      wavelengths=SCIO_WAVELENGTHS),
            Candidate("stick-no-scan", points=box(rng, (4, 0.5, 0.4)))]


def test_scores_shape_material_and_their_product(model):
    scores = model.score(candidates(np.random.default_rng(1)))
    assert scores.names == ["spoon", "cube", "stick-no-scan"]
    assert scores.shape[0] > scores.shape[1] and scores.material[0] > scores.material[1]
    np.testing.assert_allclose(scores.combined[:2], scores.shape[:2] * scores.material[:2])
    assert np.isnan(scores.material[2]) and scores.combined[2] == scores.shape[2]
    assert scores.basis == ["shape x material", "shape x material", "shape only"]
    frame = scores.to_frame()
    assert list(frame["name"])[-1] == "cube" and list(frame["rank"]) == [1, 2, 3]


def test_precomputed_features_give_the_same_scores(model):
    rng = np.random.default_rng(1)
    raw = candidates(rng)
    pre = [Candidate(c.name, esf=esf(c.points, seed=3),
                     spectrum_derivative=None if c.spectrum is None else
                     first_derivative(c.spectrum, SCIO_WAVELENGTHS)[0]) for c in raw]
    a, b = model.score(raw), model.score(pre)
    np.testing.assert_allclose(a.shape, b.shape, atol=1e-6)
    np.testing.assert_allclose(a.material, b.material, equal_nan=True)


def test_wrong_inputs_are_named(model):
    with pytest.raises(ToolsubError, match="wavelengths"):
        Candidate("x", spectrum=spectrum(0.5, 0))
    with pytest.raises(ToolsubError, match="not both"):
        Candidate("x", points=np.zeros((3, 3)), esf=np.zeros(640))
    with pytest.raises(ToolsubError, match="x: esf has 639 values"):
        model.score([Candidate("x", esf=np.zeros(639))])
    with pytest.raises(FeatureKindError, match="330 bands"):
        model.score([Candidate("x", spectrum=np.zeros(330), wavelengths=SCIO_WAVELENGTHS[:330])])
    shifted = SCIO_WAVELENGTHS + 0.5
    with pytest.raises(FeatureKindError, match="another wavelength grid"):
        model.score([Candidate("x", spectrum=spectrum(0.5, 0), wavelengths=shifted)])
    with pytest.raises(ToolsubError, match="NaN"):
        model.score([Candidate("x", spectrum_derivative=np.full(331, np.nan))])


def test_model_set_round_trip_and_manifest(model, tmp_path):
    models = ModelSet([model], name="mine")
    models.save(tmp_path / "set")
    manifest = json.loads((tmp_path / "set" / "manifest.json").read_text())
    entries = {(e["action"], e["modality"]): e for e in manifest["models"]}
    assert entries["stir", "shape"]["features"] == {"kind": "esf", "seed": 3, "draws": 1}
    assert entries["stir", "material"]["features"]["kind"] == "spectrum-derivative"
    assert entries["stir", "shape"]["training_data"]["rows"] == 12
    assert all(e["toolsub"] and e["scorer"] == "superquadric" for e in entries.values())
    again = ModelSet.load(tmp_path / "set")
    assert again.actions == ("stir",) and again.name == "mine"
    rng = np.random.default_rng(1)
    a, b = model.score(candidates(rng)), again["stir"].score(candidates(np.random.default_rng(1)))
    np.testing.assert_array_equal(a.combined, b.combined)
    with pytest.raises(UnknownActionError, match="has stir"):
        again["scoop"]


def test_model_set_refuses_changed_or_missing_files(model, tmp_path):
    folder = ModelSet([model]).save(tmp_path / "set")
    (target,) = folder.glob("shape_stir-*.npz")
    data = bytearray(target.read_bytes())
    data[len(data) // 2] ^= 0xFF
    target.write_bytes(bytes(data))
    with pytest.raises(DataFormatError, match=r"shape_stir-\w+\.npz: checksum differs"):
        ModelSet.load(folder)
    target.unlink()
    with pytest.raises(DataFormatError, match="missing"):
        ModelSet.load(folder)
    (folder / "manifest.json").write_text("{not json")
    with pytest.raises(DataFormatError, match="manifest"):
        ModelSet.load(folder)
    with pytest.raises(DataFormatError, match="no such model-set folder"):
        ModelSet.load(tmp_path / "absent")


def test_step_and_scorer_kinds_must_agree(model):
    with pytest.raises(ToolsubError, match="cannot use"):
        ModalityModel(model.shape.scorer, model.material.step)


def test_esf_draws_average_seeded_descriptors():
    rng = np.random.default_rng(2)
    cloud = box(rng, (3, 1, 0.5))
    step = EsfStep(seed=0, draws=3)
    assert step.draw_seeds() == [0, 7919, 15838]
    expected = np.mean([esf(cloud, s) for s in step.draw_seeds()], axis=0)
    np.testing.assert_allclose(step([cloud]).values[0], expected, rtol=1e-6)
    with pytest.raises(ValueError):
        EsfStep(draws=0)
    assert isinstance(step([cloud]), Features)


def test_esf_redraw_keeps_the_seed_and_leaves_other_steps_alone(model):
    assert with_esf_draws(EsfStep(seed=3, draws=1), 4) == EsfStep(seed=3, draws=4)
    spectral = DerivativeStep(SCIO_WAVELENGTHS)
    assert with_esf_draws(spectral, 4) is spectral
    redrawn = model.with_esf_draws(2)
    assert redrawn.shape.step == EsfStep(seed=3, draws=2)
    assert redrawn.shape.scorer is model.shape.scorer and redrawn.material is model.material
    assert ToolModel("stir", material=model.material).with_esf_draws(2).shape is None
    memo = {}
    memoised = model.with_shape_step(MemoisedStep(model.shape.step, memo))
    cands = candidates(np.random.default_rng(3))
    np.testing.assert_array_equal(memoised.score(cands).shape, model.score(cands).shape)
    assert len(memo) == 3
    with pytest.raises(ToolsubError, match="no shape model"):
        ToolModel("stir", material=model.material).with_shape_step(EsfStep())


def test_a_remembered_material_step_computes_each_reading_once(model):
    memo = {}
    calls = []

    class Counting(DerivativeStep):
        def __call__(self, spectra, wavelengths, source="the spectra"):
            calls.append(source)
            return super().__call__(spectra, wavelengths, source)

    counting = Counting(model.material.step.wavelengths)
    remembered = model.with_material_step(MemoisedSpectralStep(counting, memo))
    assert remembered.shape is model.shape
    cands = candidates(np.random.default_rng(3))
    first = remembered.score(cands).material
    np.testing.assert_array_equal(first, model.score(cands).material)
    again = model.with_material_step(MemoisedSpectralStep(counting, memo)).score(cands)
    np.testing.assert_array_equal(again.material, first)
    assert len(calls) == 2    # two readings, each computed once: the second model read the memo
    with pytest.raises(FeatureKindError, match="bands"):
        MemoisedSpectralStep(counting, memo)(np.ones(10), np.arange(10.0))
    with pytest.raises(ToolsubError, match="no material model"):
        ToolModel("stir", shape=model.shape).with_material_step(counting)


def test_replacing_a_model_never_touches_the_files_the_old_manifest_names(model, tmp_path):
    folder = ModelSet([model]).save(tmp_path / "set")
    before = {p.name: p.read_bytes() for p in folder.glob("*.npz")}
    other = SuperquadricNeighbourVoteScorer(k=1).fit(model.shape.scorer.examples_,
                                        model.shape.scorer.labels_)
    other.feature_kind_ = "esf"
    ModelSet([ToolModel("stir", ModalityModel(other, model.shape.step), model.material)]
             ).save(folder)
    after = {p.name for p in folder.glob("*.npz")}
    assert len(after) == 2 and after != set(before)     # the old shape file is gone ...
    assert ModelSet.load(folder)["stir"].shape.scorer.k == 1    # ... after the new manifest


def test_scores_with_no_basis_rank_last(model):
    shape_only = ToolModel("stir", material=model.material)
    scores = shape_only.score([Candidate("a", points=np.zeros((5, 3))),
                               Candidate("b", spectrum=spectrum(0.4, 0.2),
                                         wavelengths=SCIO_WAVELENGTHS),
                               Candidate("c", spectrum=spectrum(0.4, -0.2),
                                         wavelengths=SCIO_WAVELENGTHS)])
    assert [scores.names[i] for i in scores.ranking()] == ["b", "c", "a"]
    assert scores.basis[0] == "none"
