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
    assert "FAILED" in captured.err and "shape_data/cut/esf_cut_train.csv" in captured.err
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
