"""The experiments as a user runs them: QUICK=1 drivers on the released data, their files,
the published numbers, resuming, notebooks executed headless, and a made-up data set."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from factories import write_shape_dataset
from toolsub import datasets
from toolsub.experiments import combined
from toolsub.experiments.report import build
from toolsub.notebooks import FIGURE_NOTEBOOKS, run_notebooks

ROOT = Path(__file__).resolve().parent.parent


def run_driver(name: str, results: Path, **env) -> str:
    environment = {**os.environ, "QUICK": "1", "RESULTS": str(results), **env}
    out = subprocess.run([sys.executable, "-m", f"experiments.{name}"], cwd=ROOT,
                         env=environment, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return out.stdout + out.stderr


@pytest.fixture(scope="module")
def quick_results(tmp_path_factory):
    results = tmp_path_factory.mktemp("results")
    logs = {name: run_driver(name, results) for name in ("exp1", "exp2", "exp3")}
    # One variant beside the baseline, rescoring its fit (the variants that train are tested
    # in test_models and test_ablation).
    logs["exp1_ablation"] = run_driver("exp1_ablation", results, VARIANTS="mc-dropout",
                                       SEEDS="2", MATERIAL_SEEDS="1")
    return results, logs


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
    assert set(scores["method"]) == {"dual", "simple", "superquadric", "published",
                                     "dual+stable", "dual+views", "simple+views"}
    assert set(scores["protocol"]) == {"paper", "clean"}
    assert len(scores[(scores["method"] == "dual") & (scores["protocol"] == "paper")]) == 180
    run = json.loads((results / "exp1" / "run.json").read_text())
    assert run["settings"]["quick"] and "tensorflow" in run["versions"]
    assert set(run["seconds"]) >= {"training and scoring", "tables and statistics"}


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
    from toolsub.experiments import material

    pool = material.training_pool().readings
    groups = material.reading_groups(pool)
    group_of = dict(zip(pool.objects, groups))
    folds = material.object_folds(groups, pool.materials, 2, 0)
    test = datasets.material_test()
    real = set(datasets.real_objects().names)
    assert not real & set(pool.objects)         # the 30 real objects are never trained on
    assert group_of["wood_comb"] == group_of["circle_wood"] == group_of["wood_spread_tooth"]
    scores = pd.read_csv(results_path(quick_results) / "exp2" / "scores.csv")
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


def results_path(quick):
    return quick[0]


@pytest.mark.data
def test_a_second_run_computes_nothing(quick_results):
    results, _ = quick_results
    before = (results / "exp1" / "scores.csv").read_bytes()
    log = run_driver("exp1", results)
    assert "0 to run" in log and "to run" in log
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
    assert set(summary["condition"]) == set(combined.CONDITIONS)
    assert set(summary["protocol"]) == {"authors-esf", "toolsub-esf", "toolsub-esf-stable"}
    assert set(summary["method"]) == {"published", "retrained", "dual+stable", "dual+views",
                                      "simple+views", "dual+views/material-retrained"}


@pytest.mark.data
def test_committed_sets_are_the_seeded_draw():
    real = datasets.real_objects()
    fresh = combined.sets_frame(combined.draw(real.names, real.actions, 0), 0)
    committed = combined.committed_sets()
    pd.testing.assert_frame_equal(committed.reset_index(drop=True), fresh,
                                  check_dtype=False)
    truth = dict(zip(real.names, real.actions))
    for s in combined.sets_from_frame(committed):
        assert [m for m in s.members if s.action in truth[m]] == [s.correct]


@pytest.mark.data
def test_notebooks_execute_on_the_results_and_the_report_builds(quick_results, tmp_path):
    results, _ = quick_results
    written = run_notebooks(results, tmp_path / "figures")
    names = {p.name for p in written}
    assert {"fig5_shape_accuracy_clean.png", "fig6_hardest_easiest_paper.png",
            "fig7_material_accuracy.png", "fig8_material_shares_published.png",
            "fig10_rankings.png"} <= names
    assert {"robust_exp3.png", "robust_exp1_clean.png", "robust_views_scoop_51.png",
            "ablation_effects.png", "ablation_best_of_n.png"} <= names
    assert len(FIGURE_NOTEBOOKS) == 8
    for path in written:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (results / "figures").mkdir(exist_ok=True)
    for path in written:
        (results / "figures" / path.name).write_bytes(path.read_bytes())
    report = build(results)
    assert "296 of 348" in report.readme and "QUICK" in report.readme
    assert "Dual NN, stable ESF + simulated views (toolsub)" in report.readme
    assert "### Training fidelity: the experiment-1 ablation" in report.readme
    assert "| dropout at scoring | mean of 30 passes | 2 |" in report.readme
    assert "![robust_exp3.png](docs/figures/robust_exp3.png)" in report.readme
    assert "| Exp. 2, Dual NN, mean accuracy | 85.0 % | 85.1 % |" in report.reproduction


@pytest.mark.data
def test_quick_ablation_writes_its_tables(quick_results):
    results, _ = quick_results
    folder = results / "exp1_ablation"
    table = pd.read_csv(folder / "variants.csv")
    assert list(table["variant"]) == ["baseline", "mc-dropout"]
    assert (table["seeds"] == 2).all() and table["accuracy"].between(0, 1).all()
    scores = pd.read_csv(folder / "scores.csv")
    assert len(scores) == 2 * 2 * 6 * 30              # variants x seeds x actions x objects
    # Rescoring with dropout shares the baseline's fit: the same seconds, other scores.
    base = scores[scores["method"] == "baseline"].reset_index(drop=True)
    mc = scores[scores["method"] == "mc-dropout"].reset_index(drop=True)
    np.testing.assert_array_equal(base["fit_seconds"], mc["fit_seconds"])
    assert not np.allclose(base["score"], mc["score"])
    best = pd.read_csv(folder / "best_of_n.csv")
    for _, part in best.groupby("variant"):      # the baseline, and the best variant if other
        assert list(part["n"]) == [1, 2] and part["accuracy"].is_monotonic_increasing
    assert "baseline" in set(best["variant"])
    run = json.loads((folder / "run.json").read_text())
    assert abs(run["released_accuracy"] - 0.7944) < 1e-3
    assert abs(run["material_released_accuracy"] - 296 / 348) < 1e-4
    material = pd.read_csv(folder / "material_variants.csv")
    assert list(material["variant"]) == ["baseline", "mc-dropout"]
    material_scores = pd.read_csv(folder / "material_scores.csv")
    # Each of the 58 readings is scored once per variant and action, by the fold holding it out.
    assert len(material_scores) == 2 * 6 * 58 and material_scores.groupby(
        ["method", "action"])["item"].nunique().eq(58).all()


@pytest.mark.data
def test_experiment3_scores_the_robust_methods_on_stable_features(quick_results):
    results, _ = quick_results
    summary = pd.read_csv(results / "exp3" / "summary.csv")
    pairs = set(zip(summary["protocol"], summary["method"]))
    for method in ("dual+stable", "dual+views", "simple+views"):
        assert ("toolsub-esf-stable", method) in pairs
    scores = pd.read_csv(results / "exp3" / "scores.csv")
    # Beside the released material networks: a robust source's material scores are theirs.
    released = scores[scores["method"] == "published"].set_index(
        ["protocol", "action", "item"])["material"]
    views = scores[scores["method"] == "dual+views"].set_index(
        ["protocol", "action", "item"])["material"]
    np.testing.assert_allclose(views.to_numpy(), released.reindex(views.index).to_numpy())
    compared = pd.read_csv(results / "exp3" / "sources_posthoc.csv")
    assert set(compared["condition"]) == {"combined", "shape"}
    assert len(compared) == 2 * 3 * 10                   # 5 sources: 10 pairs per metric
    assert compared["p_holm"].between(0, 1).all()


def test_the_same_seed_gives_the_same_cell(tmp_path):
    """A retrained network's cell, run twice from the same seed, gives the same scores."""
    pytest.importorskip("tensorflow")
    from toolsub.experiments import shape
    from toolsub.experiments.common import network_config
    from toolsub.experiments.runner import Cell, Settings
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
                                     "model": str(tmp_path / f"m{run}.npz")})
        frames.append(shape.work(cell))
    np.testing.assert_array_equal(frames[0]["score"], frames[1]["score"])


def test_experiment1_runs_on_a_made_up_data_set(tmp_path):
    """TOOLSUB_DATA_DIR points the experiments at another data set laid out like data/."""
    data = write_shape_dataset(tmp_path / "mine", np.random.default_rng(1))
    results = tmp_path / "results"
    run_driver("exp1", results, TOOLSUB_DATA_DIR=str(data), METHODS="superquadric,dual+views",
               JOBS="1")
    scores = pd.read_csv(results / "exp1" / "scores.csv")
    assert set(scores["method"]) == {"superquadric", "dual+views"}
    assert set(scores["item"]) == set(pd.read_csv(data / "shape_synthetic_test.csv")["Object"])
    summary = pd.read_csv(results / "exp1" / "summary.csv")
    sq = summary[(summary["method"] == "superquadric") & (summary["action"] == "mean")]
    assert sq["accuracy"].min() >= 0.8   # boxes against cubes: easy for a shape model
