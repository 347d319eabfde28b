"""Metrics and statistics on hand-made cases whose answers are known."""

import numpy as np
import pandas as pd
import pytest

from toolsub import metrics, stats
from toolsub.errors import ToolsubError


def test_accuracy_at_threshold():
    assert metrics.accuracy([0.9, 0.5, 0.49, 0.1], [1, 1, 0, 1]) == 0.75
    with pytest.raises(ValueError):
        metrics.accuracy([0.1], [1, 0])


def test_rank_and_hits_without_ties():
    scores = [0.2, 0.9, 0.5, 0.7]
    assert metrics.expected_rank(scores, 2) == 3.0
    assert metrics.hit_at_k(scores, 2, 1) == 0.0 and metrics.hit_at_k(scores, 2, 3) == 1.0
    assert metrics.expected_rank(scores, 1) == 1.0


def test_the_metrics_of_many_sets_at_once_are_those_of_each_set():
    # Scores drawn from a few values, so that most sets hold ties, some at the correct one.
    rng = np.random.default_rng(5)
    scores = rng.integers(0, 4, size=(300, 10)) / 4.0
    correct = rng.integers(0, 10, size=300)
    together = metrics.set_metrics_of_sets(scores, correct)
    for i in range(len(scores)):
        alone = metrics.set_metrics(scores[i], int(correct[i]))
        assert {k: float(v[i]) for k, v in together.items()} == alone     # exactly equal
    with pytest.raises(ValueError, match="NaN"):
        metrics.set_metrics_of_sets([[0.1, np.nan]], [0])
    with pytest.raises(IndexError):
        metrics.set_metrics_of_sets([[0.1, 0.2]], [2])


def test_ties_count_as_their_expectation():
    # The correct tool (index 0) ties with two others and one is higher: positions 2, 3 or 4.
    scores = [0.5, 0.5, 0.9, 0.5, 0.1]
    assert metrics.expected_rank(scores, 0) == 3.0
    assert metrics.hit_at_k(scores, 0, 1) == 0.0
    assert metrics.hit_at_k(scores, 0, 2) == pytest.approx(1 / 3)
    assert metrics.hit_at_k(scores, 0, 3) == pytest.approx(2 / 3)
    assert metrics.hit_at_k(scores, 0, 4) == 1.0
    # All tied (a constant scorer): rank 5.5 of 10, Hit@1 0.1, Hit@5 0.5, as random ranking.
    flat = np.zeros(10)
    assert metrics.set_metrics(flat, 7) == {"rank": 5.5, "hit@1": 0.1, "hit@5": 0.5}


def test_drawn_sets_follow_the_rules_and_the_seed():
    names = [f"o{i}" for i in range(30)]
    actions = [("hit",) if i < 8 else ("scoop",) for i in range(30)]
    sets = metrics.draw_sets(names, actions, "hit", np.random.default_rng(3))
    assert len(sets) == 6 and len({s.correct for s in sets}) == 6
    for s in sets:
        assert len(s.members) == 10 == len(set(s.members))
        assert [m for m in s.members if "hit" in actions[names.index(m)]] == [s.correct]
        assert s.members[s.correct_position] == s.correct
    again = metrics.draw_sets(names, actions, "hit", np.random.default_rng(3))
    assert again == sets
    with pytest.raises(ToolsubError, match="need 6"):
        metrics.draw_sets(names[:12], actions[:12], "scoop", np.random.default_rng(0))


def frame_of(values: dict[str, list[float]]) -> pd.DataFrame:
    return pd.DataFrame([{"subject": i, "condition": c, "value": v}
                         for c, vs in values.items() for i, v in enumerate(vs)])


def test_rm_anova_matches_a_hand_computation():
    data = {"a": [1.0, 2, 3, 4, 5], "b": [2.0, 3, 5, 5, 6], "c": [4.0, 4, 6, 7, 9]}
    table = stats.rm_anova(frame_of(data), "value", "subject", "condition")
    x = np.array(list(data.values())).T  # subjects x conditions
    grand = x.mean()
    ss_cond = x.shape[0] * ((x.mean(axis=0) - grand) ** 2).sum()
    ss_subj = x.shape[1] * ((x.mean(axis=1) - grand) ** 2).sum()
    ss_err = ((x - grand) ** 2).sum() - ss_cond - ss_subj
    f = (ss_cond / 2) / (ss_err / 8)
    assert table.loc[0, "F"] == pytest.approx(f)
    assert (table.loc[0, "df_num"], table.loc[0, "df_den"]) == (2, 8)
    assert table.loc[0, "subjects"] == 5


def test_paired_posthoc_sees_a_consistent_shift_that_tukey_misses():
    rng = np.random.default_rng(0)
    base = rng.normal(0, 5, 20)          # large differences between subjects
    data = {"x": base, "y": base + 1 + rng.normal(0, 0.1, 20)}
    frame = frame_of(data)
    paired = stats.paired_posthoc(frame, "value", "subject", "condition")
    assert paired.loc[0, "p_holm"] < 1e-6 and paired.loc[0, "effect"] > 3
    assert paired.loc[0, "mean_b_minus_a"] == pytest.approx(1, abs=0.1)
    tukey = stats.tukey_hsd(frame, "value", "condition")
    assert float(tukey.loc[0, "p_adj"]) > 0.3
    wilcoxon = stats.paired_posthoc(frame, "value", "subject", "condition", test="wilcoxon")
    assert wilcoxon.loc[0, "effect"] == 1.0 and wilcoxon.loc[0, "p_holm"] < 1e-4
    assert len(stats.significant(paired)) == 1


def test_holm_adjustment():
    np.testing.assert_allclose(stats.holm([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06])
