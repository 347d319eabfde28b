"""A data set of one's own for experiments 2 and 3, as a researcher brings it: the plain
spectra table, the material labels, the real objects, the example data set, and the problems
docs/own-data.md promises the check names."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from toolsub import datacheck, datasets
from toolsub.cli import main
from toolsub.errors import DataProblems, ToolsubError
from toolsub.example_dataset import write_example_dataset
from toolsub.experiments import exp3_sets
from toolsub.experiments.material_cells import protocol_name
from toolsub.experiments.settings import Settings
from toolsub.metrics import set_shortfalls
from toolsub.io.readings import read_readings
from toolsub.io.spectra_table import read_spectra_table
from toolsub.own_tables import action_list

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    return write_example_dataset(tmp_path_factory.mktemp("own") / "mine")


@pytest.fixture
def mine(example, tmp_path):
    """A copy of the example data set to spoil."""
    return Path(shutil.copytree(example, tmp_path / "mine"))


def problems_of(root, monkeypatch=None) -> list[str]:
    return [str(p) for p in datacheck.check_data_folder(root).problems]


# --- the example data set --------------------------------------------------------------------

def test_the_example_is_the_same_for_the_same_seed_and_is_refused_over_files(example, tmp_path):
    again = write_example_dataset(tmp_path / "again")
    for path in example.rglob("*"):
        if path.is_file():
            assert (again / path.relative_to(example)).read_bytes() == path.read_bytes(), path
    with pytest.raises(ToolsubError, match="not an empty folder"):
        write_example_dataset(again)


def test_the_check_takes_the_set_plan_from_its_options_over_the_experiments_variables(
        example, monkeypatch, capsys):
    """``toolsub data check`` asks of the real objects what ``make exp3`` will: SETS and
    SET_SIZE as the experiments read them, ``--sets`` / ``--set-size`` over them, each
    checked by the one rule (toolsub.environment.set_plan), named as it was given."""
    monkeypatch.setenv("SETS", "3")
    monkeypatch.setenv("SET_SIZE", "5")
    assert main(["data", "check", str(example)]) == 0
    assert "sets: 3 of 5 per action" in capsys.readouterr().out
    assert main(["data", "check", str(example), "--sets", "6", "--set-size", "10"]) == 2
    assert "6 sets of 10 need 6 correct" in capsys.readouterr().out
    assert main(["data", "check", str(example), "--sets", "0"]) == 2
    assert "--sets=0: too small (at least 1)" in capsys.readouterr().err
    monkeypatch.setenv("SET_SIZE", "five")
    assert main(["data", "check", str(example)]) == 2
    assert "SET_SIZE='five' is not a whole number" in capsys.readouterr().err


def test_the_example_is_ready_for_every_experiment_with_smaller_sets(example, monkeypatch):
    report = datacheck.check_data_folder(example, set_plan=(3, 5))
    assert report.ok, report.text()
    assert {p.name: p.status for p in report.parts} == {"shared": "ready", "exp1": "ready",
                                                        "exp2": "ready",
                                                        "exp3": "ready"}
    text = report.text()
    assert "spectra.csv: 73 readings, 81 bands, 900-1700 nm" in text
    assert "material_labels.csv: 36 train readings of 12 objects" in text
    assert "real_objects.csv: 13 objects; correct substitutes per action: turn 4, wipe 4" in text


def test_the_paper_sets_need_more_objects_than_the_example_has(example):
    messages = problems_of(example)
    assert len(messages) == 2
    assert all("6 sets of 10 need 6 correct and 9 others" in m for m in messages)
    assert any("action turn: 4 correct and 9 other objects" in m for m in messages)


def test_the_readings_are_read_as_experiment_2_splits_them(example):
    with datasets.using_data_root(example):
        assert datasets.has_own_readings() and protocol_name() == "declared-split"
        train, test = datasets.material_training_set(), datasets.material_test()
        real = datasets.real_objects()
        assert train.source == "own" and len(train.readings) == 36
        assert len(set(train.readings.objects)) == 12      # grouped by object in fits
        assert len(test) == 24 and len(set(test.objects)) == 24   # one item per test reading
        assert not set(train.readings.objects) & {o.rsplit("_r", 1)[0] for o in test.objects}
        assert train.readings.spectra.shape == (36, 81)
        assert real.esf is None and len(real.names) == 13
        assert real.correct_for("turn") == ["steel_driver", "hex_key", "plastic_driver",
                                            "nylon_rod"]
        assert "foam_stick" not in real.correct_for("turn")       # the right shape, not material
        assert not datasets.has_release()                          # new actions: no release


def test_sets_of_a_chosen_size(example):
    with datasets.using_data_root(example):
        real = datasets.real_objects()
        sets = exp3_sets.draw(real.names, real.actions, 0, n_sets=3, size=5)
        assert len(sets) == 6 and all(len(s.members) == 5 for s in sets)
        for s in sets:
            assert s.correct in real.correct_for(s.action)
            assert sum(m in real.correct_for(s.action) for m in s.members) == 1
        actions = datasets.action_table().actions
        assert set_shortfalls(real.names, real.actions, actions, 3, 5) == []
        assert len(set_shortfalls(real.names, real.actions, actions, 5, 5)) == 2


def test_sets_and_set_size_settings():
    settings = Settings.from_env({"SETS": "3", "SET_SIZE": "5"})
    assert settings.set_plan() == (3, 5)
    assert Settings.from_env({}).set_plan() == (6, 10)
    with pytest.raises(ToolsubError, match="SET_SIZE=1: too small"):
        Settings.from_env({"SET_SIZE": "1"})


# --- the plain spectra table -------------------------------------------------------------------

def test_a_spectra_table_is_read_with_its_grid(tmp_path):
    path = tmp_path / "spectra.csv"
    path.write_text("# made here\nreading,900,905.5,911\na,0.1,0.2,0.3\nb,1,2,3\n")
    table, problems = read_spectra_table(path)
    assert problems == []
    assert table.names == ["a", "b"] and table.lines == [3, 4]
    assert table.wavelengths.tolist() == [900.0, 905.5, 911.0]
    assert table.spectra.tolist() == [[0.1, 0.2, 0.3], [1.0, 2.0, 3.0]]
    scans = read_readings(path)      # what toolsub rank --spectra reads
    assert scans.objects == ["a", "b"] and scans.spectra.shape == (2, 3)


@pytest.mark.parametrize("text, where, what", [
    ("name,900,910\na,1,2\n", "line 1", "the first column must be 'reading'"),
    ("reading,900,nm\na,1,2\n", "line 1", "these are not numbers: 'nm'"),
    ("reading,910,900\na,1,2\n", "line 1", "must increase from column to column (910 nm, then 900"),
    ("reading,900\na,1\n", "line 1", "at least two wavelengths"),
    ("reading,900,910\na,1\n", "line 2", "the row has 2 columns, the header 3"),
    ("reading,900,910\na,1,nan\n", "line 2", "not finite numbers (910 nm: 'nan')"),
    ("reading,900,910\na,1,x\nb,1,1e999\n", "line 3", "(910 nm: '1e999')"),
    ("reading,900,910\na,1,2\na,3,4\n", "line 3, field 'reading'",
     "reading a is here twice (also line 2)"),
    ("reading,900,910\n,1,2\n", "line 2, field 'reading'", "the reading has no name"),
])
def test_every_problem_of_a_spectra_table_names_its_line(tmp_path, text, where, what):
    path = tmp_path / "spectra.csv"
    path.write_text(text)
    _, problems = read_spectra_table(path)
    assert any(f"{path}, {where}: " in str(p) and what in str(p) for p in problems), \
        [str(p) for p in problems]


def test_action_lists_in_any_of_the_usual_spellings():
    assert action_list("scoop hit") == action_list("scoop;hit") == \
        action_list("[scoop, hit]") == ["scoop", "hit"]
    assert action_list("") == []


# --- the problems docs/own-data.md promises ------------------------------------------------------

def edit(path: Path, line: int, change):
    lines = path.read_text().splitlines()
    lines[line - 1] = change(lines[line - 1])
    path.write_text("\n".join(lines) + "\n")


def test_every_problem_of_the_docs_is_found_at_once(mine):
    spectra, labels, real = (mine / n for n in ("spectra.csv", "material_labels.csv",
                                                "real_objects.csv"))
    edit(spectra, 14, lambda row: ",".join(row.split(",")[:13] + ["nan"] +
                                           row.split(",")[14:]))
    edit(labels, 9, lambda row: row.replace(",metal,", ",steel,"))
    # plastic_4's first reading is train; its last made test.
    plastic_4 = [i for i, r in enumerate(labels.read_text().splitlines(), start=1)
                 if r.startswith("plastic_4_")]
    edit(labels, plastic_4[-1], lambda row: row.replace(",train", ",test"))
    edit(real, 6, lambda row: row.replace("cloth_pad.ply", "mug.ply"))
    messages = problems_of(mine)
    expected = [
        (f"{spectra}, line 14", "cells that are not finite numbers (1020 nm: 'nan')"),
        (f"{labels}, line 9, field 'material'", "material 'steel' is not in the action table"),
        (f"{labels}, line {plastic_4[-1]}, field 'split'",
         f"object plastic_4 has train readings (line {plastic_4[0]}) and test readings"),
        (f"{real}, line 6, field 'cloud'", "real_clouds/mug.ply: no such file"),
        (f"{real}, field 'actions'", "action wipe: 3 correct and 9 other objects"),
    ]
    for where, what in expected:
        assert any(m.startswith(where + ": ") and what in m for m in messages), (where, messages)
    # The docs' example lines are the same messages (the folder named "mine").
    docs = (ROOT / "docs" / "own-data.md").read_text()
    for _, what in expected[:4]:
        assert what.split(" (line")[0] in docs


def test_a_real_object_is_held_out_and_its_cloud_inside_the_folder(mine):
    real = mine / "real_objects.csv"
    edit(real, 2, lambda row: row.replace(",steel_driver,turn", ",metal_3_r0,turn"))
    edit(real, 3, lambda row: row.replace("real_clouds/hex_key.ply", "../hex_key.ply"))
    edit(real, 4, lambda row: row.replace(",turn,", ",screw,"))
    messages = problems_of(mine)
    assert any("line 2, field 'reading'" in m and "metal_3_r0 is (or has the spectrum of) a training reading" in m
               for m in messages)
    assert any("line 3, field 'cloud'" in m and "not an absolute path or one that leaves it" in m
               for m in messages)
    assert any("line 4, field 'actions'" in m and "unknown action 'screw'" in m
               for m in messages)


def test_copies_links_and_too_few_readings_are_refused(mine, tmp_path):
    spectra, labels, real = (mine / n for n in ("spectra.csv", "material_labels.csv",
                                                "real_objects.csv"))
    rows = spectra.read_text().splitlines()
    names = [r.split(",")[0] for r in rows]
    # A test reading that is a training reading's spectrum under another name.
    copy = rows[names.index("metal_2_r0")].split(",")
    rows[names.index("metal_0_r0")] = ",".join(["metal_0_r0"] + copy[1:])
    # A real object whose reading is a training reading's spectrum.
    rows[names.index("hex_key")] = ",".join(["hex_key"] + copy[1:])
    spectra.write_text("\n".join(rows) + "\n")
    outside = tmp_path / "elsewhere.ply"
    shutil.copy(mine / "real_clouds" / "nylon_rod.ply", outside)
    (mine / "real_clouds" / "nylon_rod.ply").unlink()
    (mine / "real_clouds" / "nylon_rod.ply").symlink_to(outside)
    edit(real, 7, lambda row: row.replace("lens_cloth.ply", "cloth_pad.ply"))   # a shared cloud
    # No training reading of sponge: wipe keeps microfibre only, 2 objects x 3 readings.
    kept = [r for r in labels.read_text().splitlines()
            if not (r.startswith("sponge_") and r.endswith(",train"))]
    labels.write_text("\n".join(kept) + "\n")
    messages = problems_of(mine)
    assert any("field 'reading'" in m and "test reading metal_0_r0 has the spectrum of "
               "training reading metal_2_r0" in m for m in messages), messages
    assert any("line 3, field 'reading'" in m and "(or has the spectrum of) a training reading"
               in m for m in messages), messages
    assert any("line 5, field 'cloud'" in m and "a link to a file outside the data folder" in m
               for m in messages), messages
    assert any("line 7, field 'cloud'" in m and "the cloud of object cloth_pad (line 6) too" in m
               for m in messages), messages
    # 9 train readings of microfibre (3 objects x 3): enough; the check counts per action.
    assert not any("its material network needs" in m for m in messages)
    kept = [r for r in labels.read_text().splitlines()
            if not (r.startswith("microfibre_") and r.endswith(",train"))]
    labels.write_text("\n".join(kept) + "\n")
    messages = problems_of(mine)
    assert any("action wipe: 0 train readings of a suitable material (microfibre, sponge) and "
               "18 of others; its material network needs 2 and 1" in m for m in messages)


def test_a_stray_carriage_return_in_a_labels_table_is_named(mine):
    labels = mine / "material_labels.csv"
    text = labels.read_text().replace("metal_1_r0,", "metal_1\r_r0,", 1)
    labels.write_text("# a comment line first\n" + text)
    messages = problems_of(mine)
    assert any(f"{labels}, line 6: a stray carriage return" in m for m in messages), messages


def test_the_experiments_refuse_a_spoiled_data_set_with_every_problem(mine, monkeypatch):
    edit(mine / "material_labels.csv", 3, lambda row: row.replace(",test", ",tset"))
    edit(mine / "material_labels.csv", 4, lambda row: "nowhere," + row.split(",", 1)[1])
    with datasets.using_data_root(mine):
        with pytest.raises(DataProblems) as caught:
            datacheck.require("exp2")
    text = [str(e) for e in caught.value.errors]
    assert len(text) == 2
    assert "split must be train or test, not 'tset'" in text[0]
    assert "reading nowhere is not in spectra.csv" in text[1]


def test_the_command_line_check_exits_2_and_names_the_fix(mine, capsys):
    assert main(["data", "check", str(mine)]) == 2
    out = capsys.readouterr().out
    assert "set SETS and SET_SIZE lower" in out and "2 problems found" in out


def test_train_from_a_data_set_refuses_a_folder_without_labels(tmp_path, capsys):
    assert main(["train", "--data", str(tmp_path), "--action", "turn", "-o",
                 str(tmp_path / "m")]) == 2
    assert "no shape_labels.csv" in capsys.readouterr().err
    assert main(["train", "--action", "turn", "-o", str(tmp_path / "m")]) == 2
    assert "give --suitable and --unsuitable" in capsys.readouterr().err


# --- end to end ----------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.long
def test_the_walkthrough_of_own_data_runs_as_written(tmp_path):
    """Every command of the block as written, with QUICK=1 as the experiments' QUICK runs
    have it (a few epochs a network, 2 extra draws of sets, and ``toolsub train``'s quick
    schedule): the made-up shapes and materials are easy enough that the networks still learn
    them, which the test checks; what the fast schedule adds (validation split, early stopping)
    is checked in tests/test_training_loop.py and tests/test_models.py."""
    text = (ROOT / "docs" / "own-data.md").read_text()
    block = re.search(r"<!-- walkthrough -->\s*```sh\n(.*?)```", text, re.S).group(1)
    env = {k: v for k, v in os.environ.items()
           if k not in ("TOOLSUB_DATA_DIR", "RESULTS", "SEEDS", "MATERIAL_SEEDS", "SETS", "JOBS",
                        "SET_SIZE", "DRAWS")}
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    env["QUICK"] = "1"
    # One process a command: the other test worker holds the other core, and each pair of
    # worker processes would import TensorFlow again (8 s of CPU each) for a few seconds of
    # fits. The test checks what the commands write and that the networks learn, not which
    # process computed a cell; worker processes are tested in tests/test_runner.py.
    env["JOBS"] = "1"
    out = subprocess.run(["bash", "-euo", "pipefail", "-c", block], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:] + out.stdout[-3000:]
    assert "no problems found" in out.stdout
    assert "left out: the released networks (published)" in out.stdout
    results = tmp_path / "mine-results"
    page = (results / "report.md").read_text()
    assert "| method | protocol | turn | wipe |" in page
    for name in ("exp1", "exp2", "exp3"):
        assert (results / f"report_{name}.png").stat().st_size > 1000
    # The example is the smallest layout (clouds and shape_labels.csv, no ESF tables):
    # experiment 1 computed the ESF itself, scored every test cloud of the labels table, and
    # wrote nothing into the data folder.
    labels = pd.read_csv(tmp_path / "mine" / "shape_labels.csv")
    scores = pd.read_csv(results / "exp1" / "scores.csv")
    assert set(scores["item"]) == set(labels.loc[labels["split"] == "test", "name"])
    assert not (tmp_path / "mine" / "shape_data").exists()
    shape = pd.read_csv(results / "exp1" / "summary.csv")
    means = shape[shape["action"] == "mean"].set_index(["protocol", "method"])["accuracy"]
    # Every method of the paper but the released networks, and each learns the made-up shapes.
    assert {m for _, m in means.index} == {"dual", "simple", "superquadric"}
    assert means.min() >= 0.7
    summary = (results / "exp2" / "summary.csv").read_text()
    assert "declared-split,multiclass,turn" in summary
    sets = (results / "exp3" / "sets.csv").read_text().splitlines()
    draws = 1 + Settings.from_env({"QUICK": "1"}).extra_draws()     # draw 0 and QUICK's extra
    assert len(sets) - 1 == draws * 2 * 3 * 5     # draws x 2 actions x 3 sets x 5 objects
    ranked = re.findall(r"^\s+\d+\s+(\S+)", out.stdout.split("rank  object")[-1], re.M)
    assert len(ranked) == 5
    # The ranking of turn puts the metal and plastic rods first.
    assert set(ranked[:2]) <= {"steel_driver", "hex_key", "plastic_driver", "nylon_rod"}
