"""Ties in a ranking: the rule (neighbours less than 0.1 apart in log-odds), and what `toolsub
rank` shows of them and of the model's estimate in the table, the JSON and the page. Fast: the
model set is a nearest-neighbour vote (no training), whose scores tie by construction."""

import json
import re

import numpy as np
import pytest

from factories import write_ply
from toolsub.cli import main
from toolsub.estimate import cross_validated_estimate
from toolsub.features.steps import EsfStep, Features
from toolsub.models import SuperquadricNeighbourVoteScorer
from toolsub.modelset import ModelSet
from toolsub.substitution import TIE_LOGIT_TOLERANCE, logit, tie_groups
from toolsub.toolmodel import ModalityModel, ToolModel


def p(log_odds):
    """The score whose log-odds is ``log_odds``."""
    return 1 / (1 + np.exp(-np.asarray(log_odds, dtype=float)))


# --- the rule ----------------------------------------------------------------------------------

def test_neighbours_closer_than_the_tolerance_chain_into_one_group():
    combined = p([5.0, 4.95, 4.9, 4.7, 1.0, 0.9001, -3.0])
    assert tie_groups(combined, range(7)) == [[0, 1, 2], [3], [4, 5], [6]]


def test_a_step_of_the_tolerance_or_more_is_not_a_tie():
    step = TIE_LOGIT_TOLERANCE + 1e-6
    assert tie_groups(p([2.0, 2.0 - step, 2.0 - 2 * step]), range(3)) == [[0], [1], [2]]
    step = TIE_LOGIT_TOLERANCE - 1e-6
    assert tie_groups(p([2.0, 2.0 - step, 2.0 - 2 * step]), range(3)) == [[0, 1, 2]]


def test_scores_of_exactly_one_or_zero_tie_and_unscored_candidates_form_one_group():
    combined = np.array([1.0, 1.0, 0.999999, 0.0, 0.0, np.nan, np.nan])
    assert logit(1.0) == np.inf and logit(0.0) == -np.inf and np.isnan(logit(np.nan))
    assert tie_groups(combined, range(7)) == [[0, 1], [2], [3, 4], [5, 6]]


def test_scores_that_print_alike_still_order_by_their_log_odds():
    # 0.99995 and 0.99990 both print as 1.000; their log-odds are 9.90 and 9.21.
    assert f"{logit(0.99995):.2f}" == "9.90" and f"{logit(0.9999):.2f}" == "9.21"
    assert tie_groups(np.array([0.99995, 0.9999]), [0, 1]) == [[0], [1]]


# --- the command line ----------------------------------------------------------------------------

def stick(rng, length=4.0, n=400):
    return (rng.uniform(-0.5, 0.5, (n, 3)) * [length, 0.4, 0.4]).astype(np.float32)


def cube(rng, n=400):
    return rng.uniform(-0.5, 0.5, (n, 3)).astype(np.float32)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """A model set whose "stir" shape model is a 3-nearest-neighbour vote on the ESF of 4
    sticks (suitable) and 4 cubes, with its estimate recorded as `toolsub train` records it;
    and candidates: 3 sticks, 2 cubes (each class scores alike: ties)."""
    root = tmp_path_factory.mktemp("ties")
    rng = np.random.default_rng(3)
    clouds = [stick(rng) for _ in range(4)] + [cube(rng) for _ in range(4)]
    step = EsfStep(seed=0, draws=1)
    X = Features("esf", step(clouds).values)
    y = np.array([1] * 4 + [0] * 4)
    names = [f"t{i}" for i in range(8)]
    scorer = SuperquadricNeighbourVoteScorer(k=3).fit(X, y)
    estimate = cross_validated_estimate(scorer, X, y, names, seed=0)
    facts = {"source": "test", "estimate": estimate}
    ModelSet([ToolModel("stir", ModalityModel(scorer, step, facts))]).save(root / "models")
    weak = {**estimate, "auc": 0.55, "weak": True}
    ModelSet([ToolModel("stir", ModalityModel(scorer, step, {"estimate": weak}))]).save(
        root / "weak")
    few = {"status": "too few examples", "positives": 2, "negatives": 5}
    ModelSet([ToolModel("stir", ModalityModel(scorer, step, {"estimate": few}))]).save(
        root / "few")
    for name, points in [("s1", stick(rng)), ("c1", cube(rng)), ("s2", stick(rng)),
                         ("s3", stick(rng)), ("c2", cube(rng))]:
        write_ply(root / "cands" / f"{name}.ply", points)
    return root


def rank(scene, *extra, models="models"):
    return ["rank", "--action", "stir", "--models", str(scene / models), str(scene / "cands"),
            *extra]


def test_the_table_shows_shared_ranks_and_says_how_many_share_the_top(scene, capsys):
    assert main(rank(scene)) == 0
    out, err = capsys.readouterr()
    rows = re.findall(r"^\s+(\d+)\s+(\S+)\s+\S+\s+(\S+).*?(tied \((\d+)\))?$", out, re.M)
    assert [(r[0], r[1]) for r in rows] == [("1", "s1"), ("1", "s2"), ("1", "s3"),
                                            ("4", "c1"), ("4", "c2")]   # input order kept
    assert [r[4] for r in rows] == ["3", "3", "3", "2", "2"]
    assert "log-odds" in out.splitlines()[1]
    assert len(out.strip().splitlines()) == 2 + 5          # the table is still a table
    assert "toolsub: note: 3 candidates share the top score 0.875 (log-odds 1.95, " in err
    assert "the order among them is not informative" in err
    assert "1 more group of tied candidates" in err


def test_the_json_shares_ranks_and_lists_the_ties(scene, tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(rank(scene, "--format", "json", "-o", str(out))) == 0
    data = json.loads(out.read_text())
    assert [(c["rank"], c["name"]) for c in data["candidates"]] == \
        [(1, "s1"), (1, "s2"), (1, "s3"), (4, "c1"), (4, "c2")]
    assert set(data["candidates"][0]) == {"rank", "name", "combined", "shape", "material",
                                          "basis"}
    ties = data["ties"]
    assert ties["top"] == 3 and ties["logit_tolerance"] == TIE_LOGIT_TOLERANCE
    assert [(g["rank"], g["tied"], g["names"]) for g in ties["groups"]] == \
        [(1, 3, ["s1", "s2", "s3"]), (4, 2, ["c1", "c2"])]
    assert data["summary"][0]["text"].startswith("3 candidates share the top score")
    assert data["estimate"]["status"] == "ok" and data["estimate"]["auc"] == 1.0
    assert data["provenance"]["shape"]["training_data"]["estimate"] == data["estimate"]


def test_the_page_marks_tied_ranks_and_carries_the_summary(scene, tmp_path, capsys):
    page = tmp_path / "r.html"
    assert main(rank(scene, "--format", "html", "-o", str(page))) == 0
    text = page.read_text()
    cells = re.findall(r'<td class="rank tied">([^<]*)</td>', text)
    assert cells == ["1=", "1=", "1=", "4=", "4="]
    assert text.count('class="candidate"') == 5 and text.count('data-tied="3"') == 3
    assert "3 candidates share the top score 0.875" in text
    assert "cross-validated estimate" in text


def test_the_same_inputs_give_the_same_ranking_and_a_top_cuts_a_group(scene, capsys):
    assert main(rank(scene, "--format", "json")) == 0
    first = capsys.readouterr().out
    assert main(rank(scene, "--format", "json")) == 0
    assert capsys.readouterr().out == first
    assert main(rank(scene, "--top", "2")) == 0
    out, err = capsys.readouterr()
    assert out.count("tied (3)") == 2 and "3 candidates share the top score" in err


def test_rank_reports_the_estimate_and_warns_when_weak_or_missing(scene, capsys):
    assert main(rank(scene)) == 0
    err = capsys.readouterr().err
    assert "stir: shape model: cross-validated estimate (4 folds by object, seed 0): " \
           "AUC 1.00" in err and "warning" not in err
    assert main(rank(scene, models="weak")) == 0
    warnings = [l for l in capsys.readouterr().err.splitlines() if "warning" in l]
    assert len(warnings) == 1 and "is weak: cross-validated AUC 0.55 (below 0.7)" in warnings[0]
    assert main(rank(scene, "--format", "json", models="few")) == 0
    captured = capsys.readouterr()
    assert "too few training objects to estimate" in captured.err
    assert json.loads(captured.out)["summary"][-1]["kind"] == "warning"


def test_released_models_say_nothing_of_an_estimate(scene, capsys, monkeypatch):
    # A model whose training data has no estimate (the released networks): no line about it.
    folder = scene / "plain"
    model = ModelSet.load(scene / "models")["stir"]
    ModelSet([ToolModel("stir", ModalityModel(model.shape.scorer, model.shape.step, {}))]) \
        .save(folder)
    assert main(rank(scene, models="plain")) == 0
    assert "estimate" not in capsys.readouterr().err


def test_esf_draws_are_refused_where_the_shape_step_is_not_esf(tmp_path, capsys):
    """`--esf-draws` re-draws an ESF step; on descriptor blocks (the shipped variant's kind)
    or a model with no shape part it would change nothing, and is refused, exit code 2."""
    from toolsub.features.descriptors import DescriptorStep
    from toolsub.models import NeighbourScorer

    rng = np.random.default_rng(5)
    clouds = [stick(rng) for _ in range(3)] + [cube(rng) for _ in range(3)]
    step = DescriptorStep(parts=("d2", "extent"))
    scorer = NeighbourScorer(k=1).fit(step(clouds), np.array([1] * 3 + [0] * 3))
    ModelSet([ToolModel("stir", ModalityModel(scorer, step))]).save(tmp_path / "models")
    write_ply(tmp_path / "cands" / "s1.ply", stick(rng))
    args = ["rank", "--action", "stir", "--models", str(tmp_path / "models"),
            str(tmp_path / "cands")]
    assert main(args) == 0
    capsys.readouterr()
    assert main(args + ["--esf-draws", "4"]) == 2
    err = capsys.readouterr().err
    assert f"computes {step.kind!r} features, not ESF alone" in err and "leave it out" in err
