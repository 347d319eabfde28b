"""The real-object study's modules on their own, on made-up arrays and tables (fast): the scan
statistics, the feature banks and their specifications, and the study's report tables."""

import json

import numpy as np
import pandas as pd
import pytest

from toolsub import shape_methods
from toolsub.experiments import methods
from toolsub.experiments.shape_features import features_from_meta
from toolsub.studies.real_objects import banks, report, scans
from toolsub.studies.real_objects.banks import BankFeatures, FeatureBank
from toolsub.studies.real_objects import FOLDER


# --- scans -------------------------------------------------------------------------------------

def test_cloud_statistics_of_a_box_are_its_proportions(rng):
    box = rng.uniform(size=(3000, 3)) * [4.0, 2.0, 1.0]
    stats = scans.cloud_statistics(box, np.random.default_rng(0))
    assert stats["points"] == 3000
    assert stats["middle_over_longest"] == pytest.approx(0.5, abs=0.05)
    assert stats["shortest_over_longest"] == pytest.approx(0.25, abs=0.05)
    assert 0 < stats["spacing_over_diagonal"] < 0.05
    # Scale-free: the same box ten times larger gives the same ratios.
    again = scans.cloud_statistics(box * 10, np.random.default_rng(0))
    assert again["middle_over_longest"] == pytest.approx(stats["middle_over_longest"])


def test_a_view_holding_half_the_cloud_holds_about_half(rng):
    cloud = rng.uniform(size=(4000, 3))
    half = cloud[cloud[:, 0] < 0.5]
    assert scans.held_share(cloud, cloud) == pytest.approx(1.0)
    assert scans.held_share(cloud, half) == pytest.approx(0.5, abs=0.08)


def test_scan_summary_gives_median_and_quartiles_per_group():
    frame = pd.DataFrame({"group": [scans.GROUPS[0]] * 3 + [scans.GROUPS[1]] * 2,
                          "cloud": list("abcde"), "points": [1, 2, 3, 10, 20]})
    summary = scans.scan_summary(frame).set_index("group")
    assert summary.loc[scans.GROUPS[0], "points"] == 2
    assert summary.loc[scans.GROUPS[1], "clouds"] == 2
    assert list(summary.index) == list(scans.GROUPS[:2])   # absent groups are left out


# --- banks and their feature specifications ---------------------------------------------------

def _bank() -> FeatureBank:
    widths = [shape_methods.descriptor_step((p,)).width()
              for p in shape_methods.DESCRIPTOR_PARTS]
    names = np.array(["a", "a", "a", "b", "b", "b"])
    views = np.array([-1, 0, 1, -1, 0, 1])
    features = np.arange(6 * sum(widths), dtype=float).reshape(6, sum(widths))
    return FeatureBank(names, views, features)


def test_a_bank_gives_each_object_its_rows_and_its_views():
    bank = _bank()
    X, owner = bank.rows(["b", "a"], with_views=False)
    assert list(owner) == [0, 1] and np.array_equal(X, bank.features[[3, 0]])
    X, owner = bank.rows(["a"], with_views=True)
    assert list(owner) == [0, 0, 0]
    X, owner, views = bank.view_rows(["b"])
    assert list(views) == [0, 1] and list(owner) == [0, 0]
    with pytest.raises(KeyError, match="c"):
        bank.rows(["c"], with_views=False)


def test_a_bank_keeps_the_columns_of_the_asked_blocks_in_order():
    bank = _bank()
    widths = {p: shape_methods.descriptor_step((p,)).width()
              for p in shape_methods.DESCRIPTOR_PARTS}
    d2 = bank.columns(("d2",))
    assert d2.features.shape[1] == widths["d2"]
    assert d2.features[0, 0] == bank.features[0, widths["esf"]]
    both = bank.columns(("esf", "extent"))
    assert both.features.shape[1] == widths["esf"] + widths["extent"]


def test_a_bank_is_read_once_while_its_files_stay_as_they_are(tmp_path):
    import os

    bank = _bank()
    files = []
    for i, rows in enumerate((slice(0, 3), slice(3, 6))):
        files.append(tmp_path / f"part{i}.npz")
        np.savez(files[-1], names=bank.names[rows], views=bank.views[rows],
                 features=bank.features[rows])
    first = FeatureBank.read(files)
    assert FeatureBank.read(files).features is first.features      # read once, shared
    assert np.array_equal(first.features, bank.features) and list(first.names) == list("aaabbb")
    with pytest.raises(ValueError, match="read-only"):
        first.features[0, 0] = 1.0         # shared by every cell of the process
    # A file written again (another size or time) is read again.
    np.savez(files[1], names=bank.names[3:5], views=bank.views[3:5], features=bank.features[3:5])
    os.utime(files[1], ns=(1, 1))
    again = FeatureBank.read(files)
    assert again.features is not first.features and len(again.names) == 5


def test_bank_features_are_checked_named_and_saved_whole():
    assert BankFeatures("sphere").name == "stable-esf"
    assert BankFeatures("sphere", with_views=True).name == "stable-esf+views"
    assert BankFeatures("above").parts == ("esf",)
    assert BankFeatures("above").name == "stable-esf+above"
    assert BankFeatures("above", ("d2", "fpfh")).name == "descriptors+above"
    assert BankFeatures("sphere").view_banks == ("sphere", "above")
    assert BankFeatures("above").view_banks == ("above",)
    for bad in (dict(bank="moon"), dict(bank="sphere", parts=("d2",)),
                dict(bank="above", parts=("voxels",))):
        with pytest.raises(ValueError):
            BankFeatures(**bad)
    for method in methods.for_experiment("exp1", study="real-objects"):
        meta = json.loads(json.dumps(method.features.to_meta()))  # as a manifest holds it
        assert features_from_meta(meta) == method.features


def test_the_quick_rows_keep_both_labels():
    class Table:
        objects = [f"o{i}" for i in range(40)]
        labels = np.array([1] * 5 + [0] * 35)

    rows = banks.quick_training_rows(Table())
    assert set(Table.labels[rows]) == {0, 1}
    assert len(rows) <= 2 * banks.QUICK_OBJECTS_PER_LABEL


# --- the study's report tables -------------------------------------------------------------

def _write_results(root):
    folder = root / FOLDER
    folder.mkdir(parents=True)
    variants = pd.DataFrame([
        {"source": "dual+views", "shape": "dual+views", "material": "published",
         "features": "toolsub-esf-stable", "fusion": f, "candidate": True,
         "criterion_hit@1": 0.5, "criterion_hit@5": 0.9, "hit@1": h, "hit@5": 0.8, "rank": 3.0,
         "seeds": 2, "hit@1_seed_sd": 0.01, "hit@5_seed_sd": 0.02,
         "selected": f == "calibrated", "hindsight": f == "shape"}
        for f, h in (("product", 0.3), ("shape", 0.4), ("soft", 0.31), ("calibrated", 0.32))]
        + [{"source": "published", "shape": "published", "material": "published",
            "features": "authors-esf", "fusion": "product", "candidate": False,
            "criterion_hit@1": 0.3, "criterion_hit@5": 0.8, "hit@1": 0.29, "hit@5": 0.7,
            "rank": 4.0, "seeds": 1, "hit@1_seed_sd": 0.0, "hit@5_seed_sd": 0.0,
            "selected": False, "hindsight": False}])
    variants.to_csv(folder / "variants.csv", index=False)
    rows = []
    for condition, value in (("combined", 0.3), ("shape", 0.4), ("calibrated", 0.32)):
        rows.append({"features": "toolsub-esf-stable", "method": "dual+views",
                     "condition": condition, "draws": 20, "hit@1_draws_mean": value,
                     "hit@5_draws_mean": 0.8, "rank_draws_mean": 3.0})
    pd.DataFrame(rows).to_csv(folder / "summary.csv", index=False)
    rng = np.random.default_rng(0)
    pd.DataFrame([{"draw": draw, "features": features, "method": method, "seed": 0,
                   "action": action, "set": k, "correct": f"{action}_{k}",
                   "condition": condition, "rank": 2.0, "hit@1": int(rng.random() < 0.35),
                   "hit@5": 1}
                  for features, method in (("toolsub-esf-stable", "dual+views"),
                                           ("authors-esf", "published"))
                  for condition in ("combined", "shape", "soft", "calibrated")
                  for action in ("cut", "scoop") for k in range(5) for draw in (1, 2)]
                 ).to_csv(folder / "set_metrics.csv", index=False)
    return root


def test_the_goals_table_shows_the_selected_and_the_hindsight_variant(tmp_path):
    results = _write_results(tmp_path)
    assert report.available(results)
    text = report.goals_table(results)
    assert "selected (training-side criterion)" in text and "fusion `calibrated`" in text
    assert "best in hindsight" in text and "fusion `shape`" in text
    assert "32.0 %" in text and "40.0 %" in text          # combined (its fusion), shape
    assert "Optimism of choosing on the test objects: +8.0 points" in text
    assert "3.0 points higher" in text                      # against the paper's pipeline
    assert text.count("95 % interval of the difference") == 2 and "bootstrap" in text
    selected, hindsight = report.chosen_rows(results)
    assert selected["fusion"] == "calibrated" and hindsight["fusion"] == "shape"


def test_the_variants_table_lists_every_row_and_marks_the_choice(tmp_path):
    text = report.variants_markdown(_write_results(tmp_path))
    assert text.count("| dual+views |") == 4 and "(not a candidate)" in text
    assert "**selected**" in text and "best in hindsight" in text
    assert "| 95 % interval |" in text and " % - " in text


def test_the_study_is_not_available_without_its_results(tmp_path):
    assert not report.available(tmp_path)


# --- cue weights -------------------------------------------------------------------------------

def test_the_cue_weights_name_each_actions_cue_and_mark_its_largest(tmp_path, rng):
    from toolsub.features.cues import CUE_NAMES
    from toolsub.models.linear import LinearScorer
    from toolsub.studies.real_objects.cue_weights import cue_weights
    from toolsub.studies.real_objects.report import cue_weights_markdown

    index = {}
    for k, action in enumerate(("scoop", "rake")):
        X = rng.normal(size=(80, len(CUE_NAMES)))
        y = (X[:, k] > 0).astype(int)              # scoop by the first cue, rake the second
        path = tmp_path / f"{action}.npz"
        LinearScorer().fit(X, y).save(path)
        index[f"linear+cues-clean-{action}-seed0"] = path
    # The model beside the parts, for scoop only: its last column (a part) decides.
    from toolsub.features.parts import PART_NAMES

    X = rng.normal(size=(80, len(CUE_NAMES) + len(PART_NAMES)))
    LinearScorer().fit(X, (X[:, -1] > 0).astype(int)).save(tmp_path / "parts.npz")
    index["linear+cues+parts-clean-scoop-seed0"] = tmp_path / "parts.npz"
    frame = cue_weights(index, ["scoop", "hit", "rake"])    # no model for hit: left out
    cues = frame[frame["method"] == "linear+cues"]
    assert list(dict.fromkeys(cues["action"])) == ["scoop", "rake"]
    best = cues.loc[cues.groupby("action")["weight"].idxmax()].set_index("action")["cue"]
    assert best.to_dict() == {"scoop": CUE_NAMES[0], "rake": CUE_NAMES[1]}
    parts = frame[frame["method"] == "linear+cues+parts"]
    assert len(parts) == len(CUE_NAMES) + len(PART_NAMES)
    assert parts.loc[parts["weight"].idxmax(), "cue"] == PART_NAMES[-1]
    table = cue_weights_markdown(frame)
    assert table.splitlines()[0] == "| cue | scoop | rake |"
    assert f"| `{CUE_NAMES[0]}` | **+" in table and cue_weights_markdown(frame.iloc[:0]) == ""
    assert f"| `{PART_NAMES[-1]}` | **+" in table and "Weights of `linear+cues+parts`" in table
    assert "on the standardised cues of each" in table
    assert "on the standardised cues and parts of each" in table
    with pytest.raises(ValueError, match="columns of linear\\+cues\\+parts"):
        cue_weights({"linear+cues+parts-clean-cut-seed0": tmp_path / "scoop.npz"}, ["cut"])


# --- intervals ---------------------------------------------------------------------------------

def _metrics(values: dict[str, list[int]], actions=("cut", "scoop"), objects=6):
    """Set metrics of made-up variants: each object's Hit@1 in two draws, from ``values``."""
    return pd.DataFrame([{"draw": draw, "features": "f", "method": method, "seed": 0,
                          "action": action, "set": k, "correct": f"{action}_{k}",
                          "condition": "shape", "hit@1": hits[(i * objects + k) % len(hits)]}
                         for method, hits in values.items()
                         for i, action in enumerate(actions) for k in range(objects)
                         for draw in (1, 2)])


def test_intervals_hold_the_estimate_and_shrink_to_it_without_spread():
    from toolsub import intervals

    metrics = _metrics({"always": [1], "never": [0], "half": [1, 0]})
    variants = [("f", m, "shape") for m in ("always", "never", "half")]
    table = intervals.hit_intervals(metrics, variants).set_index("method")
    assert table.loc["always", "hit@1_low"] == table.loc["always", "hit@1_high"] == 1.0
    assert table.loc["never", "hit@1_high"] == 0.0
    half = table.loc["half"]
    assert half["hit@1"] == 0.5 and 0.1 < half["hit@1_low"] < 0.5 < half["hit@1_high"] < 0.9
    same = intervals.difference_interval(metrics, variants[2], variants[2])
    assert same == (0.0, 0.0, 0.0)                      # paired: the same objects for both
    gap, low, high = intervals.difference_interval(metrics, variants[0], variants[1])
    assert gap == low == high == 1.0
    # Many differences from one baseline in one pass: each as it is alone.
    together = intervals.differences_from(metrics, [variants[0], variants[2]], variants[1])
    assert together == [intervals.difference_interval(metrics, v, variants[1])
                        for v in (variants[0], variants[2])]
    assert together[1][0] == 0.5 and together[1][1] < 0.5 < together[1][2]


def test_each_action_keeps_its_number_of_objects_in_a_resample():
    from toolsub import intervals

    units = pd.DataFrame({"action": ["cut"] * 3 + ["scoop"] * 5,
                          "unit": [f"u{i}" for i in range(8)]})
    weights = intervals.resample_weights(units, resamples=50, seed=1)
    assert (weights[:, :3].sum(axis=1) == 3).all() and (weights[:, 3:].sum(axis=1) == 5).all()
    again = intervals.resample_weights(units, resamples=50, seed=1)
    assert np.array_equal(weights, again)


# --- the cross-validated criterion -------------------------------------------------------------

def _fold_scores(rng, methods_quality: dict[str, float], folds=3, good=4, bad=12, views=2):
    """Held-out view scores as the CV cells write them: per method, fold and action, ``good``
    suitable and ``bad`` unsuitable objects, each with ``views`` views; a method's scores
    are its label with weight ``quality`` plus noise."""
    rows = []
    for method, quality in methods_quality.items():
        for fold in range(folds):
            for action in ("cut", "scoop"):
                for k in range(good + bad):
                    label = int(k < good)
                    for view in range(views):
                        rows.append({"protocol": "clean", "method": method, "seed": 0,
                                     "action": action, "item": f"{action}_{fold}_{k}",
                                     "label": label, "input": "view-above", "view": view,
                                     "fold": fold,
                                     "score": quality * label + rng.normal(0, 0.3)})
    return pd.DataFrame(rows)


def test_the_cv_criterion_ranks_a_method_that_separates_above_one_that_guesses(rng):
    from toolsub.studies.real_objects.cross_validation import criterion_cv, fold_sets

    scores = _fold_scores(rng, {"sharp": 3.0, "blind": 0.0})
    sets = fold_sets(scores)
    assert set(sets["fold"]) == {0, 1, 2} and set(sets["set_size"]) == {10}
    table = criterion_cv(scores).set_index("method")
    assert table.loc["sharp", "cv_hit@1"] > 0.95 and table.loc["blind", "cv_hit@1"] < 0.4
    assert (table["folds"] == 3).all() and (table["cv_hit@1_sd"] >= 0).all()
    # A fold with fewer unsuitable objects than a set needs: sets of what there is.
    small = _fold_scores(rng, {"sharp": 3.0}, folds=2, good=2, bad=3)
    assert set(fold_sets(small)["set_size"]) == {4}
    assert criterion_cv(small.iloc[:0]).empty


def test_cv_folds_keep_two_names_of_one_cloud_on_one_side(tmp_path, monkeypatch, rng):
    """The authors' data holds byte-identical clouds under two names: a fold that trains on
    one and tests on the other would test a model on its own training cloud."""
    from factories import write_ply
    from toolsub import datasets
    from toolsub.io.esf_csv import EsfTable
    from toolsub.studies.real_objects import cross_validation as cv

    names, labels = [], []
    for k in range(18):
        names.append(f"tool_{k}.ply")
        labels.append(int(k % 3 == 0))
        write_ply(tmp_path / names[-1], rng.normal(size=(50, 3)).astype(np.float32))
    for original, copy in ((0, 18), (1, 19), (4, 20)):          # copies under other names
        names.append(f"tool_{copy}.ply")
        labels.append(labels[original])
        (tmp_path / names[-1]).write_bytes((tmp_path / names[original]).read_bytes())
    monkeypatch.setattr(datasets, "cloud_path", lambda name: tmp_path / name)
    table = EsfTable(names, np.zeros((len(names), 3)), np.array(labels))
    fold = cv.object_folds(table, 3)
    assert fold.max() + 1 == 3
    for original, copy in ((0, 18), (1, 19), (4, 20)):
        assert fold[original] == fold[copy]
    for k in range(3):
        assert set(np.asarray(labels)[fold == k]) == {0, 1}


def test_cv_cells_are_the_grid_at_one_seed_times_the_folds_and_save_no_model(monkeypatch,
                                                                             tmp_path):
    from toolsub.experiments.runner import Cell
    from toolsub.experiments.settings import Settings
    from toolsub.studies.real_objects import cross_validation as cv

    asked = {}

    def grid(settings, chosen, data, out, params_of, code, experiment):
        """exp1.grid's cells for two methods and two actions (made up: no data read)."""
        asked["seeds"] = settings.seeds
        return [Cell(experiment, m, {"action": a, "seed": settings.seeds[0],
                                     "model": "x.npz", "outputs": ["x.npz"]}, code=code)
                for m in ("linear+cues", "simple+above") for a in ("cut", "scoop")]

    monkeypatch.setattr(cv.exp1, "grid", grid)
    cells = cv.cells(Settings(seeds=(3, 4, 5), results=tmp_path), [], "data", "out", {}, "code")
    assert asked["seeds"] == (3,)
    assert len(cells) == 2 * 2 * cv.FOLDS
    assert all("model" not in c.params and "outputs" not in c.params for c in cells)
    assert sorted({c.params["fold"] for c in cells}) == list(range(cv.FOLDS))
    assert len({c.key for c in cells}) == len(cells)


def test_the_variants_table_shows_the_cv_criterion_and_how_each_foretells(tmp_path):
    results = _write_results(tmp_path)
    variants = pd.read_csv(results / FOLDER / "variants.csv")
    variants["cv_criterion_hit@1"] = np.where(variants["candidate"], 0.6, np.nan)
    variants["cv_criterion_sd"] = 0.05
    extra = variants[variants["source"] == "dual+views"].assign(
        source="neighbours+above", shape="neighbours+above", **{"cv_criterion_hit@1": 0.7,
                                                                "criterion_hit@1": 0.4})
    extra["hit@1"] = extra["hit@1"] + 0.1
    third = extra.assign(source="linear+cues", shape="linear+cues",
                         **{"cv_criterion_hit@1": 0.5, "criterion_hit@1": 0.6})
    third["hit@1"] = third["hit@1"] - 0.2
    pd.concat([variants, extra, third]).to_csv(results / FOLDER / "variants.csv", index=False)
    pd.DataFrame({"method": ["dual+views"], "cv_hit@1": [0.6], "folds": [3]}).to_csv(
        results / FOLDER / "criterion_cv.csv", index=False)
    metrics = pd.read_csv(results / FOLDER / "set_metrics.csv")
    pd.concat([metrics] + [metrics[metrics["method"] == "dual+views"].assign(method=m)
                           for m in ("neighbours+above", "linear+cues")]).to_csv(
        results / FOLDER / "set_metrics.csv", index=False)
    text = report.variants_markdown(results)
    assert "CV criterion (± SD over folds)" in text and "60.0 % ± 5.0" in text
    assert "the cross-validated criterion (every labelled training tool, 3 folds" in text
    # Over the three candidates' shape rows the CV criterion orders them as the real objects
    # do (Spearman 1); the first criterion the other way round (-1).
    assert "over the 3 candidates: the test tools' views -1.00" in text
    assert ": 1.00 over 3" in text
    assert "Its highest candidate, neighbours+above (70.0 %)" in text
    # With the criterion on generated objects: ordered as the real objects (1), and the
    # selection criterion, the mean of the two, in between.
    generated = {"dual+views": 0.3, "neighbours+above": 0.4, "linear+cues": 0.1}
    table = pd.read_csv(results / FOLDER / "variants.csv")
    table["generated_criterion_hit@1"] = table["shape"].map(generated)
    table["selection_hit@1"] = table[["criterion_hit@1", "generated_criterion_hit@1"]].mean(
        axis=1)
    table.to_csv(results / FOLDER / "variants.csv", index=False)
    text = report.variants_markdown(results)
    assert "the generated objects' views 1.00" in text
    assert "the selection criterion (their mean) 0.87" in text
    assert "| criterion: generated objects' views |" in text
    assert "trained on no object made in code" not in text     # none of them is
    # A candidate trained on the generated objects: the correlations are given without it too.
    made = table[table["source"] == "linear+cues"].assign(
        source="generated+linear+gravity", shape="generated+linear+gravity",
        **{"criterion_hit@1": 0.1, "generated_criterion_hit@1": 0.9, "selection_hit@1": 0.5})
    pd.concat([table, made]).to_csv(results / FOLDER / "variants.csv", index=False)
    metrics = pd.read_csv(results / FOLDER / "set_metrics.csv")
    pd.concat([metrics, metrics[metrics["method"] == "linear+cues"].assign(
        method="generated+linear+gravity")]).to_csv(results / FOLDER / "set_metrics.csv",
                                                    index=False)
    text = report.variants_markdown(results)
    assert "over the 4 candidates:" in text
    assert ("over the 3 candidates trained on no object made in code: the test tools' views "
            "-1.00, the generated objects' views 1.00") in text


def test_the_selection_criterion_is_the_mean_of_the_two_and_chooses():
    """The criterion that chooses is the mean of the test tools' and the generated objects'
    criteria (a method with one of them has that one); the candidate with the highest wins,
    the first declared on a tie, a source that is no candidate never."""
    from toolsub.experiments.methods import Source
    from toolsub.studies.real_objects import criterion

    tools = pd.DataFrame({"method": ["a", "b", "c"], "hit@1": [0.6, 0.2, 0.9]})
    generated = pd.DataFrame({"method": ["a", "b"], "hit@1": [0.2, 0.6]})
    chosen = criterion.selection_criterion(tools, generated).set_index("method")
    assert chosen.loc["a", "hit@1"] == pytest.approx(0.4)
    assert chosen.loc["b", "hit@1"] == pytest.approx(0.4)
    assert chosen.loc["c", "hit@1"] == pytest.approx(0.9)
    assert np.isnan(chosen.loc["c", "generated_hit@1"])
    sources = [Source("sa", "a", "m", candidate=True), Source("sb", "b", "m", candidate=True),
               Source("sc", "c", "m", candidate=False)]
    assert criterion.select(chosen.reset_index(), sources) == "sa"     # tie: declared first


def test_the_per_action_table_marks_each_actions_best_and_the_selected_source(tmp_path):
    results = _write_results(tmp_path)
    assert report.per_action_markdown(results) == ""          # before the decomposition
    pd.DataFrame([{"method": method, "action": action, "condition": condition,
                   "hit@1": value, "hit@5": 0.9, "rank": 2.0}
                  for method, cut, scoop in (("dual+views", 0.5, 0.25), ("published", 0.75, 0.1))
                  for action, value in (("cut", cut), ("scoop", scoop))
                  for condition in ("shape", "combined")]
                 ).to_csv(results / FOLDER / "decomposition_actions.csv", index=False)
    lines = report.per_action_markdown(results).splitlines()
    assert lines[0] == "| source | cut | scoop |"
    assert "| dual+views (selected) | 50.0 % | **25.0 %** |" in lines
    assert "| published | **75.0 %** | 10.0 % |" in lines


def test_differences_from_the_paper_carry_their_interval_over_objects():
    """The bold follows the bootstrap over objects, not the p value over sets."""
    from toolsub.experiments.exp3 import paper_pipeline

    paper_features, paper_method = paper_pipeline()
    rows = []
    for features, method, hit in ((paper_features, paper_method, 0),
                                  ("toolsub-esf-stable", "dual+views", 1)):
        for action in ("cut", "scoop"):
            for k in range(4):
                rows += [{"draw": draw, "features": features, "method": method, "seed": 0,
                          "action": action, "set": k, "correct": f"{action}_{k}",
                          "condition": "combined", "hit@1": hit, "hit@5": 1, "rank": 1.0}
                         for draw in (1, 2)]
    posthoc = pd.DataFrame([{"a": f"{paper_features}:{paper_method}",
                             "b": "toolsub-esf-stable:dual+views", "n": 16,
                             "mean_b_minus_a": 1.0, "p_holm": 0.5, "condition": "combined",
                             "metric": metric} for metric in ("hit@1", "hit@5")])
    lines = report.against_paper(posthoc, pd.DataFrame(rows))
    row = next(line for line in lines if "(toolsub-esf-stable)" in line)
    assert "**+100.0 pts (p 0.5)**, +100.0 to +100.0" in row       # p large, interval clear
    assert "| +100.0 pts (p 0.5), +0.0 to +0.0 |" in row           # Hit@5: no difference
    assert "over objects" in lines[0] and "16 sets" in lines[0]
    assert "no intervals" in report.against_paper(posthoc)[0]


def test_a_data_set_of_other_actions_leaves_the_generated_methods_out():
    """The household tests label objects for the six actions alone: on a data set whose
    actions they do not all cover, the methods on the generated objects are left out (and
    named), every other method kept; on the six, or some of them, none is left out."""
    from toolsub.experiments import methods
    from toolsub.studies.real_objects.generated import GeneratedViews, runnable
    from toolsub.studies.real_objects.methods import STUDY

    chosen = methods.for_experiment("exp1", study=STUDY)
    made = {m.name for m in chosen if isinstance(m.features, GeneratedViews)}
    assert len(made) == 5
    kept, left = runnable(chosen, ["turn", "wipe"])
    assert set(left) == made and {m.name for m in kept} == {m.name for m in chosen} - made
    assert runnable(chosen, ["scoop", "cut"]) == (tuple(chosen), [])
