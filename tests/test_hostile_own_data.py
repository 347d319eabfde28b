"""A lab's own files, hostile (issue 39): every bad table gets its line, the check lists
everything, nothing is written outside the output, nothing the user had is lost."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from toolsub import datacheck
from toolsub.actions import read_action_table
from toolsub.cli import main
from toolsub.example_dataset import write_example_dataset
from toolsub.io.names import name_problem
from toolsub.io.tables import MAX_LINE_PROBLEMS, table_rows
from toolsub.io.writers import write_frame

PLAN = (3, 5)     # the example's real objects allow sets of 5


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    return write_example_dataset(tmp_path_factory.mktemp("own") / "example")


@pytest.fixture
def lab(example, tmp_path):
    return shutil.copytree(example, tmp_path / "lab", symlinks=True)


def _problems(root):
    return [str(p) for p in datacheck.check_data_folder(root, set_plan=PLAN).problems]


def _edit(path, line, change):
    lines = path.read_text().split("\n")
    lines[line - 1] = change(lines[line - 1])
    path.write_text("\n".join(lines))


def test_the_example_is_clean(example):
    assert _problems(example) == []


def test_the_table_reader_reports_every_bad_line_and_reads_on(tmp_path):
    path = tmp_path / "t.csv"
    path.write_bytes(b"\xef\xbb\xbfa,b\r\n# a comment\r\nx,\"1\r\n" + b"caf\xe9,2\r\n"
                     b"y,3\r\n" + b"z," + b"9" * 140_000 + b"\r\nw,\x00\r\nv,4\r\n")
    problems = []
    rows = list(table_rows(path, problems))
    assert rows == [(1, ["a", "b"]), (5, ["y", "3"]), (8, ["v", "4"])]
    said = {p.line: p.problem for p in problems}
    assert set(said) == {3, 4, 6, 7} and all(p.path == str(path) for p in problems)
    assert "unterminated quote" in said[3] and "not UTF-8 text (byte 0xe9" in said[4]
    assert "longer than 131,072" in said[6] and "NUL byte" in said[7]


def test_a_binary_file_stops_after_so_many_bad_lines(tmp_path):
    path = tmp_path / "t.csv"
    path.write_bytes(b"\xff\n" * 1000)
    problems = []
    assert list(table_rows(path, problems)) == []
    assert len(problems) == MAX_LINE_PROBLEMS + 1 and "reading stopped" in problems[-1].problem


@pytest.mark.parametrize("make", ["fifo", "folder", "dangling", "device"])
def test_a_table_that_is_no_file_is_one_problem_unopened(tmp_path, make):
    path = tmp_path / "actions.csv"
    {"fifo": lambda: os.mkfifo(path), "folder": lambda: path.mkdir(),
     "dangling": lambda: path.symlink_to(tmp_path / "nowhere"),
     "device": lambda: path.symlink_to("/dev/zero")}[make]()
    table, problems = read_action_table(path)
    assert table is None and len(problems) == 1 and problems[0].path == str(path)


def test_a_bom_and_crlf_actions_table_reads(tmp_path):
    path = tmp_path / "actions.csv"
    path.write_bytes(b"\xef\xbb\xbfaction,wood,metal\r\nhit,1,1\r\nstir,1,0\r\n")
    table, problems = read_action_table(path)
    assert problems == [] and table.actions == ("hit", "stir")


def test_every_bad_line_of_actions_csv_is_said_once_and_hides_nothing(lab):
    actions = lab / "actions.csv"
    actions.write_bytes(actions.read_bytes() + b"caf\xe9,1,0,0,0\nmean,1,0,0,0\n,0,1,0,0\n")
    labels = lab / "shape_labels.csv"
    _edit(labels, 2, lambda row: row.replace(",train,", ",trian,"))
    problems = _problems(lab)
    ours = [p for p in problems if "actions.csv" in p.split(":")[0]]
    assert len(ours) == 3 and sum("not UTF-8" in p for p in ours) == 1
    assert any("'mean'" in p and "mean row" in p for p in ours)
    assert any("has no name" in p for p in ours)
    assert any("shape_labels.csv, line 2, field 'split'" in p for p in problems)


def test_an_unreadable_actions_table_does_not_flood_the_rest(lab):
    (lab / "actions.csv").unlink()
    os.mkfifo(lab / "actions.csv")
    report = datacheck.check_data_folder(lab, set_plan=PLAN)
    assert len(report.problems) == 1 and "not a regular file" in str(report.problems[0])
    assert "not checked whole" in report.text()


def test_an_empty_folder_is_a_problem(tmp_path):
    assert main(["data", "check", str(tmp_path)]) == 2
    assert "holds no data set" in " ".join(_problems(tmp_path))


def test_an_unreadable_labels_table_does_not_stop_the_check(lab):
    (lab / "shape_labels.csv").unlink()
    (lab / "shape_labels.csv").mkdir()
    _edit(lab / "material_labels.csv", 3, lambda row: row.replace(",test", ",later"))
    problems = _problems(lab)
    assert any("shape_labels.csv: is a folder" in p for p in problems)
    assert any("material_labels.csv, line 3, field 'split'" in p for p in problems)


def test_a_stray_carriage_return_hides_nothing_and_adds_nothing(lab):
    spectra = lab / "spectra.csv"
    lines = spectra.read_text().split("\n")
    lines[4] = lines[4] + "\r" + lines.pop(5)          # two rows joined by a bare CR
    cells = lines[40].split(",")
    cells[2] = "nan"
    lines[40] = ",".join(cells)
    spectra.write_text("\n".join(lines))
    problems = _problems(lab)
    assert any("spectra.csv, line 5: a stray carriage return" in p for p in problems)
    assert any("spectra.csv, line 41" in p and "'nan'" in p for p in problems)
    assert not any("not in spectra.csv" in p for p in problems), problems


@pytest.mark.parametrize("table, line, column, name", [
    ("actions.csv", 3, 0, "x/../../../../escaped"), ("actions.csv", 3, 0, "wipe it"),
    ("actions.csv", 3, 0, "wïpe"), ("spectra.csv", 3, 0, "=cmd"),
    ("real_objects.csv", 2, 0, "bad name"), ("material_labels.csv", 2, 1, "=HYPERLINK()"),
])
def test_one_name_rule_in_every_table(lab, table, line, column, name):
    def rename(row):
        cells = row.split(",")
        cells[column] = name
        return ",".join(cells)

    _edit(lab / table, line, rename)
    problems = _problems(lab)
    assert any(f"{table}, line {line}" in p and "a name is ASCII letters" in p
               for p in problems), problems


def test_the_name_rule():
    assert name_problem("cut_1.ply", "cloud") is None and name_problem("a+b-c.d", "reading") is None
    for bad in ("", "..", ".hidden", "a/b", "a b", "é", "=1+2", "x" * 65, "-x"):
        assert name_problem(bad, "object"), bad
    assert "mean row" in name_problem("MEAN", "action")
    assert name_problem("mean", "object") is None


def test_the_documented_rules_are_checked(lab):
    labels = lab / "shape_labels.csv"
    text = labels.read_text().split("\n")
    # Every train row of wipe labelled 0.
    labels.write_text("\n".join(r.replace(",wipe,train,1", ",wipe,train,0") for r in text))
    # A cloud's name in a second folder.
    first = next((lab / "point_clouds").rglob("*.ply"))
    other = lab / "point_clouds" / "ELSEWHERE"
    other.mkdir()
    shutil.copy(first, other / first.name)
    # A material column twice, and a reading far beyond any spectrometer's.
    actions = lab / "actions.csv"
    _edit(actions, 2, lambda row: row + ",metal")
    for line in (3, 4):
        _edit(actions, line, lambda row: row + ",0")
    _edit(lab / "spectra.csv", 3, lambda row: ",".join(row.split(",")[:5] + ["1e308"]
                                                       + row.split(",")[6:]))
    problems = _problems(lab)
    assert any("action wipe: train rows labelled 0 only" in p for p in problems)
    assert any(f"two clouds are named {first.name}" in p for p in problems)
    assert any("'metal' heads two columns" in p for p in problems)
    assert any("spectra.csv, line 3" in p and "at most 1e+09" in p for p in problems)


def test_a_real_object_may_not_be_a_training_cloud(lab):
    train = next(r.split(",")[0] for r in (lab / "shape_labels.csv").read_text().splitlines()
                 if ",train," in r)
    source = next((lab / "point_clouds").rglob(train))
    row = (lab / "real_objects.csv").read_text().splitlines()[1]
    shutil.copy(source, lab / row.split(",")[1])
    problems = _problems(lab)
    assert any("real_objects.csv, line 2, field 'cloud'" in p and "shape training object" in p
               for p in problems), problems


def test_the_experiments_list_every_problem_before_any_work(lab, tmp_path):
    _edit(lab / "shape_labels.csv", 2, lambda row: row.replace(",train,", ",trian,"))
    _edit(lab / "material_labels.csv", 2, lambda row: row.replace(",test", ",tset"))
    env = {**os.environ, "TOOLSUB_DATA_DIR": str(lab), "RESULTS": str(tmp_path / "out"),
           "QUICK": "1"}
    done = subprocess.run([sys.executable, "-m", "toolsub.runs", "exp1"], env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "shape_labels.csv, line 2, field 'split'" in done.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").rglob("*.csv"))


def test_train_data_lists_every_file_s_problems(lab, tmp_path, capsys):
    _edit(lab / "shape_labels.csv", 2, lambda row: row.replace(",train,", ",trian,"))
    _edit(lab / "material_labels.csv", 2, lambda row: row.replace(",test", ",tset"))
    assert main(["train", "--action", "turn", "--data", str(lab), "-o", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert "shape_labels.csv, line 2" in err and "material_labels.csv, line 2" in err
    assert not (tmp_path / "m").exists()


def test_train_refuses_a_folder_of_other_files_and_removes_nothing(tmp_path, capsys):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "shape_keep.npz").write_bytes(b"mine")
    code = main(["train", "--action", "turn", "--suitable", str(tmp_path),
                 "--unsuitable", str(tmp_path), "-o", str(folder)])
    assert code == 2 and "no model set" in capsys.readouterr().err
    assert (folder / "shape_keep.npz").read_bytes() == b"mine"


def test_a_full_disk_leaves_no_half_written_example(tmp_path):
    script = ("import resource, sys; resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096));"
              "from toolsub.cli import main; sys.exit(main(['data', 'example', sys.argv[1]]))")
    done = subprocess.run([sys.executable, "-c", script, str(tmp_path / "ex")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "cannot be written" in done.stderr
    assert list(tmp_path.iterdir()) == []


def test_nothing_is_written_in_home(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("KERAS_HOME", "MPLCONFIGDIR")}
    code = ("import toolsub.models.networks, matplotlib; matplotlib.use('Agg');"
            "import matplotlib.pyplot as plt; plt.figure(); plt.savefig(__import__('sys').argv[1])")
    subprocess.run([sys.executable, "-c", code, str(tmp_path / "x.png")],
                   env={**env, "HOME": str(home)}, check=True, timeout=120)
    assert list(home.iterdir()) == []


def test_names_that_look_like_formulas_are_written_as_text(tmp_path):
    path = tmp_path / "scores.csv"
    write_frame(pd.DataFrame({"item": ["=cmd()", "+1", "mug"], "score": [0.5, -1.0, 2.0]}),
                path)
    assert path.read_text().splitlines()[1:] == ["'=cmd(),0.5", "'+1,-1", "mug,2"]


def test_thumbnails_take_any_name():
    from toolsub.io.npz_store import npz_bytes

    arrays = {"file": np.zeros((2, 3), np.float32), "mug": np.ones((1, 3), np.float32)}
    data = npz_bytes(arrays)
    with np.load(__import__("io").BytesIO(data)) as loaded:
        assert sorted(loaded.files) == ["file", "mug"]
    assert npz_bytes(arrays) == data       # the same bytes for the same arrays
