"""The fixed rule per action over the functional cues (``toolsub.models.cue_rule``): it scores
what an action needs on made-up shapes, learns nothing, saves without pickle, refuses what it
cannot score, and is a declared candidate of the real-object study."""

import numpy as np
import pytest

from toolsub.features.cues import CUE_NAMES, cue_row
from toolsub.models import CueRuleScorer, load_scorer
from toolsub.models.cue_rule import CUE_RULES, UnknownRuleError
from test_cues import ball, blade, bowl, box, fork, plate, stick


def rows(*clouds):
    return np.vstack([cue_row(c, seed=0) for c in clouds])


def fitted(action, **kwargs):
    rng = np.random.default_rng(0)
    X = rng.random((8, len(CUE_NAMES)))
    return CueRuleScorer(action, **kwargs).fit(X, np.array([1, 0] * 4))


def test_every_action_of_the_default_table_has_a_rule_of_known_cues():
    from toolsub.actions import ACTIONS

    assert set(CUE_RULES) == set(ACTIONS)
    for action in ACTIONS:
        assert fitted(action).cues() == CUE_RULES[action]


@pytest.mark.parametrize("action, best, others", [
    ("scoop", bowl, (plate, box, stick, fork)),
    ("flip", plate, (bowl, ball, stick)),
    ("rake", fork, (plate, box, ball, stick)),
    ("poke", stick, (bowl, plate, ball, box)),
    ("hit", box, (fork, plate, bowl)),        # a stick, a solid rod, hits too
])
def test_the_shape_that_has_what_an_action_needs_scores_highest(action, best, others):
    scores = fitted(action).score(rows(best(), *(make() for make in others)))
    assert scores[0] > scores[1:].max()
    assert ((scores >= 0) & (scores <= 1)).all()


def test_an_edge_and_a_thin_body_speak_for_cutting():
    scores = fitted("cut").score(rows(blade(edge=True), box(), ball()))
    assert scores[0] > scores[1:].max()


def test_the_score_is_the_mean_of_the_actions_cues_and_ignores_the_training_data():
    rng = np.random.default_rng(3)
    X = rng.random((5, len(CUE_NAMES)))
    X[:, CUE_NAMES.index("tines")] = [0, 2, 3, 6, 9]      # a count, capped at 6 by the cue
    tines, gaps, long = (CUE_NAMES.index(c) for c in ("tines", "tine_gaps", "elongation"))
    expected = (np.minimum(X[:, tines] / 6, 1) + X[:, gaps] + X[:, long]) / 3
    one = fitted("rake").score(X)
    other = CueRuleScorer("rake").fit(rng.random((3, len(CUE_NAMES))) * 5, [0, 1, 1]).score(X)
    np.testing.assert_allclose(one, expected)
    assert one.tobytes() == other.tobytes()


def test_a_users_own_action_brings_its_own_rule_and_not_counts_one_minus_a_cue():
    scorer = fitted("sweep", rules={"sweep": ("flat_area", "not elongation")})
    X = np.zeros((1, len(CUE_NAMES)))
    X[0, CUE_NAMES.index("flat_area")], X[0, CUE_NAMES.index("elongation")] = 0.2, 0.6
    np.testing.assert_allclose(scorer.score(X), [(0.2 + 0.4) / 2])


def test_it_saves_and_loads_without_pickle(tmp_path):
    scorer = fitted("poke", rules={"poke": ("tip_taper",)})
    scorer.save(tmp_path / "rule.npz")
    again = load_scorer(tmp_path / "rule.npz")
    X = np.random.default_rng(1).random((4, len(CUE_NAMES)))
    assert again.cues() == ("tip_taper",)
    assert again.score(X).tobytes() == scorer.score(X).tobytes()


@pytest.mark.parametrize("action, rules, message", [
    ("sweep", None, "no cue rule for the action 'sweep'"),
    ("poke", {"poke": ("sharpness",)}, "must name cues"),
    ("poke", {"poke": ()}, "must name cues"),
    ("poke", {"poke": ("not sharpness",)}, "must name cues"),
])
def test_an_action_without_a_rule_or_an_unknown_cue_is_refused_by_name(action, rules, message):
    with pytest.raises(UnknownRuleError, match=message):
        fitted(action, rules=rules)


def test_it_reads_the_cues_block_only():
    with pytest.raises(ValueError, match="columns of the cues block"):
        CueRuleScorer("hit").fit(np.ones((4, 5)), [0, 1, 0, 1])
    scorer = fitted("hit")
    with pytest.raises(ValueError, match="expected"):
        scorer.score(np.ones((2, 5)))


def test_it_is_a_declared_candidate_of_the_real_object_study():
    from toolsub.experiments import methods
    from toolsub.shape_methods import CUES
    from toolsub.studies.real_objects import methods as study  # noqa: F401  (registers them)
    from toolsub.studies.real_objects.banks import BankFeatures

    entry = methods.get("rule+cues")
    assert entry.features == BankFeatures.of(CUES) and not entry.seeded and entry.params == {}
    source = methods.source("rule+cues")
    assert source.candidate and source.shape == "rule+cues"
    assert isinstance(entry.build("shape", None, "fast", 0, "scoop"), CueRuleScorer)
