"""The experiment grid runner: caching, resuming, parallel backends, settings."""

import json

import pandas as pd
import pytest

from toolsub.errors import ToolsubError
from toolsub.experiments.record import run_record
from toolsub.experiments.runner import (Cell, Sharing, _execute, read_model_index, run_grid,
                                        with_model, write_model_index)
from toolsub.io.writers import write_frame
from toolsub.experiments.settings import Settings

CALLS = []


def square(cell) -> pd.DataFrame:
    """A toy cell: one row; records that it ran (in this process)."""
    CALLS.append(cell.params["x"])
    if cell.params.get("fail"):
        raise RuntimeError("boom")
    return pd.DataFrame({"x": [cell.params["x"]], "y": [cell.params["x"] ** 2]})


def cells(n, code="c0", **extra):
    return [Cell("toy", "square", {"x": i, **extra}, code=code) for i in range(n)]


def test_cells_are_cached_and_a_rerun_computes_nothing(tmp_path):
    settings = Settings(jobs=1)
    CALLS.clear()
    first = run_grid(cells(4), square, tmp_path, settings)
    assert list(first["y"]) == [0, 1, 4, 9] and CALLS == [0, 1, 2, 3]
    CALLS.clear()
    again = run_grid(cells(4), square, tmp_path, settings)
    assert CALLS == [] and again.equals(first)
    # Another parameter is another cell.
    run_grid(cells(2, variant="b"), square, tmp_path, settings)
    assert CALLS == [0, 1]


def test_cells_that_compute_the_same_run_once_and_keep_their_labels(tmp_path):
    # Two "protocols" of the same x compute the same square: the first runs, the second is
    # served its rows under its own label, in the order of the cells, and its model stem
    # names the first one's file.
    grid = [with_model(Cell("toy", "square", {"x": x, "label": label}, code="c0"),
                       tmp_path / "models", f"sq-{label}-{x}")
            for label in ("a", "b") for x in (2, 3)]
    sharing = Sharing(key=lambda c: Sharing.params_key(c, drop=("label",)),
                      relabel=lambda rows, c: rows.assign(label=c.params["label"]))
    CALLS.clear()

    def square_with_label(cell):
        (tmp_path / "models").mkdir(exist_ok=True)
        open(cell.params["model"], "w").close()
        return square(cell).assign(label=cell.params["label"])

    frame = run_grid(grid, square_with_label, tmp_path / "cache", Settings(jobs=1),
                     sharing=sharing)
    assert CALLS == [2, 3]
    assert list(frame["label"]) == ["a", "a", "b", "b"] and list(frame["y"]) == [4, 9, 4, 9]
    assert frame.attrs["cells"] == {"total": 4, "computed": 2, "shared": 2}
    assert frame.attrs["twins"] == {2: 0, 3: 1}
    write_model_index(grid, tmp_path / "models", frame.attrs["twins"])
    index = read_model_index(tmp_path / "models")
    assert index["sq-b-2"] == index["sq-a-2"] != index["sq-a-3"]
    # Cells that differ in what they compute are not shared.
    CALLS.clear()
    other = run_grid([Cell("toy", "square", {"x": 5, "label": "a"}, code="c0"),
                      Cell("toy", "square", {"x": 6, "label": "b"}, code="c0")],
                     square, tmp_path / "cache", Settings(jobs=1), sharing=sharing)
    assert CALLS == [5, 6] and "twins" not in other.attrs


def test_an_interrupted_run_resumes(tmp_path):
    settings = Settings(jobs=1)
    grid = cells(3) + [Cell("toy", "square", {"x": 9, "fail": True}, code="c0")]
    with pytest.raises(RuntimeError):
        run_grid(grid, square, tmp_path, settings)
    CALLS.clear()
    run_grid(cells(3), square, tmp_path, settings)
    assert CALLS == []


def test_a_cell_whose_outputs_vanished_runs_again(tmp_path):
    model = tmp_path / "model.bin"
    model.write_text("x")
    grid = [Cell("toy", "square", {"x": 2, "outputs": [str(model)]}, code="c0")]
    run_grid(grid, square, tmp_path / "cache", Settings(jobs=1))
    CALLS.clear()
    model.unlink()
    run_grid(grid, square, tmp_path / "cache", Settings(jobs=1))
    assert CALLS == [2]


@pytest.mark.slow  # two loky worker processes, each importing TensorFlow first: 9 s
def test_joblib_workers_give_the_same_results_in_order(tmp_path):
    out = run_grid(cells(6), square, tmp_path, Settings(jobs=2))
    assert list(out["x"]) == list(range(6))


def test_the_loky_backend_asks_its_workers_to_import_tensorflow_first(monkeypatch):
    """The loky backend's tasks ask their workers to import TensorFlow first and carry the
    driver's TOOLSUB_* variables (a kept worker may have been started under others)."""
    import joblib

    seen, environments = [], []
    monkeypatch.setenv("TOOLSUB_PROBE", "driver")

    class Inline:
        """joblib.Parallel run in this process, recording each task's flag."""

        def __init__(self, **kwargs):
            pass

        def __call__(self, tasks):
            for function, args, kwargs in tasks:
                work, cell, index, tensorflow_first, environment = args
                seen.append(tensorflow_first)
                environments.append(environment)
                yield index, work(cell)

    monkeypatch.setattr(joblib, "Parallel", Inline)
    out = list(_execute(cells(2), [0, 1], square, Settings(jobs=2)))
    assert [i for i, _ in out] == [0, 1] and seen == [True, True]
    assert [e["TOOLSUB_PROBE"] for e in environments] == ["driver", "driver"]


@pytest.mark.slow
def test_dask_local_cluster_of_two_workers(tmp_path):
    pytest.importorskip("dask.distributed")
    out = run_grid(cells(4), square, tmp_path, Settings(jobs=2, backend="dask"))
    assert list(out["y"]) == [0, 1, 4, 9]
    assert len(list((tmp_path / "square").glob("*.csv"))) == 4


def test_other_code_is_another_cell_and_its_record_says_which(tmp_path):
    CALLS.clear()
    run_grid(cells(3), square, tmp_path, Settings(jobs=1))
    frame = run_grid(cells(3, code="c1"), square, tmp_path, Settings(jobs=1))
    assert CALLS == [0, 1, 2, 0, 1, 2]
    assert frame.attrs["cells"] == {"total": 3, "computed": 3}
    records = [json.loads(p.read_text()) for p in (tmp_path / "square").glob("*.json")]
    assert sorted(r["code"] for r in records) == ["c0"] * 3 + ["c1"] * 3
    assert all("commit" in r and r["params"]["x"] in (0, 1, 2) for r in records)
    again = run_grid(cells(3, code="c1"), square, tmp_path, Settings(jobs=1))
    assert again.attrs["cells"]["computed"] == 0


def test_a_cell_without_a_code_fingerprint_is_refused(tmp_path):
    with pytest.raises(ToolsubError, match="code fingerprint"):
        run_grid([Cell("toy", "square", {"x": 1})], square, tmp_path, Settings(jobs=1))


def test_settings_from_the_environment():
    s = Settings.from_env({"SEEDS": "3", "JOBS": "4", "SCHEDULE": "paper"})
    assert s.seeds == (0, 1, 2) and s.jobs == 4 and s.schedule == "paper"
    assert Settings.from_env({"SEEDS": "2,7"}).seeds == (2, 7)
    assert Settings.from_env({"QUICK": "1"}).seeds == (0,)
    assert Settings.from_env({}).seeds == (0, 1, 2, 3, 4)
    with pytest.raises(ToolsubError, match="SEEDS"):
        Settings.from_env({"SEEDS": "many"})
    with pytest.raises(ToolsubError, match="BACKEND"):
        Settings.from_env({"BACKEND": "spark"})
    s = Settings.from_env({"METHODS": "dual, simple", "VARIANTS": "mc-dropout", "DRAWS": "5",
                           "MATERIAL_SEEDS": "3", "FOLDS": "4", "SEEDS": "2"})
    assert s.methods == ("dual", "simple") and s.variants == ("mc-dropout",)
    assert s.extra_draws() == 5 and s.material_plan(2) == ((0, 1, 2), 4)
    with pytest.raises(ToolsubError, match="FOLDS"):
        Settings.from_env({"FOLDS": "1"})
    with pytest.raises(ToolsubError, match="DRAWS"):
        Settings.from_env({"DRAWS": "x"})


def test_one_material_settings_rule():
    """Material seeds are the first MATERIAL_SEEDS of the run's seeds (the experiment's own
    default count), folds 3 (2 with QUICK); the ablation's default seeds yield to SEEDS."""
    assert Settings(seeds=(4, 5, 6)).material_plan(2) == ((4, 5), 3)
    assert Settings(seeds=(4,), material_seeds=3).material_plan(2) == ((0, 1, 2), 3)
    assert Settings(quick=True, seeds=(0,)).material_plan(2) == ((0,), 2)
    assert Settings().with_default_seeds(10).seeds == tuple(range(10))
    assert Settings.from_env({"SEEDS": "2"}).with_default_seeds(10).seeds == (0, 1)
    assert Settings.from_env({"QUICK": "1"}).with_default_seeds(10).seeds == (0,)


def test_results_files_are_byte_stable(tmp_path):
    frame = pd.DataFrame({"a": [0.1 + 0.2, 1 / 3], "b": ["x", "y"]})
    write_frame(frame, tmp_path / "one.csv")
    write_frame(frame.copy(), tmp_path / "two.csv")
    assert (tmp_path / "one.csv").read_bytes() == (tmp_path / "two.csv").read_bytes()
    record = run_record(Settings(), {"m": {"k": 1}}, {"fit": 1.234})
    assert record["seconds"] == {"fit": 1.23} and "numpy" in record["versions"]
    json.dumps(record)
