"""The cross-validated estimate of a new action's model: its folds, its numbers, its words,
and `toolsub train` recording and printing it (the training tests are slow: they fit
networks)."""

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from factories import write_ply
from toolsub.cli import main
from toolsub.estimate import (MIN_PER_CLASS, POOL_SET_SIZE, auc, cross_validated_estimate,
                              fold_of_rows, pool_measures, summary_line, warning_line)
from toolsub.models import SuperquadricNeighbourVoteScorer


def separable(rng, good=5, bad=12, width=6):
    """Two well-separated clusters: suitable rows near +2, unsuitable near -2."""
    X = np.vstack([rng.normal(2, 0.3, (good, width)), rng.normal(-2, 0.3, (bad, width))])
    return X, np.array([1] * good + [0] * bad)


def test_folds_hold_out_both_classes_and_never_split_an_object():
    y = np.array([1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0])
    groups = ["a", "a", "b", "c", "d", "d", "e", "f", "g", "h", "i"]
    fold = fold_of_rows(y, groups, seed=4)
    assert fold.max() + 1 == 3                  # min(5, 3 suitable objects, 6 unsuitable)
    for k in range(3):
        assert set(y[fold == k]) == {0, 1}
    assert fold[0] == fold[1] and fold[4] == fold[5]
    assert (fold_of_rows(y, groups, seed=4) == fold).all()          # seeded
    assert fold_of_rows(np.array([1, 1, 0, 0, 0]), list("abcde"), seed=0) is None


def test_the_estimate_of_a_good_scorer_is_high_and_repeats_with_its_seed(rng):
    X, y = separable(rng)
    names = [f"cloud{i}" for i in range(len(y))]
    estimate = cross_validated_estimate(SuperquadricNeighbourVoteScorer(k=3), X, y, names, seed=1)
    assert estimate["status"] == "ok" and estimate["folds"] == 5
    assert estimate["auc"] == 1.0 and estimate["median_rank"] == 1.0
    assert estimate["ranked_first"] == 1.0 and not estimate["weak"]
    assert sum(estimate["held_out_negatives"]) == 12        # every unsuitable cloud once
    assert cross_validated_estimate(SuperquadricNeighbourVoteScorer(k=3), X, y, names,
                                    seed=1) == estimate
    json.dumps(estimate, allow_nan=False)                   # fit for the manifest


def test_a_scorer_that_learns_nothing_is_called_weak(rng):
    X = rng.normal(size=(20, 4))
    y = np.array([1, 0] * 10)
    estimate = cross_validated_estimate(SuperquadricNeighbourVoteScorer(k=3), X, y, seed=0)
    assert estimate["auc"] < 0.7 and estimate["weak"] and estimate["median_rank"] > 1
    line = warning_line(estimate, "shape", "ladle")
    assert line.startswith("the shape model of 'ladle' is weak: cross-validated AUC")


def test_too_few_objects_give_a_record_saying_so(rng):
    X, y = separable(rng, good=MIN_PER_CLASS - 1, bad=6)
    estimate = cross_validated_estimate(SuperquadricNeighbourVoteScorer(k=1), X, y, seed=0)
    assert estimate["status"] == "too few examples"
    assert estimate["positives"] == 2 and estimate["negatives"] == 6
    assert "no estimate of quality: 2 suitable and 6 unsuitable" in summary_line(estimate,
                                                                                  "shape")
    assert "too few training objects" in warning_line(estimate, "shape", "ladle")


def test_auc_counts_ties_half():
    from sklearn.metrics import roc_auc_score

    good, bad = np.array([0.9, 0.5, 0.5]), np.array([0.5, 0.1, 0.7, 0.5])
    expected = roc_auc_score([1] * 3 + [0] * 4, np.concatenate([good, bad]))
    assert auc(good, bad) == pytest.approx(expected)


def _enumerated(higher, tied, size):
    """Hit@1 and Hit@5 of an object over every set of nine drawn from a pool of ``size``
    (``higher`` above it, ``tied`` as high), each counted as experiment 3 counts a set."""
    from itertools import combinations

    from toolsub.metrics import set_metrics

    pool = [2.0] * higher + [1.0] * tied + [0.0] * (size - higher - tied)
    sets = [set_metrics(np.array([1.0] + [pool[i] for i in drawn]), 0)
            for drawn in combinations(range(size), POOL_SET_SIZE - 1)]
    return np.mean([s["hit@1"] for s in sets]), np.mean([s["hit@5"] for s in sets])


@pytest.mark.parametrize("higher, tied", [(0, 0), (3, 0), (6, 0), (2, 3), (0, 12), (12, 0)])
def test_the_pool_measures_are_the_chances_of_a_set_drawn_from_the_pool(higher, tied):
    measures = pool_measures(np.array([higher]), np.array([tied]), 12)
    hit1, hit5 = _enumerated(higher, tied, 12)
    assert measures["set_size"] == POOL_SET_SIZE
    assert measures["hit@1"] == pytest.approx(hit1, abs=1e-4)
    assert measures["hit@5"] == pytest.approx(hit5, abs=1e-4)
    assert measures["median_rank"] == 1 + higher + tied / 2


def test_the_pool_measures_average_the_held_out_objects_and_fit_a_small_pool():
    both = pool_measures(np.array([0, 3]), np.array([0, 0]), 12)
    assert both["hit@1"] == pytest.approx((1 + _enumerated(3, 0, 12)[0]) / 2, abs=1e-4)
    assert both["median_rank"] == 2.5
    assert pool_measures(np.array([0]), np.array([0]), 4)["set_size"] == 5  # the set is the pool


def test_a_pool_like_the_suitable_shapes_makes_the_estimate_say_it_will_rank_poorly(rng):
    X, y = separable(rng)
    names = [f"cloud{i}" for i in range(len(y))]
    scorer = SuperquadricNeighbourVoteScorer(k=3)
    far = cross_validated_estimate(scorer, X, y, names, seed=1, pool=rng.normal(-2, 0.3, (30, 6)),
                                   pool_source="cubes")
    assert far["pool"]["hit@1"] == 1.0 and far["pool"]["objects"] == 30 and not far["weak"]
    assert "among 30 other shapes (cubes)" in summary_line(far, "shape")
    assert warning_line(far, "shape", "ladle") is None
    # Other shapes as the suitable ones are: AUC 1 against the negatives given, and yet a
    # held-out suitable object seldom comes first among the pool.
    near = cross_validated_estimate(scorer, X, y, names, seed=1, pool=rng.normal(2, 0.3, (30, 6)))
    assert near["auc"] == 1.0 and near["pool"]["hit@1"] < 0.5 and near["weak"]
    assert "will rank poorly among shapes it was not shown" in warning_line(near, "shape",
                                                                             "ladle")
    json.dumps(near, allow_nan=False)


# --- toolsub train -----------------------------------------------------------------------------

def clouds(folder: Path, kind: str, count: int, seed: int) -> Path:
    rng = np.random.default_rng(seed)
    size = (4, 0.4, 0.4) if kind == "stick" else (1, 1, 1)
    for i in range(count):
        points = rng.uniform(-0.5, 0.5, (400, 3)) * np.array(size)
        write_ply(folder / f"{kind}_{i}.ply", points.astype(np.float32))
    return folder


@pytest.mark.slow
def test_train_records_prints_and_ranks_with_the_estimate(tmp_path, capsys, monkeypatch):
    good = clouds(tmp_path / "good", "stick", 3, 0)
    bad = clouds(tmp_path / "bad", "cube", 3, 1)
    # A cache of its own: the files are counted, and other tests run beside this one.
    monkeypatch.setenv("TOOLSUB_CACHE", str(tmp_path / "cache"))
    cache = tmp_path / "cache" / "esf"
    assert main(["train", "--action", "stir", "--suitable", str(good), "--unsuitable", str(bad),
                 "-o", str(tmp_path / "m"), "--method", "paper", "--schedule", "quick",
                 "--no-pool"]) == 0
    out = capsys.readouterr().out
    assert "other shapes" not in out
    assert "estimate: shape: cross-validated estimate (3 folds by object, seed 0): AUC" in out
    manifest = json.loads((tmp_path / "m" / "manifest.json").read_text())
    estimate = manifest["models"][0]["training_data"]["estimate"]
    assert estimate["status"] == "ok" and estimate["folds"] == 3
    assert estimate["positives"] == 3 and estimate["negatives"] == 3
    assert sum(estimate["held_out_negatives"]) == 3
    cached = len(list(cache.glob("*.npy")))
    # Too few suitable clouds for an estimate: trained, recorded and said; no fold refits.
    assert main(["train", "--action", "roll", "--suitable", str(good / "stick_0.ply"),
                 str(good / "stick_1.ply"), "--unsuitable", str(bad), "-o",
                 str(tmp_path / "m"), "--method", "paper", "--schedule", "quick"]) == 0
    captured = capsys.readouterr()
    assert len(list(cache.glob("*.npy"))) == cached        # the ESF rows were reused
    assert "toolsub: warning: the shape model of 'roll' has too few training objects" \
        in captured.err
    assert main(["rank", "--action", "stir", "--models", str(tmp_path / "m"), str(good),
                 str(bad), "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["estimate"] == estimate
    assert main(["rank", "--action", "roll", "--models", str(tmp_path / "m"), str(good)]) == 0
    assert "too few training objects" in capsys.readouterr().err


@pytest.mark.slow
def test_no_estimate_skips_it_and_says_so(tmp_path, capsys):
    good = clouds(tmp_path / "good", "stick", 3, 2)
    bad = clouds(tmp_path / "bad", "cube", 3, 3)
    assert main(["train", "--action", "stir", "--suitable", str(good), "--unsuitable", str(bad),
                 "--no-estimate", "-o", str(tmp_path / "m"), "--schedule", "quick"]) == 0
    assert "skipped: trained with --no-estimate" in capsys.readouterr().out
    manifest = json.loads((tmp_path / "m" / "manifest.json").read_text())
    assert manifest["models"][0]["training_data"]["estimate"]["status"] == "skipped"


# --- toolsub train --method --------------------------------------------------------------------

def test_train_method_trains_a_registered_method_on_views_and_scores_with_its_step(
        tmp_path, capsys):
    """A study method that trains on views from above (the cue model): trained on a small
    folder in seconds, saved with its step, and the saved step computes on a cloud the very
    row the training used for it."""
    from toolsub.io.ply import read_points
    from toolsub.modelset import ModelSet
    from toolsub.shape_methods import BANK_VIEWS
    from toolsub.train import method_rows, shape_method

    good = clouds(tmp_path / "good", "stick", 4, 5)
    bad = clouds(tmp_path / "bad", "cube", 4, 6)
    pool = clouds(tmp_path / "pool", "stick", 6, 9)      # other shapes, like the suitable
    assert main(["train", "--action", "stir", "--suitable", str(good), "--unsuitable", str(bad),
                 "--method", "linear+cues", "--pool", str(pool), "-o", str(tmp_path / "m")]) == 0
    captured = capsys.readouterr()
    assert "estimate: shape: cross-validated estimate" in captured.out
    assert "among 6 other shapes (the 6 --pool clouds)" in captured.out
    assert "will rank poorly among shapes it was not shown" in captured.err
    model = ModelSet.load(tmp_path / "m")["stir"]
    assert model.shape.training_data["method"] == "linear+cues"
    assert model.shape.training_data["estimate"]["pool"]["objects"] == 6
    assert model.shape.step.kind == "descriptors:cues"
    files = sorted(good.glob("*.ply")) + sorted(bad.glob("*.ply"))
    X, owner, step = method_rows(shape_method("linear+cues"), files)
    assert len(X.values) == len(files) * (1 + BANK_VIEWS)           # each cloud and its views
    first = np.flatnonzero(owner == 0)[0]
    np.testing.assert_array_equal(model.shape.step([read_points(files[0])]).values[0],
                                  X.values[first])
    assert main(["rank", "--action", "stir", "--models", str(tmp_path / "m"), str(good),
                 str(bad), "--format", "json"]) == 0
    ranked = json.loads(capsys.readouterr().out)["candidates"]
    assert {c["name"] for c in ranked[:4]} == {f"stick_{i}" for i in range(4)}


def test_train_method_shipped_without_a_shipped_set_says_to_make_it(tmp_path, capsys,
                                                                    monkeypatch):
    from toolsub import datasets

    monkeypatch.setattr(datasets, "toolsub_models_dir", lambda: tmp_path / "none")
    good = clouds(tmp_path / "good", "stick", 3, 7)
    bad = clouds(tmp_path / "bad", "cube", 3, 8)
    assert main(["train", "--action", "stir", "--suitable", str(good), "--unsuitable", str(bad),
                 "--method", "shipped", "-o", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert "--method shipped: no model set in" in err and "run `make models` first" in err
    assert not (tmp_path / "m").exists()


@pytest.mark.parametrize("args, message", [
    (["--method", "published"], "not a shape method that trains on clouds; give one of"),
    (["--method", "nonesuch"], "linear+cues"),
    (["--method", "linear+cues", "--esf-draws", "4"], "add --method paper"),
    (["--esf-draws", "4"], "sets the ESF of --method paper"),
    (["--method", "shipped", "--esf-draws", "4"], "add --method paper"),
    (["--pool", "POOL", "--no-pool"], "give one or the other"),
    (["--pool", "POOL", "--no-estimate"], "give one or the other"),
    (["--method", "linear+cues", "--pool", "MISSING"], "no such file or folder"),
    (["--method", "linear+cues", "--pool", "BADPOOL"], "cannot be used"),
])
def test_train_method_refuses_what_it_cannot_train(tmp_path, capsys, args, message):
    good = clouds(tmp_path / "good", "stick", 3, 7)
    bad = clouds(tmp_path / "bad", "cube", 3, 8)
    pool = clouds(tmp_path / "pool", "cube", 2, 9)
    bad_pool = clouds(tmp_path / "badpool", "cube", 2, 10)
    (bad_pool / "torn.ply").write_bytes(b"ply\nformat ascii 1.0\nelement vertex 5\n")
    named = {"POOL": pool, "MISSING": tmp_path / "missing", "BADPOOL": bad_pool}
    args = [str(named[a]) if a in named else a for a in args]
    assert main(["train", "--action", "stir", "--suitable", str(good), "--unsuitable", str(bad),
                 *args, "-o", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "m").exists()


def test_train_data_with_the_shipped_method_reads_the_repositorys_shipped_set(tmp_path, capsys,
                                                                            monkeypatch):
    """With --data, the data set is the training data; the shipped set stays the
    repository's (data/toolsub-models), not one inside the data set's folder."""
    from toolsub import datasets, train

    roots = []

    def shipped():
        roots.append(datasets.data_root())
        return "linear+cues"

    monkeypatch.setattr(train, "shipped_method", shipped)
    assert main(["data", "example", str(tmp_path / "mine")]) == 0
    # The quick schedule: the data set's material network is not what this test is about.
    assert main(["train", "--data", str(tmp_path / "mine"), "--action", "turn", "--method",
                 "shipped", "--no-estimate", "--schedule", "quick", "-o",
                 str(tmp_path / "m")]) == 0
    capsys.readouterr()
    assert roots and roots[0].resolve() != (tmp_path / "mine").resolve()
    from toolsub.modelset import ModelSet

    assert ModelSet.load(tmp_path / "m")["turn"].shape.training_data["method"] == "linear+cues"


# --- the default method: the one make models ships ---------------------------------------------

ROOT = Path(__file__).resolve().parent.parent


def test_the_default_method_is_the_trainable_method_the_study_ranks_first():
    """``toolsub.train.DEFAULT_METHOD`` follows the real-object study's selection criterion:
    of the methods ``toolsub train`` can train, the one it ranks first, which is the selected
    variant's wherever ``toolsub train`` can train that (as the README's results, ``make
    report``, committed, name the selected variant, and as results/ holds the criterion
    where a study has run here; a study that orders them otherwise fails here until the
    default follows it)."""
    from toolsub.experiments import methods
    from toolsub.shape_methods import SHAPE_METHODS
    from toolsub.studies.real_objects.selected_models import selected_variant
    from toolsub.train import DEFAULT_METHOD

    lead = "| selected (training-side criterion): "
    rows = [line for line in (ROOT / "README.md").read_text().splitlines()
            if line.startswith(lead)]
    assert len(rows) == 1
    named = [m for m in methods.all_methods() if rows[0].startswith(f"{lead}{m.label}, beside ")]
    assert len(named) == 1
    assert named[0].name == DEFAULT_METHOD or named[0].name not in SHAPE_METHODS
    results = ROOT / "results" / "real_objects"
    if (results / "variants.csv").is_file():
        chosen = methods.source(selected_variant(ROOT / "results")["source"]).shape
        variants = pd.read_csv(results / "variants.csv")
        trainable = variants[variants["candidate"] & variants["shape"].isin(SHAPE_METHODS)]
        column = "selection_hit@1" if "selection_hit@1" in variants else "criterion_hit@1"
        assert trainable.loc[trainable[column].idxmax(), "shape"] == DEFAULT_METHOD
        assert chosen == DEFAULT_METHOD or chosen not in SHAPE_METHODS


@pytest.mark.slow
def test_train_without_a_method_trains_the_default_and_ranks_with_it(tmp_path, capsys):
    from toolsub.shape_methods import SHAPE_METHODS
    from toolsub.modelset import ModelSet
    from toolsub.train import DEFAULT_METHOD

    good = clouds(tmp_path / "good", "stick", 4, 11)
    bad = clouds(tmp_path / "bad", "cube", 4, 12)
    assert main(["train", "--action", "stir", "--suitable", str(good), "--unsuitable", str(bad),
                 "--no-pool", "-o", str(tmp_path / "m")]) == 0
    assert "estimate: shape: cross-validated estimate (4 folds by object" in \
        capsys.readouterr().out
    model = ModelSet.load(tmp_path / "m")["stir"]
    assert model.shape.training_data["method"] == DEFAULT_METHOD
    assert model.shape.step == SHAPE_METHODS[DEFAULT_METHOD].features.scoring_step()
    assert main(["rank", "--action", "stir", "--models", str(tmp_path / "m"), str(good),
                 str(bad), "--format", "json"]) == 0
    ranked = json.loads(capsys.readouterr().out)["candidates"]
    assert {c["name"] for c in ranked[:4]} == {f"stick_{i}" for i in range(4)}
    # From Python, no method is the default too; the trees are no network: no schedule.
    from toolsub.train import train_action

    again = train_action("roll", [good], [bad], tmp_path / "m2", estimate=False)
    assert again.shape.training_data["method"] == DEFAULT_METHOD
    assert "schedule" not in again.shape.training_data


def test_esf_draws_are_refused_for_a_method_with_features_of_its_own(tmp_path, capsys):
    from toolsub.errors import ToolsubError
    from toolsub.train import DEFAULT_METHOD, train_action

    with pytest.raises(ToolsubError, match="add --method paper"):
        train_action("stir", [tmp_path], [tmp_path], tmp_path / "m", esf_draws=4)
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    assert DEFAULT_METHOD in capsys.readouterr().out        # the help names the default


@pytest.mark.slow
def test_train_makes_a_cloud_s_rows_as_the_study_s_banks_do(tmp_path):
    """``make models`` ships fits the study trained on its banks' rows; ``toolsub train``
    builds its rows with the same function (``cloud_and_views``: the bank's view settings,
    views seeded by the file's name) and the method's scoring step, and its scorer with the
    same registry entry: a cloud's rows agree, its views' too."""
    from factories import write_shape_dataset
    from toolsub import datasets, shape_methods
    from toolsub.studies.real_objects import banks
    from toolsub.train import DEFAULT_METHOD, method_rows, shape_method

    data = write_shape_dataset(tmp_path / "mine", np.random.default_rng(3), per_class=1,
                               tests=0)
    with datasets.using_data_root(data):
        names = ["cut_0.ply", "cut_1.ply"]
        files = [datasets.cloud_path(n) for n in names]
        cell = banks.feature_cells(names, str(data), tmp_path / "bank", bank="above")[0]
    banks.work_features(cell)
    entry = shape_method(DEFAULT_METHOD)
    bank = banks.FeatureBank.read([cell.params["file"]]).columns(entry.features.parts)
    X, owner, _ = method_rows(entry, files)
    for k, name in enumerate(names):
        np.testing.assert_allclose(X.values[owner == k], bank.features[bank.names == name],
                                   rtol=1e-9, atol=1e-12, err_msg=name)
    assert (owner == 0).sum() == 1 + shape_methods.BANK_VIEWS


def test_the_given_clouds_and_the_pool_are_each_hashed_once(tmp_path, monkeypatch):
    from toolsub import train

    good = clouds(tmp_path / "good", "stick", 3, 13)
    bad = clouds(tmp_path / "bad", "cube", 3, 14)
    pool = clouds(tmp_path / "pool", "cube", 4, 15)
    (pool / "twin.ply").write_bytes((good / "stick_0.ply").read_bytes())   # a given cloud
    hashed = []
    real = train.sha256_file
    monkeypatch.setattr(train, "sha256_file", lambda path: hashed.append(path) or real(path))
    given = train.check_clouds(sorted(good.glob("*.ply")), sorted(bad.glob("*.ply")))
    chosen = train.pool_clouds([pool], given)
    assert sorted(p.name for p in chosen) == [f"cube_{i}.ply" for i in range(4)]
    assert len(hashed) == len(set(hashed)) == 6 + 5


# --- the folds shared with worker processes, the cached rows ------------------------------------

class FittedWhere(SuperquadricNeighbourVoteScorer):
    """A scorer whose fits leave a file named by their process's id in ``folder``; with
    ``exit_in_worker`` a fit outside the process ``home`` ends its process instead (a worker
    that dies: killed, out of memory)."""

    def __init__(self, k: int = 3, folder: str = "", home: int = 0,
                 exit_in_worker: bool = False):
        super().__init__(k=k)
        self.folder = folder
        self.home = home
        self.exit_in_worker = exit_in_worker

    def fit(self, X, y, groups=None):
        if self.exit_in_worker and os.getpid() != self.home:
            os._exit(3)
        (Path(self.folder) / str(os.getpid())).touch()
        return super().fit(X, y, groups)


@pytest.mark.slow
def test_folds_shared_with_worker_processes_give_the_same_estimate(rng, tmp_path):
    """``workers=2``: worker processes fit the folds; the record is the one process's,
    number for number, pool included; workers that die leave the folds to this process,
    which still gives the same record."""
    X, y = separable(rng)
    X[:3] += rng.normal(0, 2, (3, X.shape[1]))          # some folds less than perfect
    names = [f"cloud{i}" for i in range(len(y))]
    pool = rng.normal(0, 2, (25, X.shape[1]))
    alone = cross_validated_estimate(SuperquadricNeighbourVoteScorer(k=3), X, y, names, seed=2,
                                     pool=pool)
    lines, home = [], os.getpid()
    (tmp_path / "a").mkdir()
    shared = cross_validated_estimate(FittedWhere(folder=str(tmp_path / "a"), home=home),
                                      X, y, names, seed=2, pool=pool, workers=2,
                                      progress=lines.append)
    assert shared == alone
    assert {p.name for p in (tmp_path / "a").iterdir()} - {str(home)}   # a worker fitted
    assert lines == [f"estimate: fold {k} of 5" for k in range(1, 6)]
    (tmp_path / "b").mkdir()
    broken = cross_validated_estimate(FittedWhere(folder=str(tmp_path / "b"), home=home,
                                                  exit_in_worker=True),
                                      X, y, names, seed=2, pool=pool, workers=2)
    assert broken == alone
    assert [p.name for p in (tmp_path / "b").iterdir()] == [str(home)]


class FailingFit(SuperquadricNeighbourVoteScorer):
    """A scorer whose fit fails, wherever it runs."""

    def fit(self, X, y, groups=None):
        raise ValueError("this fit fails")


@pytest.mark.slow
def test_a_fit_s_error_in_a_worker_is_raised_as_it_would_be_in_one_process(rng):
    from toolsub.estimate import FoldTask, run_folds

    X, y = separable(rng)
    task = FoldTask(FailingFit, {"k": 3}, X, y, np.arange(len(y)), X)
    for workers in (1, 2):
        with pytest.raises(ValueError, match="this fit fails"):
            run_folds([task] * 3, workers=workers)


def test_fold_workers_are_one_per_core_and_at_most_one_per_fold():
    from toolsub.estimate import fold_workers

    assert fold_workers(5, cores=2) == 2
    assert fold_workers(3, cores=16) == 3
    assert fold_workers(5, cores=1) == 1
    assert fold_workers(5) >= 1


def test_only_a_network_s_folds_are_shared_with_workers(monkeypatch):
    """``toolsub train``'s estimate starts worker processes for a network under a schedule
    that takes seconds, never for trees or the quick schedule (a worker takes seconds to
    start)."""
    from toolsub import estimate, train
    from toolsub.models import DualScorer, SHAPE_DUAL
    from toolsub.models.boosted import BoostedScorer

    asked = []
    monkeypatch.setattr(estimate, "cross_validated_estimate",
                        lambda *args, workers=1, **kwargs: asked.append(workers) or {})
    monkeypatch.setattr(estimate, "fold_workers", lambda folds=5, cores=None: 2)
    for scorer in (DualScorer(SHAPE_DUAL, schedule="fast"), BoostedScorer(),
                   DualScorer(SHAPE_DUAL, schedule=train.QUICK)):
        train.with_estimate({}, scorer, None, None, None, 0)
    assert asked == [2, 1, 1]


def cubes_and_sticks(folder: Path, count: int = 3) -> list[Path]:
    """Small clouds of two shapes (enough distinct points for every descriptor)."""
    return sorted(clouds(folder, "stick", count, 21).glob("stick_*.ply")) + \
        sorted(clouds(folder, "cube", count, 22).glob("cube_*.ply"))


def test_pool_rows_are_computed_once_and_read_back_from_the_cache(tmp_path, monkeypatch):
    """The pool's descriptor rows are cached by the file's content: a second training reads
    them (no cloud described again), the same numbers; a cloud whose content changed is
    described again."""
    from toolsub import train
    from toolsub.features.descriptors import DescriptorStep
    from toolsub.io.ply import read_points

    monkeypatch.setenv("TOOLSUB_CACHE", str(tmp_path / "cache"))
    files = cubes_and_sticks(tmp_path / "pool")
    step = DescriptorStep(parts=("d2", "extent", "cues", "parts"))
    expected = np.vstack([step([read_points(f)]).values for f in files])
    described = []
    real_row = DescriptorStep.row
    monkeypatch.setattr(DescriptorStep, "row",
                        lambda self, points, name=None: described.append(name) or
                        real_row(self, points, name))
    first = train.pool_rows(step, files)
    assert first.kind == step.kind and len(described) == len(files)
    np.testing.assert_array_equal(first.values, expected)
    described.clear()
    np.testing.assert_array_equal(train.pool_rows(step, files).values, expected)
    assert described == []
    write_ply(files[0], read_points(files[1]) * 2.0)           # new content, same name
    again = train.pool_rows(step, files)
    assert described == [str(files[0])]
    np.testing.assert_array_equal(again.values[1:], expected[1:])


def test_a_method_s_rows_with_views_are_cached_by_content_and_name(tmp_path, monkeypatch):
    """A training cloud's rows (the cloud and its views, seeded by the file's name) are read
    back from the cache as they were computed; the same content under another name has views
    of its own."""
    from toolsub import train
    from toolsub.io.ply import read_points
    from toolsub.shape_methods import cloud_and_views

    monkeypatch.setenv("TOOLSUB_CACHE", str(tmp_path / "cache"))
    entry = train.shape_method("linear+cues")
    files = cubes_and_sticks(tmp_path / "given", 2)
    X, owner, step = train.method_rows(entry, files)
    settings = entry.features.view_settings()
    for k, path in enumerate(files):
        made = cloud_and_views(read_points(path), settings, path.name)
        np.testing.assert_array_equal(X.values[owner == k], step(made).values)
    cached = sorted((tmp_path / "cache" / "rows").glob("*.npy"))
    assert len(cached) == len(files)
    again, owner_again, _ = train.method_rows(entry, files)
    np.testing.assert_array_equal(again.values, X.values)
    assert (owner_again == owner).all()
    assert sorted((tmp_path / "cache" / "rows").glob("*.npy")) == cached
    twin = tmp_path / "twin" / "renamed.ply"
    twin.parent.mkdir()
    twin.write_bytes(files[0].read_bytes())
    renamed, _, _ = train.method_rows(entry, [twin])
    made = cloud_and_views(read_points(twin), settings, twin.name)
    np.testing.assert_array_equal(renamed.values, step(made).values)


def test_a_cached_row_is_not_read_for_another_step_or_a_damaged_file(tmp_path):
    from toolsub.features.cache import cached_cloud_rows
    from toolsub.features.descriptors import DescriptorStep

    files = cubes_and_sticks(tmp_path / "c", 1)
    d2, extent = DescriptorStep(parts=("d2",)), DescriptorStep(parts=("extent",))
    cache = tmp_path / "cache"
    first = cached_cloud_rows(files, d2, cache=cache)
    other = cached_cloud_rows(files, extent, cache=cache)
    assert [b.shape for b in first] == [(1, d2.width())] * 2
    assert [b.shape for b in other] == [(1, extent.width())] * 2
    for path in cache.glob("*.npy"):
        path.write_bytes(b"not a numpy file")
    again = cached_cloud_rows(files, d2, cache=cache)
    for a, b in zip(first, again):
        np.testing.assert_array_equal(a, b)


def test_the_distinct_point_check_counts_a_cloud_s_duplicates_as_before():
    """The check counts distinct points on a prefix first: the same decision, and the same
    count in its message, as counting them all."""
    from toolsub.features.clouds import DISTINCT_PREFIX, DescriptorCloudError, check_cloud

    rng = np.random.default_rng(5)
    spread = rng.normal(size=(9, 3))
    # The prefix repeats one point; enough distinct points come after it.
    late = np.vstack([np.repeat(spread[:1], DISTINCT_PREFIX + 5, axis=0),
                      rng.normal(size=(20, 3))])
    assert check_cloud(late).shape == late.shape
    few = np.vstack([np.repeat(spread[:1], DISTINCT_PREFIX + 5, axis=0), spread[1:]])
    with pytest.raises(DescriptorCloudError, match="9 distinct points"):
        check_cloud(few)
    many = rng.normal(size=(500, 3))
    assert check_cloud(many).shape == (500, 3)


@pytest.mark.slow
def test_the_material_network_fitted_in_a_worker_is_the_one_fitted_here(tmp_path, monkeypatch):
    """``toolsub train`` fits the material network in a worker process beside the shape work:
    the weights are those of a fit in this process (each fits: the caches of fits differ).
    Bit for bit in a fresh process; in the test process, after whatever other tests ran in it,
    one run of the whole suite in four had TensorFlow round the last bits otherwise (2,584 of
    3,840 first-layer weights apart by at most 1.1e-6, a cause not found), so the weights are
    compared to a millionth of their scale."""
    from toolsub import datasets, train
    from toolsub.models import MATERIAL_DUAL, DualScorer
    from toolsub.workers import Background, in_background

    readings = train._material_input("ladle", datasets.data_file("material_synthetic_test.csv"),
                                     ["metal", "plastic"])
    args = (train._material_model, readings, train.QUICK, 3, DualScorer, MATERIAL_DUAL)
    monkeypatch.setenv("TOOLSUB_CACHE", str(tmp_path / "there"))
    with in_background(*args) as later:
        there = later.result().scorer
    monkeypatch.setenv("TOOLSUB_CACHE", str(tmp_path / "here"))
    here = Background.here(*args).result().scorer
    assert len(list((tmp_path / "there" / "fits").glob("*.npz"))) == 1
    assert len(list((tmp_path / "here" / "fits").glob("*.npz"))) == 1
    for a, b in zip((*there.base_.kernels, there.head_kernel_, there.anchor_embeddings_),
                    (*here.base_.kernels, here.head_kernel_, here.anchor_embeddings_)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-5 * max(float(np.abs(b).max()), 1.0))
