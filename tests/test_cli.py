import subprocess
import sys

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
