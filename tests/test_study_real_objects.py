"""The real-object study as a user runs it (``make real-objects``, its QUICK form in the
session's fixture): every declared variant, the selection on training-side data, the paper's
methods on the simulated views, `make models` against `toolsub rank`, the robust sources, and
its report; the features of its methods computed the same way for training and scoring."""

import json
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import QUICK_SKIPS
from toolsub import datasets
from toolsub.experiments import methods
from toolsub.experiments.settings import Settings
from toolsub.studies.real_objects import (criterion, cross_validation, decomposition,
                                          selected_models)
from toolsub.studies.real_objects import run as study
from toolsub.studies.real_objects.generated import (QUICK_OBJECTS, SCALE_FREE, GeneratedViews,
                                                   data_set_rig, held_out)
from toolsub.studies.real_objects.methods import STUDY

pytestmark = pytest.mark.slow


def quick_settings(results: Path, **changes) -> Settings:
    return replace(Settings(seeds=(0,), quick=True, jobs=2, results=results), **changes)


@pytest.mark.data
def test_the_study_reports_every_declared_variant_and_selects_one(quick_results):
    """Every source the QUICK run has models for, under every fusion; one selected by the
    training-side criterion alone (the best criterion among the candidates), one best in
    hindsight; the decomposition and the material table are there."""
    results, _ = quick_results
    variants = pd.read_csv(results / "real_objects" / "variants.csv")
    ran = {s.name for s in study.study_sources() if s.shape not in QUICK_SKIPS}
    assert set(variants["source"]) == ran
    assert variants.groupby("source")["fusion"].nunique().eq(4).all()
    assert variants["selected"].sum() == 1 and variants["hindsight"].sum() == 1
    chosen = variants[variants["selected"]].iloc[0]
    candidates = variants[variants["candidate"]]
    assert chosen["selection_hit@1"] == candidates["selection_hit@1"].max()
    # The criterion that chooses is the mean of the test tools' and the generated objects'.
    np.testing.assert_allclose(
        candidates["selection_hit@1"],
        candidates[["criterion_hit@1", "generated_criterion_hit@1"]].mean(axis=1), atol=1e-6)
    assert chosen["fusion"] == criterion.SELECTED_FUSION
    # The second criterion: every CV method a candidate's, each with its folds; the variants
    # table carries it beside the first (QUICK: two folds of the first action).
    crit_cv = pd.read_csv(results / "real_objects" / "criterion_cv.csv")
    assert set(crit_cv["method"]) <= set(candidates["shape"]) and len(crit_cv) >= 2
    # The record counts every grid the study ran (so that a cached rerun keeps the seconds of
    # the run that computed them): fits, paper views, the generated objects' criterion,
    # material, the CV, both feature banks and the generated objects' features.
    run = json.loads((results / "real_objects" / "run.json").read_text())
    assert set(run["feature_cells"]) == {
        "features: bank sphere", "features: bank above", "features: generated objects",
        "features: generated-view rows of the test objects",
        "features: held-out generated views"}
    grids = [run["shape"]["cells"], run["material"]["cells"], run["paper_views"]["cells"],
             run["generated_criterion"]["cells"], run["cv_cells"],
             *run["feature_cells"].values()]
    assert run["cells"]["total"] == sum(g["total"] for g in grids) > 0
    assert run["cells"]["computed"] == sum(g["computed"] for g in grids)
    assert (crit_cv["folds"] == cross_validation.QUICK_FOLDS).all()
    assert crit_cv["cv_hit@1"].between(0, 1).all()
    assert candidates["cv_criterion_hit@1"].notna().any()
    views = pd.read_csv(results / "real_objects" / "shape" / "views_scores.csv")
    assert set(views["input"]) == {"view", "view-above", "view-generated"}
    # Every candidate is judged on the held-out generated objects, none of which trained a
    # generated method; the test tools' views are not among them.
    generated = views[views["input"] == "view-generated"]
    assert set(candidates["shape"]) <= set(generated["method"])
    assert not set(generated["item"]) & set(views.loc[views["input"] == "view-above", "item"])
    # The paper's shape methods are scored on the views too, from experiment 1's models.
    assert {"dual", "published", "simple"} <= set(views["method"])
    decomposition_ = pd.read_csv(results / "real_objects" / "decomposition.csv")
    assert set(decomposition_["condition"]) == set(decomposition.DECOMPOSITION)
    # The oracle material alone is the same for every source (it reads no model).
    oracle = decomposition_[decomposition_["condition"] == "oracle-material"]["hit@1"]
    assert oracle.max() - oracle.min() < 1e-12
    material = pd.read_csv(results / "real_objects" / "material_real.csv")
    assert set(material["method"]) == {m.name for m in methods.for_experiment("exp2") +
                                       methods.for_experiment("exp2", study=STUDY)}
    assert material["suitability_accuracy"].between(0, 1).all()
    truth = pd.read_csv(results / "real_objects" / "ground_truth_materials.csv").set_index("action")
    assert truth["correct"].sum() == sum(len(a) for a in datasets.real_objects().actions)


@pytest.mark.data
def test_make_models_ships_what_the_study_measured(quick_results, tmp_path, monkeypatch):
    """`make models` writes the selected variant's model set; `toolsub rank --models` on it
    gives the shape, material and combined scores the study wrote for that variant (its
    fusion's column), per real object; `toolsub train --method shipped` names its method, or
    says why it cannot train it (a method on objects made in code)."""
    from toolsub import train
    from toolsub.errors import ToolsubError
    from toolsub.shape_methods import SHAPE_METHODS

    results, _ = quick_results
    selected_models.main(quick_settings(results), argv=["--out", str(tmp_path / "models")])
    chosen = selected_models.selected_variant(results)
    monkeypatch.setattr(datasets, "toolsub_models_dir", lambda: tmp_path / "models")
    shape = methods.source(chosen["source"]).shape
    if shape in SHAPE_METHODS:
        assert train.shape_method("shipped").name == shape
    else:
        with pytest.raises(ToolsubError, match=re.escape(f"ships '{shape}', which trains on objects made")):
            train.shape_method("shipped")
    scores = pd.read_csv(results / "real_objects" / "scores.csv")
    ours = scores[(scores["features"] == chosen["features"]) &
                  (scores["method"] == chosen["source"]) & (scores["seed"] == 0)]
    column = {"product": "score"}.get(chosen["fusion"], chosen["fusion"])
    clouds = datasets.data_file("real_world_point_clouds/ICRA_2020_dataset")
    spectra = datasets.data_file(
        "real_world_point_clouds/ICRA_2020_materials_test_ground_truth.csv")
    action = "hit"
    out = subprocess.run([str(Path(sys.executable).parent / "toolsub"), "rank", "--action",
                          action, str(clouds), "--spectra", str(spectra), "--models",
                          str(tmp_path / "models"), "--format", "json"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    ranked = {c["name"]: c for c in json.loads(out.stdout)["candidates"]}
    part = ours[ours["action"] == action]
    assert set(part["item"]) == set(ranked)
    for row in part.itertuples():
        assert ranked[row.item]["shape"] == pytest.approx(row.shape, rel=1e-5, abs=1e-9)
        assert ranked[row.item]["combined"] == pytest.approx(getattr(row, column), rel=1e-5,
                                                             abs=1e-9)
    # --esf-draws re-draws the ESF of an ESF model; on a set that computes other features
    # (the shipped variant's descriptor blocks) it would change nothing, and is refused.
    redrawn = subprocess.run([str(Path(sys.executable).parent / "toolsub"), "rank", "--action",
                              action, str(clouds), "--models", str(tmp_path / "models"),
                              "--esf-draws", "4"], capture_output=True, text=True, timeout=300)
    kind = methods.get(shape).features.scoring_step(quick=True).kind
    assert "Traceback" not in redrawn.stderr
    if kind == "esf":
        assert redrawn.returncode == 0, redrawn.stderr
    else:
        assert redrawn.returncode == 2
        assert f"computes {kind!r} features, not ESF alone" in redrawn.stderr
        assert "leave it out" in redrawn.stderr


@pytest.mark.data
def test_the_study_scores_the_robust_methods_on_stable_features(quick_results):
    results, _ = quick_results
    summary = pd.read_csv(results / "real_objects" / "summary.csv")
    pairs = set(zip(summary["features"], summary["method"]))
    stable = [s for s in methods.sources(STUDY) if s.shape not in QUICK_SKIPS and
              methods.get(s.shape).features.name.startswith("stable-esf")]
    for source in stable:
        assert ("toolsub-esf-stable", source.name) in pairs
    scores = pd.read_csv(results / "real_objects" / "scores.csv")
    # Beside the released material networks: a robust source's material scores are theirs.
    released = scores[scores["method"] == "published"].set_index(
        ["features", "action", "item"])["material"]
    views = scores[scores["method"] == "dual+views"].set_index(
        ["features", "action", "item"])["material"]
    np.testing.assert_allclose(views.to_numpy(), released.reindex(views.index).to_numpy())
    compared = pd.read_csv(results / "real_objects" / "sources_posthoc.csv")
    assert set(compared["condition"]) == {"combined", "shape"}
    n = sum(s.compared for s in methods.sources(STUDY)) + 1   # and the paper's pipeline
    assert len(compared) == 2 * 3 * n * (n - 1) // 2
    assert compared["p_holm"].between(0, 1).all()


def test_the_study_features_train_on_the_rows_their_step_computes(tmp_path, monkeypatch):
    """For every feature specification of the study, on a made-up data set: the rows a fit
    trains and is tested on (from the feature banks the cells computed) are the rows the
    specification's scoring step computes from the same clouds (what a saved model scores a
    raw cloud with)."""
    from factories import write_cloud_dataset
    from toolsub.experiments.shape_features import FeaturePlan
    from toolsub.io.ply import read_points

    data = write_cloud_dataset(tmp_path / "mine", np.random.default_rng(5), per_class=4,
                               tests=4)
    monkeypatch.setenv("TOOLSUB_DATA_DIR", str(data))
    monkeypatch.setenv("TOOLSUB_CACHE", str(tmp_path / "cache"))
    settings = quick_settings(tmp_path / "results", jobs=1)
    # The generated objects' methods need the data set's real scans (its rig): below.
    specs = {m.features for m in methods.for_experiment("exp1", study=STUDY)
             if not isinstance(m.features, GeneratedViews)}
    action = "cut"
    train, test = datasets.shape_train(action, clean=True), datasets.shape_test(action)
    clouds = [read_points(datasets.cloud_path(n)) for n in test.objects]
    for spec in specs:
        plan = FeaturePlan(settings, str(data), tmp_path / "results" / "shape", "test",
                           experiment="real-objects")
        params = spec.prepare(plan)
        _, y, groups, x_test = spec.inputs(train, test, params, 0)
        computed = spec.scoring_step(quick=True)(clouds)
        assert x_test.kind == computed.kind, spec
        np.testing.assert_allclose(x_test.values, computed.values, rtol=1e-6, atol=1e-9,
                                   err_msg=spec.name)
        assert set(y) == {0, 1} and len(set(groups)) > 1


@pytest.mark.data
def test_the_generated_methods_train_on_objects_made_in_code(quick_results):
    """The methods on household objects made in code: a fit trains on every generated view,
    labelled by the household study's test of its action, an object's views one group (and,
    with the authors' tools, on their clouds and views too, without the gravity block); its
    test rows are what the saved model's step computes from the test clouds, along the rig's
    up estimated from the real scans, which the model's manifest records."""
    from toolsub.experiments.shape_features import FeaturePlan, features_from_meta
    from toolsub.features.descriptors import DescriptorStep
    from toolsub.io.ply import read_points
    from toolsub.studies.household.families import FAMILIES

    # The QUICK run's own plan: its feature cells are read back, not computed again.
    results, _ = quick_results
    plan = FeaturePlan(quick_settings(results), str(datasets.data_root().resolve()),
                       results / "real_objects" / "shape", study.SHAPE_CODE.cells(),
                       experiment="real-objects")
    alone = GeneratedViews(("extent", "cues", "parts", "gravity"))
    params = {**alone.prepare(plan), "action": "scoop"}
    rig = data_set_rig(0)
    assert params["up"] == list(rig.up)
    train, test = datasets.shape_train("scoop", clean=True), datasets.shape_test("scoop")
    X, y, groups, x_test = alone.inputs(train, test, params, 0)
    fitted = alone.for_params(params)
    assert fitted.up == rig.up and features_from_meta(fitted.to_meta()) == fitted
    step = fitted.scoring_step(quick=True)
    assert X.kind == x_test.kind == step.kind and X.values.shape[1] == step.width()
    # One view each, of the objects not held out for the criterion on generated objects.
    trained = sum(not held_out(k) for k in range(QUICK_OBJECTS)) * len(FAMILIES)
    assert len(set(groups)) == len(X.values) == trained
    assert set(y) == {0, 1}
    # The study's saved model of the method records the rig's up with its features.
    from toolsub.experiments.runner import read_model_index
    from toolsub.io.npz_store import load_npz
    from toolsub.experiments.shape_cells import FEATURES_META

    index = read_model_index(results / "real_objects" / "shape" / "models")
    _, meta = load_npz(index["generated+linear+cues+gravity-clean-scoop-seed0"])
    assert features_from_meta(meta[FEATURES_META]) == fitted
    clouds = [read_points(datasets.cloud_path(n)) for n in test.objects]
    np.testing.assert_allclose(x_test.values, step(clouds).values, rtol=1e-6, atol=1e-9)
    views, owner, view = alone.view_features("above", params, list(test.objects))
    assert views.kind == step.kind and (view >= 0).all() and set(owner) == set(range(len(test)))

    authors = GeneratedViews(SCALE_FREE, with_authors=True)
    both = {**authors.prepare(plan), "action": "scoop"}
    Xa, ya, groups_a, _ = authors.inputs(train, test, both, 0)
    assert Xa.values.shape[1] == DescriptorStep(SCALE_FREE).width()
    assert len(Xa.values) > len(X.values) and set(train.objects) & set(groups_a)

    with pytest.raises(ValueError, match="no gravity block"):
        GeneratedViews(("cues", "gravity"), with_authors=True)
    with pytest.raises(ValueError, match="generated views hold the blocks"):
        GeneratedViews(("esf",))
    from toolsub.errors import ToolsubError
    with pytest.raises(ToolsubError, match="labelled for"):
        alone.inputs(train, test, {**params, "action": "wipe"}, 0)
