"""toolsub data check: every problem of a data folder at once, as a researcher fixing a data set
of their own meets them; and the experiments run the same check before any work."""

import numpy as np
import pytest

from factories import write_cloud_dataset, write_ply
from toolsub import datacheck
from toolsub.cli import main
from toolsub.errors import DataProblems


@pytest.fixture
def mine(tmp_path):
    """A made-up data set of clouds and shape_labels.csv (long boxes suit, cubes do not)."""
    return write_cloud_dataset(tmp_path / "mine", np.random.default_rng(3), per_class=2, tests=2)


def spoil(root):
    """Five mistakes in the labels table and two broken clouds; returns what each looks like."""
    labels = root / "shape_labels.csv"
    lines = labels.read_text().splitlines()
    header, rows = lines[0], lines[1:]
    first = rows[0].split(",")
    rows[1] = ",".join([rows[1].split(",")[0], "cut", "train", "2"])             # bad label
    rows[2] = ",".join([rows[2].split(",")[0], "cut", "tset", "1"])              # bad split
    rows.append(",".join(first))                                                  # a repeat
    rows.append("missing_1.ply,cut,train,0")                                      # no cloud
    rows.append("just,two")                                                       # columns
    labels.write_text("\n".join([header] + rows) + "\n")
    # Two clouds of rows that stay sound (a row with a mistake names no cloud to read).
    cloud, second = (next((root / "point_clouds").rglob(rows[i].split(",")[0])) for i in (0, 3))
    cloud.write_text("ply\nformat ascii 1.0\nelement vertex 5\nend_header\n")
    points = np.random.default_rng(0).normal(size=(40, 3)).astype(np.float32)
    points[7] = np.nan
    write_ply(second, points)
    return {"line 3, field 'label'": "label must be 0 or 1, not '2'",
            "line 4, field 'split'": "split must be one of train, test, anchor",
            f"line {len(rows) - 1}": "twice (also line 2)",
            f"line {len(rows)}, field 'name'": "missing_1.ply: no such cloud",
            f"line {len(rows) + 1}": "the row has 2 columns, the header 4",
            cloud.name: "element 'vertex' has 5 records but no properties",
            second.name: "NaN or infinite coordinates"}


def test_a_sound_data_set_is_ready_for_experiment_1_only(mine):
    report = datacheck.check_data_folder(mine)
    assert report.ok
    status = {part.name: part.status for part in report.parts}
    assert status == {"exp1": "ready", "exp2": "not available", "exp3": "not available"}
    text = report.text()
    assert "shape_labels.csv: " in text and "no problems found" in text


def test_every_problem_is_listed_with_its_file_line_and_field(mine):
    expected = spoil(mine)
    report = datacheck.check_data_folder(mine)
    messages = [str(p) for p in report.problems]
    assert len(messages) == len(expected)
    for where, what in expected.items():
        assert sum(where in m and what in m for m in messages) == 1, (where, messages)
    labels = [m for m in messages if "shape_labels.csv" in m]
    assert labels == sorted(labels, key=lambda m: int(m.split("line ")[1].split(",")[0]
                                                      .split(":")[0]))


def test_the_command_lists_them_all_and_exits_2(mine, capsys):
    spoil(mine)
    assert main(["data", "check", str(mine)]) == 2
    out = capsys.readouterr().out
    assert "experiment 1 (shape): 7 problems" in out and "7 problems found" in out
    with pytest.raises(SystemExit) as info:        # a folder without `check`: a usage error
        main(["data", str(mine)])
    assert info.value.code == 2 and "invalid choice" in capsys.readouterr().err


def test_the_experiment_refuses_with_every_problem_before_any_work(mine, tmp_path,
                                                                   monkeypatch):
    from toolsub.experiments import exp1
    from toolsub.experiments.settings import Settings

    spoil(mine)
    monkeypatch.setenv("TOOLSUB_DATA_DIR", str(mine))
    with pytest.raises(DataProblems) as info:
        exp1.main(Settings(seeds=(0,), quick=True, jobs=1, results=tmp_path / "results"))
    assert len(info.value.errors) == 7 and "7 problems in " in str(info.value)
    assert not (tmp_path / "results").exists()


def test_the_labels_table_reports_all_its_problems_at_once(mine, monkeypatch):
    from toolsub import datasets

    spoil(mine)
    monkeypatch.setenv("TOOLSUB_DATA_DIR", str(mine))
    with pytest.raises(DataProblems) as info:
        datasets.shape_labels()
    assert len(info.value.errors) == 4          # the table's four; its clouds are not read
    assert len(info.value.problems) == 4        # one line each on the command line


def test_a_missing_folder_says_so(tmp_path):
    assert main(["data", "check", str(tmp_path / "nowhere")]) == 2


@pytest.mark.data
def test_the_authors_data_is_ready_for_every_experiment():
    from toolsub import datasets

    report = datacheck.check_data_folder(datasets.data_root())
    assert report.ok and all(part.status == "ready" for part in report.parts)


def test_a_data_set_brings_its_own_actions(tmp_path, monkeypatch):
    from factories import write_own_actions_dataset
    from toolsub import datasets

    root = write_own_actions_dataset(tmp_path / "lab", np.random.default_rng(0))
    report = datacheck.check_data_folder(root)
    assert report.ok, report.text()
    assert "actions.csv: actions turn, wipe; materials metal, plastic, foam, fabric" in \
        report.text()
    monkeypatch.setenv("TOOLSUB_DATA_DIR", str(root))
    assert datasets.action_table().actions == ("turn", "wipe")
    assert datasets.check_action("Wipe") == "wipe"
    assert len(datasets.shape_train("turn").objects) == 8
    # An action of the paper's table is not one of this data set's:
    with open(root / "shape_labels.csv", "a") as labels:
        labels.write("turn_0.ply,cut,train,1\n")
    problems = datacheck.check_data_folder(root).problems
    assert len(problems) == 1 and "unknown action 'cut': the known actions are turn, wipe" in \
        str(problems[0]) and problems[0].field == "action"


def test_a_malformed_actions_table_is_said_first_and_hides_nothing(tmp_path):
    from factories import write_own_actions_dataset

    root = write_own_actions_dataset(tmp_path / "lab", np.random.default_rng(0))
    (root / "actions.csv").write_text("action,metal\nturn,2\n")
    problems = datacheck.check_data_folder(root).problems
    # Its line once (not once per experiment), then every row of an action it lacks.
    assert problems[0].line == 2 and "cells must be 0 or 1 (metal: '2')" in str(problems[0])
    assert sum(p.path == problems[0].path for p in problems) == 1
    rest = problems[1:]
    assert rest and all("unknown action 'wipe'" in str(p) and p.field == "action"
                        for p in rest)
