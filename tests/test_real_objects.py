"""The pieces of the real-object work: fusions, the neighbour vote, views from above, the
training-side selection and the decomposition (fast; the QUICK run's tables are checked in
tests/test_study_real_objects.py)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from toolsub.errors import DataFormatError
from toolsub.studies.real_objects import criterion as selection, decomposition
from toolsub.features.steps import Features
from toolsub.features.views import ViewSettings, simulate_views
from toolsub.fusion import Fusion, fit_platt, platt
from toolsub.models import NeighbourScorer, load_scorer


# --- fusions -------------------------------------------------------------------------------

def test_fusions_join_the_channels_as_documented():
    shape = np.array([0.9, 0.4, 0.8, np.nan])
    material = np.array([0.1, 1.0, np.nan, 0.7])
    product, basis = Fusion().combine(shape, material)
    assert np.allclose(product[:3], [0.09, 0.4, 0.8]) and product[3] == pytest.approx(0.7)
    assert basis == ["shape x material", "shape x material", "shape only", "material only"]
    alone, _ = Fusion("shape").combine(shape, material)
    assert np.allclose(alone[:3], shape[:3])
    soft, _ = Fusion("soft", weight=0.5).combine(shape, material)
    assert np.allclose(soft[:2], [0.9 * 0.55, 0.4])
    # The shape-only fusion ranks by shape where a soft product lets material reorder.
    assert np.argmax(alone[:2]) == 0


def test_calibrated_fusion_applies_both_platt_maps():
    fusion = Fusion("calibrated", shape_platt=(2.0, -1.0), material_platt=(1.0, 0.0))
    joined, _ = fusion.combine(np.array([0.7]), np.array([0.6]))
    assert joined[0] == pytest.approx(platt(np.array([0.7]), 2.0, -1.0)[0] * 0.6)


def test_platt_fit_orders_like_the_scores_and_refuses_one_label():
    rng = np.random.default_rng(0)
    labels = np.repeat([0, 1], 50)
    scores = np.clip(0.3 + 0.4 * labels + rng.normal(0, 0.15, 100), 0.01, 0.99)
    a, b = fit_platt(scores, labels)
    assert a > 0
    with pytest.raises(ValueError, match="both labels"):
        fit_platt(scores[:50], labels[:50])


@pytest.mark.parametrize("meta", [{"kind": "max"}, {"kind": "soft", "weight": 2},
                                  {"kind": "calibrated", "shape_platt": [1, "x"]},
                                  {"kind": "product", "extra": 1}, [1, 2]])
def test_a_hostile_fusion_is_refused(meta):
    with pytest.raises(ValueError):
        Fusion.from_meta(meta)


def test_a_model_set_keeps_its_fusion_and_refuses_a_corrupt_one(tmp_path):
    import json

    from toolsub.modelset import ModelSet
    from toolsub.toolmodel import Candidate, ModalityModel, ToolModel

    X, y, groups = _objects(np.random.default_rng(1))
    scorer = NeighbourScorer(feature_kind="esf").fit(Features("esf", X), y, groups=groups)
    from toolsub.features.steps import EsfStep

    fusion = Fusion("soft", weight=0.25)
    models = ModelSet([ToolModel("cut", ModalityModel(scorer, EsfStep()), fusion=fusion)])
    models.save(tmp_path / "set")
    again = ModelSet.load(tmp_path / "set")
    assert again["cut"].fusion == fusion
    row = np.random.default_rng(2).random(640)
    assert again["cut"].score([Candidate("a", esf=row)]).combined[0] == \
        models["cut"].score([Candidate("a", esf=row)]).combined[0]
    manifest = tmp_path / "set" / "manifest.json"
    data = json.loads(manifest.read_text())
    data["fusions"]["cut"] = {"kind": "maximum"}
    manifest.write_text(json.dumps(data))
    with pytest.raises(DataFormatError, match="fusion"):
        ModelSet.load(tmp_path / "set")


# --- the neighbour vote ----------------------------------------------------------------------

def _objects(rng, n_objects=20, rows=3, width=640):
    labels = np.repeat((np.arange(n_objects) % 2), rows)
    X = rng.normal(size=(n_objects * rows, width)) + labels[:, None] * 1.5
    return X, labels, np.repeat([f"o{i}" for i in range(n_objects)], rows)


def test_neighbour_vote_is_continuous_and_ranks_the_suitable_first(tmp_path):
    rng = np.random.default_rng(0)
    X, y, groups = _objects(rng)
    scorer = NeighbourScorer(k=3).fit(X, y, groups=groups)
    query = np.vstack([rng.normal(size=(5, 640)) + 1.5, rng.normal(size=(5, 640))])
    scores = scorer.score(query)
    assert len(set(np.round(scores, 9))) == 10  # no ties among ten candidates
    assert scores[:5].min() > scores[5:].max()
    scorer.save(tmp_path / "n.npz")
    assert np.array_equal(load_scorer(tmp_path / "n.npz").score(query), scores)


def test_neighbour_vote_matches_an_object_by_its_nearest_view():
    # Object a has one view that equals the query: its distance is 0 whatever its other rows.
    X = np.array([[0.0, 0.0], [10.0, 10.0], [5.0, 5.0], [6.0, 6.0]])
    scorer = NeighbourScorer(k=1).fit(X, [1, 1, 0, 0], groups=["a", "a", "b", "c"])
    assert scorer.score(np.array([[10.0, 10.0]]))[0] == pytest.approx(1.0)


def test_neighbour_vote_refuses_one_class_and_mixed_labels_per_object():
    X = np.zeros((4, 3))
    with pytest.raises(ValueError, match="suitable and unsuitable"):
        NeighbourScorer().fit(X, [1, 1, 1, 1])
    with pytest.raises(ValueError, match="different labels"):
        NeighbourScorer().fit(X, [1, 0, 1, 0], groups=["a", "a", "b", "b"])


# --- views from above ------------------------------------------------------------------------

def _plank(rng, n=3000):
    """A flat box 10 x 3 x 0.5: its flattest side rests on the table."""
    return rng.uniform([-5, -1.5, -0.25], [5, 1.5, 0.25], size=(n, 3))


def test_views_from_above_look_down_on_the_flattest_side():
    rng = np.random.default_rng(0)
    points = _plank(rng)
    settings = ViewSettings(views=12, camera="above", elevation=60.0, depth_noise=0.0,
                            points=0)
    for view in simulate_views(points, settings, seed=3):
        direction = view.camera / np.linalg.norm(view.camera)
        # Elevation over the table (the plank's z = 0 plane) at least 60 degrees.
        assert abs(direction[2]) >= np.sin(np.radians(60.0)) - 1e-9
        # From above the plank a view holds about one large face: under 60 % of the points.
        assert len(view.points) < 0.6 * len(points)


def test_view_point_counts_are_drawn_between_the_bounds_and_seeded():
    rng = np.random.default_rng(1)
    points = _plank(rng, 20000)
    settings = ViewSettings(views=10, camera="above", points=5000, min_points=100)
    counts = [len(v.points) for v in simulate_views(points, settings, seed=5)]
    assert min(counts) >= 100 and max(counts) <= 5000 and len(set(counts)) > 3
    assert counts == [len(v.points) for v in simulate_views(points, settings, seed=5)]


@pytest.mark.parametrize("bad", [dict(camera="below"), dict(elevation=95.0),
                                 dict(min_points=5), dict(min_points=3000, points=2500)])
def test_view_settings_refuse_what_cannot_be(bad):
    with pytest.raises(ValueError):
        ViewSettings(**bad)


# --- the training-side selection -------------------------------------------------------------

def _views_frame(good_method_noise=0.05, bad_method_noise=0.6, seeds=(0, 1)):
    """Scores of 30 test objects' 4 views for two methods: one separates the labels well."""
    rng = np.random.default_rng(0)
    rows = []
    for method, noise in (("sharp", good_method_noise), ("blunt", bad_method_noise)):
        for seed in seeds:
            for action in ("cut", "hit"):
                for item in range(30):
                    label = int(item < 8)
                    for view in range(4):
                        rows.append({"input": "view-above", "protocol": "clean",
                                     "method": method, "seed": seed, "action": action,
                                     "item": f"t{item}", "label": label, "view": view,
                                     "score": float(np.clip(0.3 + 0.4 * label +
                                                            rng.normal(0, noise), 0, 1))})
    return pd.DataFrame(rows)


def test_the_criterion_prefers_the_method_that_separates_the_views():
    crit = selection.criterion(_views_frame()).set_index("method")
    assert crit.loc["sharp", "hit@1"] > 0.9 > crit.loc["blunt", "hit@1"]
    assert crit.loc["sharp", "seeds"] == 2


def test_the_criterion_reads_only_clean_views_from_above():
    views = _views_frame()
    other = views.assign(input="view", score=1.0 - views["score"])
    both = pd.concat([views, other])
    pd.testing.assert_frame_equal(selection.criterion(both), selection.criterion(views))


def test_selection_reads_the_criterion_of_the_declared_candidates_only():
    from toolsub.experiments import methods

    declared = methods.sources() + methods.sources("real-objects")   # as the study reads them
    candidates = [s for s in declared if s.candidate]
    others = [s for s in declared if not s.candidate]
    crit = pd.DataFrame({"method": [candidates[0].shape, candidates[1].shape, others[0].shape],
                         "hit@1": [0.4, 0.5, 0.9]})
    # The non-candidate's higher criterion does not count; no test number is read at all.
    assert selection.select(crit, declared) == candidates[1].name


# --- the decomposition -----------------------------------------------------------------------

class _Real:
    names = ["lid", "pan", "fork"]
    materials = ["plastic", "metal", "plastic"]
    actions = [("flip",), ("flip", "hit"), ("rake",)]


def test_ground_truth_materials_count_correct_objects_the_table_calls_unsuitable():
    frame = decomposition.ground_truth_materials(_Real()).set_index("action")
    assert frame.loc["flip", "correct"] == 2 and frame.loc["flip", "correct_suitable"] == 1
    assert frame.loc["flip", "correct_unsuitable"] == "lid"
    assert frame.loc["rake", "correct_unsuitable"] == "fork"
    oracle = decomposition.oracle_column(["lid", "pan"], ["flip", "flip"],
                                         dict(zip(_Real.names, _Real.materials)))
    assert list(oracle) == [0.0, 1.0]


# --- toolsub rank --models toolsub --------------------------------------------------------

def test_rank_models_toolsub_reads_the_set_make_models_writes(tmp_path, monkeypatch, capsys):
    from toolsub import cli, datasets
    from toolsub.features.steps import EsfStep
    from factories import write_ply
    from toolsub.modelset import ModelSet
    from toolsub.toolmodel import ModalityModel, ToolModel

    folder = tmp_path / "toolsub-models"
    monkeypatch.setattr(datasets, "toolsub_models_dir", lambda: folder)
    rng = np.random.default_rng(3)
    clouds = tmp_path / "clouds"
    clouds.mkdir()
    for i in range(3):
        write_ply(clouds / f"c{i}.ply", rng.normal(size=(400, 3)) * [3, 1, 0.5])
    assert cli.main(["rank", "--action", "cut", "--models", "toolsub", str(clouds)]) == 2
    assert "run `make models`" in capsys.readouterr().err
    X, y, groups = _objects(rng)
    scorer = NeighbourScorer(feature_kind="esf").fit(Features("esf", X), y, groups=groups)
    ModelSet([ToolModel("cut", ModalityModel(scorer, EsfStep()), fusion=Fusion("shape"))],
             name="toolsub: test").save(folder)
    assert cli.main(["rank", "--action", "cut", "--models", "toolsub", str(clouds),
                     "--format", "json"]) == 0
    import json

    assert len(json.loads(capsys.readouterr().out)["candidates"]) == 3


# --- hostile model files -----------------------------------------------------------------------

@pytest.mark.parametrize("change", ["k", "labels-one-class", "owner-float", "owner-empty"])
def test_a_corrupt_neighbour_file_is_refused_with_its_name(tmp_path, change):
    from toolsub.io.npz_store import load_npz, save_npz

    X, y, groups = _objects(np.random.default_rng(4), width=6)
    path = tmp_path / "n.npz"
    NeighbourScorer().fit(X, y, groups=groups).save(path)
    arrays, meta = load_npz(path)
    if change == "k":
        meta["params"]["k"] = "abc"
    elif change == "labels-one-class":
        arrays["labels"] = np.ones_like(arrays["labels"])
    elif change == "owner-float":
        arrays["owner"] = arrays["owner"].astype(float) + 0.9
    else:
        arrays["owner"] = np.zeros_like(arrays["owner"])  # every object but one owns no row
    save_npz(path, arrays, meta)
    with pytest.raises(DataFormatError, match="n.npz"):
        load_scorer(path)


@pytest.mark.parametrize("meta", [{"kind": "calibrated"},
                                  {"kind": "calibrated", "shape_platt": "12",
                                   "material_platt": [1, 0]},
                                  {"kind": "soft", "weight": True},
                                  {"kind": "product", "weight": 0.5},
                                  {"kind": "shape", "shape_platt": [1, 0]}])
def test_a_fusion_must_carry_exactly_its_own_fields(meta):
    with pytest.raises(ValueError):
        Fusion.from_meta(meta)


def test_platt_never_reverses_a_scorer():
    labels = np.repeat([0, 1], 30)
    scores = np.where(labels == 1, 0.2, 0.8) + np.linspace(0, 0.01, 60)  # backwards
    assert fit_platt(scores, labels) == (1.0, 0.0)
