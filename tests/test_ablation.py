"""The ablation study's pieces: variants as data, shared fits, the tables, best-of-N selection,
and its QUICK run (the session's fixture)."""

import itertools
import json

import numpy as np
import pandas as pd
import pytest

from toolsub.actions import ACTIONS
from toolsub.studies.ablation import variants as ablation
from toolsub.studies.ablation.variants import BASELINE, Variant


def test_expected_best_of_n_is_the_mean_maximum_over_every_subset():
    values = [0.61, 0.70, 0.55, 0.73, 0.66, 0.70]
    for n in range(1, len(values) + 1):
        brute = np.mean([max(c) for c in itertools.combinations(values, n)])
        assert ablation.expected_best_of(values, n) == pytest.approx(brute)
    assert ablation.expected_best_of(values, 1) == pytest.approx(np.mean(values))
    with pytest.raises(ValueError):
        ablation.expected_best_of(values, 7)


def test_variants_are_named_uniquely_and_selected_by_name():
    names = [v.name for v in ablation.SHAPE_VARIANTS + ablation.OPTIONAL_VARIANTS]
    assert len(names) == len(set(names)) and names[0] == BASELINE.name
    chosen = ablation.select(ablation.SHAPE_VARIANTS, ["redraw", "schedule=paper"])
    assert [v.name for v in chosen] == ["baseline", "redraw", "schedule=paper"]
    assert "schedule=paper" not in [v.name for v in ablation.select(ablation.SHAPE_VARIANTS,
                                                                     [])]
    with pytest.raises(ValueError, match="unknown variants"):
        ablation.select(ablation.SHAPE_VARIANTS, ["pairing=magic"])


def test_scoring_only_variants_share_the_baselines_fit(monkeypatch):
    class Table:
        features = np.zeros((4, 3))
        labels = np.array([1, 1, 0, 0])
        objects = ("a", "b", "c", "d")

    monkeypatch.setattr(ablation.datasets, "shape_train", lambda action, clean: Table())
    monkeypatch.setattr(ablation.datasets, "shape_anchor_examples",
                        lambda action, clean: Table())
    variants = ablation.select(ablation.SHAPE_VARIANTS, ["mc-dropout", "anchor=released",
                                                         "redraw"])
    cells = ablation.training_cells(variants, seeds=range(3), data="d")
    assert len(cells) == 2 * 6 * 3                       # two fits: baseline's and redraw's
    shared = [c for c in cells if not c.params["config"]["redraw_pairs"]]
    assert {tuple(v[0] for v in c.params["variants"]) for c in shared} == {
        ("baseline", "mc-dropout", "anchor=released")}
    costly = Variant("slow", "schedule", "slow", schedule="scaled", seeds=1)
    cells = ablation.training_cells((BASELINE, costly), seeds=range(3), data="d")
    assert sum(c.params["schedule"] == "scaled" for c in cells) == 6      # one seed per action
    assert len({c.key for c in cells}) == len(cells)


def test_variant_table_pairs_seeds_and_reports_the_gap():
    rng = np.random.default_rng(0)
    rows = []
    for variant, shift in (("baseline", 0.0), ("redraw", 0.2)):
        for seed in range(4):
            for action in ACTIONS:
                labels = rng.integers(0, 2, 30)
                noise = rng.uniform(0, 1, 30)
                score = np.where(noise < 0.6 + shift, labels, 1 - labels).astype(float)
                rows.append(pd.DataFrame({"protocol": "paper", "method": variant,
                                          "seed": seed, "action": action, "item": range(30),
                                          "label": labels, "score": score}))
    scores = pd.concat(rows)
    table = ablation.variant_table(scores, ablation.select(ablation.SHAPE_VARIANTS,
                                                           ["redraw"]), released=0.8)
    base, redraw = table.iloc[0], table.iloc[1]
    assert base["seeds"] == 4 and np.isnan(base.get("difference", np.nan))
    assert redraw["difference"] == pytest.approx(redraw["accuracy"] - base["accuracy"])
    assert 0.1 < redraw["difference"] < 0.3 and redraw["p_paired"] < 0.01
    assert redraw["gap_to_released"] == pytest.approx(0.8 - redraw["accuracy"])
    best = ablation.best_of_n(scores, "baseline", [1, 2, 4, 9])
    assert list(best["n"]) == [1, 2, 4]                   # 9 > the 4 seeds run
    assert best["accuracy"].iloc[0] == pytest.approx(base["accuracy"])


def test_variants_named_in_the_settings_apply_to_each_study():
    from toolsub.errors import ToolsubError
    from toolsub.studies.ablation.run import chosen_variants

    names = ("pairing=same-label",)
    assert [v.name for v in chosen_variants(names, ablation.SHAPE_VARIANTS)] == [
        "baseline", "pairing=same-label"]
    assert [v.name for v in chosen_variants(names, ablation.MATERIAL_VARIANTS,
                                            optional=())] == ["baseline"]
    assert [v.name for v in chosen_variants(("mc-dropout",), ablation.MATERIAL_VARIANTS,
                                            optional=())] == ["baseline", "mc-dropout"]
    with pytest.raises(ToolsubError, match="unknown"):
        chosen_variants(("pairing=magic",), ablation.SHAPE_VARIANTS)
    assert len(chosen_variants((), ablation.SHAPE_VARIANTS)) == len(ablation.SHAPE_VARIANTS)


def test_a_baseline_only_table_has_every_column():
    """VARIANTS naming only shape variants leaves the material study its baseline alone: its
    table must still carry the columns the driver prints (this was a KeyError)."""
    rows = [{"protocol": "p", "method": "baseline", "seed": s, "action": a, "item": i,
             "label": i % 2, "score": (i * 7 + s) % 10 / 10}
            for s in range(3) for a in ACTIONS for i in range(10)]
    table = ablation.variant_table(pd.DataFrame(rows), (BASELINE,), 0.85)
    for column in ("variant", "seeds", "accuracy", "sd", "difference", "p_paired",
                   "gap_to_released"):
        assert column in table.columns
    assert table["difference"].isna().all()


@pytest.mark.slow
@pytest.mark.data
def test_quick_ablation_writes_its_tables(quick_results):
    results, _ = quick_results
    folder = results / "ablation"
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
    run = json.loads((folder / "run.json").read_text())
    assert abs(run["released_accuracy"] - 0.7944) < 1e-3
    assert abs(run["material_released_accuracy"] - 296 / 348) < 1e-4
    material = pd.read_csv(folder / "material_variants.csv")
    assert list(material["variant"]) == ["baseline", "mc-dropout"]
    material_scores = pd.read_csv(folder / "material_scores.csv")
    # Each of the 58 readings is scored once per variant and action, by the fold holding it out.
    assert len(material_scores) == 2 * 6 * 58 and material_scores.groupby(
        ["method", "action"])["item"].nunique().eq(58).all()
