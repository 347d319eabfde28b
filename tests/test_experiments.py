"""The paper's experiments as a user runs them: one QUICK run of every driver on the released
data (shared by the session), its files, the published numbers, caching by code, a toy method
with features of its own registered from outside, experiment 3 against `toolsub rank`, and
made-up data sets. The studies' QUICK runs are checked in test_study_real_objects.py and
test_ablation.py."""

import json
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import run_quietly
from factories import write_cloud_dataset, write_own_actions_dataset, write_shape_dataset
from toolsub import datasets
from toolsub.errors import ToolsubError
from toolsub.experiments import exp1, exp3_sets, methods
from toolsub.experiments.settings import Settings

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parent.parent


def quick_settings(results: Path, **changes) -> Settings:
    return replace(Settings(seeds=(0,), quick=True, jobs=2, results=results), **changes)


@pytest.mark.data
def test_quick_runs_write_every_file(quick_results):
    results, _ = quick_results
    for n, files in {1: ["scores.csv", "summary.csv", "timing.csv", "anova.csv",
                         "posthoc.csv", "tukey.csv", "run.json"],
                     2: ["scores.csv", "summary.csv", "shares.csv", "posthoc.csv", "run.json"],
                     3: ["scores.csv", "set_metrics.csv", "sets.csv", "summary.csv",
                         "posthoc.csv", "thumbnails.npz", "objects.csv", "run.json"]}.items():
        for name in files:
            assert (results / f"exp{n}" / name).is_file(), f"exp{n}/{name}"
    scores = pd.read_csv(results / "exp1" / "scores.csv")
    for column in ("protocol", "method", "seed", "action", "item", "label", "score"):
        assert column in scores.columns
    # The paper's methods and nothing else: the studies run apart.
    assert set(scores["method"]) == {m.name for m in methods.for_experiment("exp1")} == \
        {"dual", "published", "simple", "superquadric"}
    assert set(scores["protocol"]) == {"paper", "clean"}
    # QUICK trains the networks on the clean protocol only: 6 actions x 30 objects.
    assert len(scores[(scores["method"] == "dual") & (scores["protocol"] == "clean")]) == 180
    assert not len(scores[(scores["method"] == "dual") & (scores["protocol"] == "paper")])
    # A method without a seed runs once, however many seeds the run has.
    assert set(scores.loc[scores["method"] == "superquadric", "seed"]) == {0}
    run = json.loads((results / "exp1" / "run.json").read_text())
    assert run["settings"]["quick"] and "tensorflow" in run["versions"]
    assert set(run["seconds"]) >= {"training and scoring", "tables and statistics"}
    assert run["code"] == exp1.CODE.driver() and run["cell_code"] == exp1.CODE.cells()
    assert "commit" in run
    machine = run["machine"]   # where it was computed: CPU, BLAS kernel, TensorFlow build
    assert machine["cpu"]["logical_cores"] and machine["blas"] is not None
    assert machine["tensorflow"]["version"]
    assert run["features"]["superquadric"]["kind"] == "superquadric"


@pytest.mark.data
def test_published_numbers_come_out(quick_results):
    results, _ = quick_results
    s1 = pd.read_csv(results / "exp1" / "summary.csv")
    s2 = pd.read_csv(results / "exp2" / "summary.csv")
    mean1 = s1[(s1["method"] == "published") & (s1["action"] == "mean")]["accuracy"]
    mean2 = s2[(s2["method"] == "published") & (s2["action"] == "mean")]["accuracy"]
    assert np.allclose(mean1, 0.7944, atol=1e-3) and np.allclose(mean2, 296 / 348, atol=1e-4)


@pytest.mark.data
def test_material_protocol_never_tests_on_a_trained_object(quick_results):
    from toolsub.experiments import material_cells as material

    results, _ = quick_results
    pool = material.training_pool().readings
    groups = material.reading_groups(pool)
    group_of = dict(zip(pool.objects, groups))
    folds = material.object_folds(groups, pool.materials, 2, 0)
    test = datasets.material_test()
    real = set(datasets.real_objects().names)
    assert not real & set(pool.objects)         # the 30 real objects are never trained on
    assert group_of["wood_comb"] == group_of["circle_wood"] == group_of["wood_spread_tooth"]
    scores = pd.read_csv(results / "exp2" / "scores.csv")
    dual = scores[scores["method"] == "dual"]
    assert sorted(dual["item"].unique()) == sorted(set(test.objects))
    for row in dual.itertuples():
        assert folds[group_of[row.item]] == row.fold   # held out with its group
    # No held-out reading has a byte-identical copy in its fold's training set.
    for fold in (0, 1):
        train, held = material.split({"protocol": "pooled-kfold", "folds": 2, "seed": 0,
                                      "fold": fold})
        seen = {s.tobytes() for s in train.spectra}
        assert not any(s.tobytes() in seen for s in held.spectra)


@pytest.mark.data
def test_a_second_run_computes_no_cell(quick_results):
    results, _ = quick_results
    before = (results / "exp1" / "scores.csv").read_bytes()
    run_quietly(exp1.main, quick_settings(results))
    run = json.loads((results / "exp1" / "run.json").read_text())
    # QUICK: the networks on the clean protocol (6 + 6), the released ones on both (12), the
    # superquadric vote on both, its paper cells sharing the clean fits but hit's (7 + 5).
    assert run["cells"] == {"total": 36, "computed": 0, "shared": 5}
    assert (results / "exp1" / "scores.csv").read_bytes() == before


@pytest.mark.data
def test_experiment3_sets_and_table(quick_results):
    results, _ = quick_results
    sets = pd.read_csv(results / "exp3" / "sets.csv")
    first = sets[sets["draw"] == 0]
    assert first.groupby(["action", "set"]).size().eq(10).all()
    assert first.groupby(["action", "set"])["correct"].sum().eq(1).all()
    correct = first[first["correct"] == 1].groupby("action")["object"].nunique()
    assert (correct == 6).all()
    summary = pd.read_csv(results / "exp3" / "summary.csv")
    # The paper's four conditions; the other fusions are the real-object study's.
    assert set(summary["condition"]) == set(exp3_sets.PAPER_CONDITIONS)
    assert set(summary["features"]) == {"authors-esf", "toolsub-esf", "toolsub-esf-stable"}
    assert set(summary["method"]) == {s.name for s in methods.sources()} == \
        {"published", "retrained"}


@pytest.mark.data
def test_experiment3_scores_what_toolsub_rank_ships(quick_results, tmp_path):
    """`toolsub rank` with the released model set gives, per real object, the shape, material
    and combined scores experiment 3 wrote for that source on toolsub's ESF."""
    results, _ = quick_results
    scores = pd.read_csv(results / "exp3" / "scores.csv")
    ours = scores[(scores["features"] == "toolsub-esf") &
                  (scores["method"] == methods.paper_source().name)]
    clouds = datasets.data_file("real_world_point_clouds/ICRA_2020_dataset")
    spectra = datasets.data_file(
        "real_world_point_clouds/ICRA_2020_materials_test_ground_truth.csv")
    for action in ("hit", "scoop", "rake"):
        out = subprocess.run([str(Path(sys.executable).parent / "toolsub"), "rank", "--action", action,
                              str(clouds), "--spectra", str(spectra), "--format", "json"],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        ranked = {c["name"]: c for c in json.loads(out.stdout)["candidates"]}
        part = ours[ours["action"] == action]
        assert set(part["item"]) == set(ranked) and len(part) == 30
        for row in part.itertuples():
            for column, value in (("shape", row.shape), ("material", row.material),
                                  ("combined", row.score)):
                assert ranked[row.item][column] == pytest.approx(value, rel=1e-5, abs=1e-9)


@pytest.mark.data
def test_the_report_refuses_results_of_other_code(quick_results, tmp_path, monkeypatch):
    from toolsub.runs import report

    results, _ = quick_results
    report.check_results(results)               # made by this code: accepted
    copy = tmp_path / "results"
    shutil.copytree(results / "exp1", copy / "exp1")
    shutil.copytree(results / "exp2", copy / "exp2")
    shutil.copytree(results / "exp3", copy / "exp3")
    run = json.loads((copy / "exp1" / "run.json").read_text())
    (copy / "exp1" / "run.json").write_text(json.dumps({**run, "code": "0123456789abcdef"}))
    with pytest.raises(ToolsubError, match=r"exp1 \(made by code 0123456789abcdef.*make exp1"):
        report.build(copy)
    (copy / "exp1" / "run.json").write_text(json.dumps(run))
    run3 = json.loads((copy / "exp3" / "run.json").read_text())
    (copy / "exp3" / "run.json").write_text(json.dumps(
        {**run3, "inputs_code": {**run3["inputs_code"], "exp2": "feedfacefeedface"}}))
    with pytest.raises(ToolsubError, match="another exp2 run"):
        report.check_results(copy)


# --- a method registered from outside ------------------------------------------------------

class NearestCentroid:
    """A toy shape scorer: how much nearer a row is to the suitable centroid than to the
    other (a logistic of the distance difference)."""

    def fit(self, X, y, groups=None):
        X, y = X.values, np.asarray(y).astype(bool)
        self.centroids_ = X[y].mean(axis=0), X[~y].mean(axis=0)
        return self

    def score(self, X):
        X = X.values
        near, far = (np.linalg.norm(X - c, axis=1) for c in self.centroids_)
        return 1 / (1 + np.exp(-(far - near) / (far + near + 1e-12) * 10))


@pytest.fixture
def toy_method():
    toy = methods.register(methods.Method(
        "nearest-centroid", "Nearest centroid (toy)", "tab:olive", ("shape",), ("exp1",),
        seeded=False, paper=False,
        factory=lambda config, schedule, seed, action=None: NearestCentroid()))
    yield toy
    methods.unregister(toy.name)


@pytest.mark.data
def test_a_registered_method_reaches_the_tables_and_the_figure(toy_method, tmp_path):
    """One registry entry, no other edit: experiment 1 runs it, its summary and statistics
    hold it, the report's table and the figure label it."""
    from toolsub.runs.report import exp1_table
    from toolsub.experiments.figures import accuracy_by_action

    results = tmp_path / "results"
    run_quietly(exp1.main, quick_settings(results, jobs=1,
                                          methods=(toy_method.name, "published")))
    summary = pd.read_csv(results / "exp1" / "summary.csv")
    assert {"nearest-centroid", "published"} == set(summary["method"])
    means = summary[(summary["method"] == "nearest-centroid") & (summary["action"] == "mean")]
    assert len(means) == 2 and means["accuracy"].between(0.3, 1).all()
    assert "Nearest centroid (toy)" in exp1_table(results)
    scores = pd.read_csv(results / "exp1" / "scores.csv")
    figure = accuracy_by_action(scores, "clean", methods=[toy_method.name, "published"])
    legend = [t.get_text() for t in figure.axes[0].get_legend().get_texts()]
    assert "Nearest centroid (toy)" in legend


def test_the_same_seed_gives_the_same_cell(tmp_path):
    """A retrained network's cell, run twice from the same seed, gives the same scores."""
    pytest.importorskip("tensorflow")
    from toolsub.experiments import shape_cells
    from toolsub.experiments.common import network_config
    from toolsub.experiments.runner import Cell
    from toolsub.models import SHAPE_DUAL
    from toolsub.models.config import config_to_dict

    data = write_shape_dataset(tmp_path / "data", np.random.default_rng(0), per_class=5,
                               tests=2)
    config, schedule = network_config(SHAPE_DUAL, Settings(quick=True))
    frames = []
    for run in range(2):
        cell = Cell("exp1", "dual", {"protocol": "paper", "action": "hit", "seed": 3,
                                     "data": str(data), "config": config_to_dict(config),
                                     "schedule": schedule,
                                     "model": str(tmp_path / f"m{run}.npz")}, code="test")
        frames.append(shape_cells.work(cell))
    np.testing.assert_array_equal(frames[0]["score"], frames[1]["score"])


def test_a_method_with_features_of_its_own_is_trained_saved_reloaded_and_scored_alike(
        tmp_path, monkeypatch):
    """A user's module (named in TOOLSUB_METHODS) registers a method with a new feature
    specification; with no other edit experiment 1 trains it in worker processes and saves
    it with its features in the manifest; experiment 3's loader reads the features back from
    the model, and scoring a raw cloud through that step gives the rows training used and the
    scores experiment 1 wrote."""
    from toolsub.experiments import exp3
    from toolsub.experiments.runner import read_model_index
    from toolsub.io.ply import read_points
    from toolsub.toolmodel import Candidate, ToolModel

    data = write_cloud_dataset(tmp_path / "mine", np.random.default_rng(2))
    monkeypatch.setenv("TOOLSUB_DATA_DIR", str(data))
    monkeypatch.setenv("TOOLSUB_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv(methods.MODULES_VARIABLE, "toy_features")
    methods.load_modules()
    toy = methods.get("toy-extents")
    results = tmp_path / "results"
    try:
        run_quietly(exp1.main, quick_settings(results, methods=("toy-extents",), jobs=2))
    finally:
        methods.unregister("toy-extents")
    scores = pd.read_csv(results / "exp1" / "scores.csv")
    assert set(scores["method"]) == {"toy-extents"} and len(scores) > 0
    run = json.loads((results / "exp1" / "run.json").read_text())
    assert run["features"]["toy-extents"] == {"kind": "toy-extents"}
    index = read_model_index(results / "exp1" / "models")
    action = "hit"
    path = index[f"toy-extents-clean-{action}-seed0"]
    step = exp3.shape_step(path)                   # from the model's own manifest
    assert step == toy.features.scoring_step()
    test = datasets.shape_test(action)
    clouds = [read_points(datasets.cloud_path(n)) for n in test.objects]
    _, _, _, x_test = toy.features.inputs(datasets.shape_train(action), test, {}, 0)
    np.testing.assert_array_equal(step(clouds).values, x_test.values)   # the same features
    from toolsub.models import load_scorer
    from toolsub.toolmodel import ModalityModel

    model = ToolModel(action, ModalityModel(load_scorer(path), step))
    scored = model.score([Candidate(n, points=c) for n, c in zip(test.objects, clouds)])
    ours = scores[(scores["protocol"] == "clean") & (scores["action"] == action)]
    np.testing.assert_allclose(scored.shape, ours.set_index("item").loc[list(test.objects),
                                                                        "score"], rtol=1e-5)


# --- other data sets ------------------------------------------------------------------------

def test_experiment1_runs_on_a_made_up_data_set(tmp_path, monkeypatch):
    """TOOLSUB_DATA_DIR points the experiments at another data set laid out like data/
    (superquadrics on a data set of one's own: the walkthrough of docs/own-data.md, whose
    test checks that they learn its shapes)."""
    data = write_shape_dataset(tmp_path / "mine", np.random.default_rng(1), per_class=5,
                               tests=4)
    monkeypatch.setenv("TOOLSUB_DATA_DIR", str(data))
    results = tmp_path / "results"
    run_quietly(exp1.main, quick_settings(results, methods=("simple",)))
    scores = pd.read_csv(results / "exp1" / "scores.csv")
    assert set(scores["method"]) == {"simple"}
    assert set(scores["item"]) == set(pd.read_csv(data / "shape_synthetic_test.csv")["Object"])
    summary = pd.read_csv(results / "exp1" / "summary.csv")
    simple = summary[(summary["method"] == "simple") & (summary["action"] == "mean")]
    assert simple["accuracy"].min() >= 0.8   # boxes against cubes: easy for a shape model


def test_experiment1_runs_on_a_data_set_with_actions_of_its_own(tmp_path, monkeypatch):
    """actions.csv in the data folder: experiment 1 trains and tests the data set's actions
    (two the paper does not have), and its tables list them in the data set's order."""
    data = write_own_actions_dataset(tmp_path / "lab", np.random.default_rng(2))
    (data / "actions.csv").write_text("action,metal,plastic,foam,fabric\n"
                                      "wipe,0,0,1,1\nturn,1,1,0,0\n")   # wipe first
    monkeypatch.setenv("TOOLSUB_DATA_DIR", str(data))
    monkeypatch.setenv("TOOLSUB_CACHE", str(tmp_path / "cache"))
    results = tmp_path / "results"
    run_quietly(exp1.main, quick_settings(results, methods=("simple",), jobs=1))
    scores = pd.read_csv(results / "exp1" / "scores.csv")
    assert set(scores["action"]) == {"turn", "wipe"} and len(scores) == 2 * 4
    summary = pd.read_csv(results / "exp1" / "summary.csv")
    assert [a for a in summary["action"].drop_duplicates() if a != "mean"] == ["wipe", "turn"]


@pytest.mark.data
def test_a_run_that_fails_midway_leaves_the_last_run_s_files(quick_results, tmp_path,
                                                              monkeypatch):
    """Experiments 1 to 3 write their tables and run.json beside their folder and move them in
    at the end: a failure after some tables were written changes none of the folder's files
    and leaves no staging folder."""
    from toolsub.experiments import exp3

    results, _ = quick_results
    for part in ("exp1", "exp2", "exp3"):
        shutil.copytree(results / part, tmp_path / part)
    before = {p.name: p.read_bytes() for p in (tmp_path / "exp3").iterdir()}

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(exp3, "thumbnails", broken)   # after scores, sets, metrics, summary
    with pytest.raises(ToolsubError, match="exp3: cannot be written"):
        run_quietly(exp3.main, quick_settings(tmp_path), argv=[])
    assert {p.name: p.read_bytes() for p in (tmp_path / "exp3").iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exp1", "exp2", "exp3"]
    monkeypatch.undo()
    run_quietly(exp3.main, quick_settings(tmp_path), argv=[])
    assert {p.name: p.read_bytes() for p in (tmp_path / "exp3").iterdir()
            if p.name != "run.json"} == {k: v for k, v in before.items() if k != "run.json"}
