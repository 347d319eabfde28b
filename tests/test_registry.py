"""The registry, the settings of a run and the code fingerprints: fast checks that need no
experiment run."""

import inspect
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from toolsub import datasets
from toolsub.errors import ToolsubError
from toolsub.experiments import exp3_sets as combined, methods
from toolsub.experiments.fingerprint import code_fingerprint, modules_used
from toolsub.studies.real_objects import methods as study_methods  # noqa: F401  (registers them)


def test_every_method_and_source_is_one_consistent_entry():
    names = [m.name for m in methods.all_methods()]
    assert len(names) == len(set(names))
    for method in methods.all_methods():
        assert method.label and method.colour and method.experiments
        if not method.released:
            # The entry holds everything its factory takes: its own hyperparameters bind to
            # the factory's signature beside the config, schedule, seed and action.
            inspect.signature(method.factory).bind(None, "fast", 0, action="cut",
                                                    **method.params)
        else:
            assert not method.configs and not method.params and not method.seeded
        for modality in method.configs:
            assert modality in method.modalities
        if "shape" in method.modalities:   # every shape method says what it trains on
            assert method.features is not None and method.features.to_meta()["kind"]
    for source in methods.sources(every=True):
        assert "shape" in methods.get(source.shape).modalities
        assert "material" in methods.get(source.material).modalities
        assert methods.get(source.shape).label in source.label   # derived, never retyped
    assert methods.paper_source().name in {s.name for s in methods.sources()}
    assert methods.label("dual") == "Dual NN, retrained"


def test_the_paper_runs_the_papers_methods_and_the_studies_their_own():
    paper = {m.name for m in methods.for_experiment("exp1")}
    assert paper == {"dual", "published", "simple", "superquadric"}
    assert all(m.paper and m.study is None for m in methods.for_experiment("exp1") +
               methods.for_experiment("exp2"))
    study = methods.for_experiment("exp1", study="real-objects")
    assert study and not paper & {m.name for m in study}
    assert {s.name for s in methods.sources()} == {"published", "retrained"}
    # Hyperparameters are in the entries, not in the factories.
    assert methods.get("superquadric").params == {"k": 5}
    assert methods.get("neighbours+above").params == {"k": 3}
    assert methods.get("chemometric").params["C"] == 1.0


def test_unknown_names_list_the_known_ones():
    with pytest.raises(ToolsubError, match="the methods are dual, published"):
        methods.get("duel")
    with pytest.raises(ToolsubError, match="unknown.*exp2"):
        methods.for_experiment("exp2", ("superquadric",))
    with pytest.raises(ToolsubError, match="registered already"):
        methods.register(methods.get("dual"))
    with pytest.raises(ToolsubError, match="ShapeFeatures"):
        methods.Method("x", "X", "red", ("shape",), ("exp1",), seeded=False, paper=False,
                       factory=lambda c, s, r: None, features="voxels")
    with pytest.raises(ToolsubError, match="only a shape method"):
        methods.Method("x", "X", "red", ("material",), ("exp2",), seeded=False, paper=False,
                       factory=lambda c, s, r: None, features=methods.get("dual").features)


def test_a_method_builds_its_scorer_from_its_config():
    dual = methods.get("dual+views")
    scorer = dual.build("shape", dual.config("shape"), "fast", 3)
    assert type(scorer).__name__ == "DualScorer" and scorer.random_state == 3
    assert dual.features.name == "stable-esf+views" and dual.features.with_views
    assert dual.seeds((0, 1)) == (0, 1)
    assert methods.get("superquadric").build("shape", None, "fast", 0).k == 5
    assert methods.get("superquadric").seeds((0, 1, 2)) == (0,)
    with pytest.raises(ToolsubError, match="released"):
        methods.get("published").build("shape", None, "fast", 0)


def test_the_paper_numbers_are_read_from_one_file():
    from toolsub.paper import paper_number

    assert paper_number("exp1", "dual", "accuracy") == 0.81
    assert paper_number("exp3", "combined", "rank") == 3.0
    assert paper_number("exp2", "simple", "accuracy") is None


def test_a_change_of_code_changes_exactly_the_fingerprints_it_reaches(tmp_path):
    """Edit a module in a scratch copy of the package: the fingerprint of every experiment
    whose cells import it changes; a comment, a docstring or an unreached module does not."""
    scratch = tmp_path / "toolsub"
    shutil.copytree(Path(__import__("toolsub").__file__).parent, scratch,
                    ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    cells = {"exp1": "toolsub.experiments.shape_cells",
             "exp2": "toolsub.experiments.material_cells",
             "ablation": "toolsub.studies.ablation.variants"}

    def prints():
        return {name: code_fingerprint(module, root=scratch) for name, module in cells.items()}

    before = prints()
    assert "toolsub.models.pairs" in modules_used(cells["exp1"], root=scratch)
    assert "toolsub.cli" not in modules_used(cells["exp1"], root=scratch)
    pairs = scratch / "models" / "pairs.py"
    text = pairs.read_text()
    pairs.write_text(text.replace('"""', '"""A docstring edit. ', 1) + "\n# a comment\n")
    assert prints() == before
    (scratch / "cli.py").write_text((scratch / "cli.py").read_text() + "\nX = 1\n")
    assert prints() == before
    pairs.write_text(text + "\nCHANGED = 1\n")
    after = prints()
    assert after["exp1"] != before["exp1"] and after["ablation"] != before["ablation"]
    spectra = scratch / "features" / "spectra.py"
    assert "toolsub.features.spectra" in modules_used(cells["exp2"], root=scratch)
    spectra.write_text(spectra.read_text() + "\nCHANGED = 2\n")
    assert prints()["exp2"] != after["exp2"]
    assert code_fingerprint(cells["exp1"], root=scratch, version=3) != after["exp1"]


def test_editing_a_message_of_the_data_check_keeps_every_experiment_1_cell(tmp_path):
    """A cell's key hashes the modules its work function reaches: the data check, the machine
    record and the run record are the driver's, not a cell's, so editing one of the data
    check's messages leaves every cached experiment-1 cell (the paper's and the study's)
    valid, while editing what a cell runs does not."""
    from toolsub.experiments import exp1
    from toolsub.studies.real_objects import run as study

    scratch = tmp_path / "toolsub"
    shutil.copytree(Path(__import__("toolsub").__file__).parent, scratch,
                    ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    cell_modules = {"exp1": exp1.CODE.cells_module, "study": study.SHAPE_CODE.cells_module}

    def keys():
        return {name: code_fingerprint(module, root=scratch, version=1)
                for name, module in cell_modules.items()}

    before = keys()
    for module in cell_modules.values():
        reached = modules_used(module, root=scratch)
        assert not {"toolsub.datacheck", "toolsub.machine", "toolsub.experiments.record",
                    "toolsub.experiments.fingerprint"} & set(reached), module
    check = scratch / "datacheck.py"
    text = check.read_text()
    assert "no such folder; give the data folder to check" in text
    check.write_text(text.replace("no such folder; give the data folder to check",
                                  "not a folder: name the data folder to check"))
    assert keys() == before
    cells = scratch / "experiments" / "shape_cells.py"
    cells.write_text(cells.read_text() + "\nCHANGED = 1\n")
    assert all(keys()[name] != before[name] for name in before)


@pytest.mark.parametrize("driver", ["toolsub.experiments.exp1", "toolsub.experiments.exp2",
                                    "toolsub.experiments.exp3",
                                    "toolsub.studies.real_objects.run",
                                    "toolsub.studies.ablation.run"])
def test_no_driver_reaches_the_reports_layout(driver):
    """How a table is laid out is not part of any result: were a report or Markdown module in a
    driver's fingerprint, editing a table's layout would make ``make report`` refuse results
    the experiment's code did make."""
    reached = modules_used(driver)
    layout = [m for m in reached if m.endswith(".report") or m in (
        "toolsub.markdown", "toolsub.experiments.headline") or m.startswith("toolsub.runs")]
    assert driver in reached and layout == []


def test_committed_sets_are_the_seeded_draw():
    if not (datasets.data_root() / "real_world_point_clouds").is_dir():
        pytest.skip("no data/: run `make data`")
    real = datasets.real_objects()
    fresh = combined.sets_frame(combined.draw(real.names, real.actions, 0), 0)
    committed = combined.committed_sets()
    pd.testing.assert_frame_equal(committed.reset_index(drop=True), fresh,
                                  check_dtype=False)
    truth = dict(zip(real.names, real.actions))
    for s in combined.sets_from_frame(committed):
        assert [m for m in s.members if s.action in truth[m]] == [s.correct]


def test_the_experiments_command_lists_its_commands():
    out = subprocess.run([sys.executable, "-m", "toolsub.runs", "--help"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "real-objects" in out.stdout and "ablation" in out.stdout
    out = subprocess.run([sys.executable, "-m", "toolsub.runs", "exp9"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "usage" in out.stderr


def test_a_cached_rerun_keeps_the_record_of_the_run_that_computed(tmp_path):
    import json

    from toolsub.experiments.record import write_run

    path = tmp_path / "run.json"
    computing = {"cell_code": "c1", "commit": "abc", "cells": {"total": 4, "computed": 4},
                 "seconds": {"fit": 800.0, "tables": 2.0}}
    write_run(computing, path)
    assert json.loads(path.read_text())["computed_by"] == {
        "commit": "abc", "cells": 4, "seconds": 802.0,
        "stages": {"fit": 800.0, "tables": 2.0}}
    cached = {**computing, "commit": "def", "cells": {"total": 4, "computed": 0},
              "seconds": {"fit": 1.0}}
    write_run(cached, path)
    record = json.loads(path.read_text())
    assert record["computed_by"]["commit"] == "abc" and record["commit"] == "def"
    write_run({**cached, "cell_code": "c2"}, path)     # other code: no claim carried over
    assert json.loads(path.read_text())["computed_by"] is None
    # A run.json written before computed_by existed still tells what its run computed.
    write_run(computing, path)
    old = json.loads(path.read_text())
    del old["computed_by"]
    path.write_text(json.dumps(old))
    write_run(cached, path)
    assert json.loads(path.read_text())["computed_by"]["seconds"] == 802.0


def test_the_run_times_benchmark_times_a_cached_rerun_by_the_run_that_computed(tmp_path):
    """A study reruns from the cache (``make models`` runs ``make real-objects`` again): its
    record keeps the computing run's seconds and stages, and the benchmark reports those."""
    import importlib.util
    import json

    from toolsub.experiments.record import write_run
    from toolsub.experiments.runner import cell_totals

    spec = importlib.util.spec_from_file_location(
        "run_times", Path(__file__).resolve().parents[1] / "benchmarks" / "run_times.py")
    run_times = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(run_times)
    grids = [{"total": 10, "computed": 10}, {"total": 4, "computed": 2, "shared": 2}, None]
    assert cell_totals(*grids) == {"total": 14, "computed": 12, "shared": 2}
    path = tmp_path / "run.json"
    cold = {"cell_code": "c", "commit": "a", "cells": cell_totals(*grids),
            "seconds": {"shape": 600.0, "criterion": 300.0, "tables": 1.0, "sets": 9.0}}
    write_run(cold, path)
    assert run_times.cold_run(json.loads(path.read_text()))["seconds"] == 910.0
    write_run({**cold, "commit": "b", "cells": {"total": 14, "computed": 0, "shared": 2},
               "seconds": {"shape": 20.0}}, path)
    rerun = json.loads(path.read_text())
    assert run_times.cold_run(rerun)["seconds"] == 910.0
    assert run_times.largest_stages(run_times.cold_run(rerun)) == \
        "shape 600 s, criterion 300 s, sets 9 s"
    # A QUICK run's cells in the same folder are other cells: no claim carried over.
    quick = {**cold, "settings": {"quick": True, "jobs": 2}}
    write_run({**quick, "cells": {"total": 14, "computed": 0, "shared": 2}}, path)
    assert json.loads(path.read_text())["computed_by"] is None
    write_run(cold, path)
    write_run({**cold, "settings": {"jobs": 1}, "cells": {"total": 14, "computed": 0,
                                                          "shared": 2}}, path)
    assert run_times.cold_run(json.loads(path.read_text()))["seconds"] == 910.0  # workers
    write_run({**cold, "cells": {"total": 14, "computed": 3}}, path)   # partly cached
    assert run_times.cold_run(json.loads(path.read_text())) is None


def test_a_feature_grid_prepared_twice_counts_the_call_that_computed_it():
    import pandas as pd

    from toolsub.experiments.shape_features import FeaturePlan

    plan = FeaturePlan(settings=None, data="", out=Path("."), code="c")
    first, again = pd.DataFrame(), pd.DataFrame()
    first.attrs["cells"] = {"total": 32, "computed": 32}
    again.attrs["cells"] = {"total": 32, "computed": 0}
    plan.count("features: bank above", first)
    plan.count("features: bank above", again)
    assert plan.tally == {"features: bank above": {"total": 32, "computed": 32}}


def test_every_study_is_a_package_with_a_driver_and_the_reports_hooks():
    """What the README's report reads from a study (toolsub.runs.studies) is there, so a new
    study is a package and an entry, not an edit of the report."""
    from toolsub.runs.report import PAPER_FIGURES, key_figures
    from toolsub.runs.studies import STUDIES

    for study in STUDIES:
        module = study.report()
        assert module.__name__ == f"{study.package.__name__}.report"
        assert study.driver().__name__ == f"{study.package.__name__}.run"
        assert study.driver().CODE.driver()
        for hook in ("available", "details", "headline_rows", "headline_after"):
            assert callable(getattr(module, hook)), (study.folder, hook)
        assert module.TARGET.startswith("make ") and module.TITLE
    # Each figure is claimed once: by the paper or by one study.
    assert key_figures()[:len(PAPER_FIGURES)] == PAPER_FIGURES
    assert len(set(key_figures())) == len(key_figures())


def test_every_study_has_a_command_and_a_make_target_of_its_own(capsys):
    """``python -m toolsub.runs real-objects`` and the like come from the registry, and the
    Makefile's target of each study (its ``TARGET``) runs that command."""
    from toolsub.runs import __main__ as command
    from toolsub.runs.studies import STUDIES

    assert command.main(["no-such-study"]) == 2
    usage = capsys.readouterr().err
    makefile = (Path(__file__).resolve().parent.parent / "Makefile").read_text()
    for study in STUDIES:
        assert study.command in usage
        target = study.package.TARGET.removeprefix("make ")
        recipe = makefile.split(f"\n{target}:", 1)[1].split("\n\n", 1)[0]
        assert f"$(EXP) {study.command}" in recipe, (target, recipe)
