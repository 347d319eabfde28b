import subprocess
import sys

import pytest

from toolsub.cli import main


def test_data_with_bad_source_exits_2_without_traceback(tmp_path, capsys):
    code = main(["data", "--dest", str(tmp_path / "d"), "--source", str(tmp_path / "nowhere")])
    err = capsys.readouterr().err
    assert code == 2
    assert "not a folder" in err and "Traceback" not in err


def test_data_reports_each_failed_file(tmp_path, capsys):
    (tmp_path / "empty-release").mkdir()
    code = main(["data", "--dest", str(tmp_path / "d"), "--source",
                 str(tmp_path / "empty-release")])
    captured = capsys.readouterr()
    assert code == 2
    assert "toolsub: " in captured.err and "shape_data/cut/esf_cut_train.csv" in captured.err
    assert "649 of 649 files have no valid copy" in captured.err
    assert not any(p.is_file() for p in (tmp_path / "d").rglob("*"))


def test_help_lists_commands():
    out = subprocess.run([sys.executable, "-m", "toolsub.cli", "--help"], capture_output=True,
                         text=True, check=True).stdout
    assert "data" in out


@pytest.mark.data
def test_data_end_to_end_into_another_folder(tmp_path, capsys):
    from toolsub import datasets, fetch

    source = fetch.default_source()
    if "://" in source:
        pytest.skip("no local copy of the release to fetch from")
    assert main(["data", "--dest", str(tmp_path), "--source", source]) == 0
    assert "649 copied" in capsys.readouterr().out
    assert main(["data", "--dest", str(tmp_path), "--source", source]) == 0
    assert "(0 copied, 0 repaired); 0 released models converted" in capsys.readouterr().out
    assert len(list((tmp_path / "published").glob("*.npz"))) == 12
    assert datasets.data_root() != tmp_path  # --dest did not leak into the process


def test_esf_command_writes_csv_and_reports_bad_files(tmp_path, capsys, rng):
    import numpy as np

    from factories import write_ply
    from toolsub.io.esf_csv import read_esf_csv

    folder = tmp_path / "clouds"
    folder.mkdir()
    for i in range(3):
        write_ply(folder / f"tool_{i}.ply", rng.normal(size=(300, 3)).astype(np.float32))
    (folder / "broken.ply").write_bytes(b"ply\nformat ascii 1.0\nelement vertex 5\n")
    write_ply(folder / "line.ply", np.outer(np.arange(10.0), [1, 1, 1]).astype(np.float32))
    out = tmp_path / "esf.csv"
    code = main(["esf", str(folder), "--seed", "3", "--jobs", "2", "-o", str(out)])
    captured = capsys.readouterr()
    assert code == 2
    assert "broken.ply: no 'end_header'" in captured.err
    assert "line.ply: the points lie on a line" in captured.err
    assert "2 of 5 files failed" in captured.err and "Traceback" not in captured.err
    table = read_esf_csv(out)
    assert table.objects == ["tool_0.ply", "tool_1.ply", "tool_2.ply"]
    again = tmp_path / "again.csv"
    assert main(["esf", *(str(folder / f"tool_{i}.ply") for i in range(3)), "-o", str(again),
                 "--seed", "3", "--jobs", "1"]) == 0
    assert again.read_text() == out.read_text()  # same seed, other job count: same file


def test_esf_command_with_nothing_to_read(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["esf", str(tmp_path / "empty"), "-o", str(tmp_path / "x.csv")]) == 2
    assert "no .ply files" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.data
def test_esf_command_on_the_released_cut_clouds(tmp_path):
    from pathlib import Path

    from toolsub import datasets
    from toolsub.io.esf_csv import read_esf_csv

    out = tmp_path / "cut.csv"
    exe = Path(sys.executable).with_name("toolsub")  # the venv's entry point
    assert exe.exists(), "the toolsub command is not installed"
    done = subprocess.run([exe, "esf", str(datasets.data_root() / "point_clouds" / "CUT"),
                           "-o", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    table = read_esf_csv(out)
    assert len(table) == len(datasets.training_cloud_paths("cut"))
