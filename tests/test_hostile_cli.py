"""The second round of hostile input (issue 19), on the command line: outputs that are inputs,
file names that are not UTF-8 or hold control characters, writes that fail, arguments and
inputs checked before the expensive step, broken pipes, and one-line messages."""

import errno
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import fuzz
from factories import scio_text, write_ply
from toolsub.cli import main
from toolsub.io.esf_csv import read_esf_csv

HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    return fuzz.tiny_model_set(tmp_path_factory.mktemp("models") / "set")


def cloud(path, seed=0, n=200):
    rng = np.random.default_rng(seed)
    return write_ply(path, rng.normal(size=(n, 3)).astype(np.float32) * [3, 1, 0.5])


def one_line(err):
    lines = [line for line in err.strip().splitlines() if line]
    assert "Traceback" not in err
    return lines


def rank(models, *args):
    return ["rank", "--action", "stir", "--models", str(models), *map(str, args)]


# --- data loss: an output that is an input ---------------------------------------------------

@pytest.mark.parametrize("command", ["esf", "rank"])
@pytest.mark.parametrize("how", ["same", "link", "hardlink"])
def test_an_output_that_is_an_input_is_refused_and_the_input_kept(tmp_path, capsys, models,
                                                                   command, how):
    a, b = cloud(tmp_path / "a.ply"), cloud(tmp_path / "b.ply", 1)
    before = a.read_bytes()
    out = a
    if how == "link":
        out = tmp_path / "out.ply"
        out.symlink_to(a)
    elif how == "hardlink":
        out = tmp_path / "out.ply"
        os.link(a, out)
    args = ["esf", a, b, "-o", out] if command == "esf" else rank(models, a, b, "-o", out)
    assert main([str(x) for x in args]) == 2
    err = one_line(capsys.readouterr().err)
    assert len(err) == 1 and "is also an input" in err[0]
    assert a.read_bytes() == before


def test_rank_refuses_to_write_over_its_spectra(tmp_path, capsys, models):
    a = cloud(tmp_path / "a.ply")
    scans = tmp_path / "scans.csv"
    scans.write_text(scio_text(["a"], ["wood"], np.full((1, 331), 0.5)))
    before = scans.read_bytes()
    assert main(rank(models, a, "--spectra", scans, "-o", scans)) == 2
    assert "is also an input" in capsys.readouterr().err and scans.read_bytes() == before


def test_rank_refuses_to_write_over_its_model_set(tmp_path, capsys, models):
    import shutil

    folder = tmp_path / "set"
    shutil.copytree(models, folder)
    before = (folder / "manifest.json").read_bytes()
    assert main(rank(folder, cloud(tmp_path / "a.ply"), "-o", folder / "manifest.json")) == 2
    assert "is also an input" in capsys.readouterr().err
    assert (folder / "manifest.json").read_bytes() == before


# --- file names that are not UTF-8, control characters, spreadsheet formulas -----------------

def test_esf_keeps_good_files_when_one_name_is_not_utf8(tmp_path, capsys):
    folder = tmp_path / "in"
    cloud(folder / "good.ply")
    cloud(Path(os.fsdecode(bytes(folder) + b"/bad\xff.ply")), 1)
    out = tmp_path / "out.csv"
    assert main(["esf", str(folder), "-o", str(out)]) == 2
    err = one_line(capsys.readouterr().err)
    assert len(err) == 2 and "bad\\xff.ply" in err[0] and "not valid UTF-8" in err[0]
    assert read_esf_csv(out).objects == ["good.ply"]


@pytest.mark.parametrize("fmt", ["table", "json", "html"])
def test_rank_prints_and_writes_names_that_are_not_utf8(tmp_path, capsys, models, fmt):
    odd = Path(os.fsdecode(bytes(tmp_path) + b"/odd\xff.ply"))
    cloud(odd)
    shown = "odd\\\\xff" if fmt == "json" else "odd\\xff"      # JSON escapes the backslash
    assert main(rank(models, odd, "--format", fmt)) == 0
    assert shown in capsys.readouterr().out
    out = tmp_path / f"r.{fmt}"
    assert main(rank(models, odd, "--format", fmt, "-o", out)) == 0
    assert shown in out.read_bytes().decode("utf-8")


def test_rank_on_a_strict_ascii_stdout(tmp_path, models):
    odd = Path(os.fsdecode(bytes(tmp_path) + b"/odd\xff\xc3\xa9.ply"))
    cloud(odd)
    env = {**os.environ, "PYTHONIOENCODING": "ascii:strict"}
    out = subprocess.run([sys.executable, "-m", "toolsub.cli", *rank(models, odd)],
                         capture_output=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr.decode()[-2000:]
    assert b"odd\\xff" in out.stdout and b"Traceback" not in out.stderr


def test_control_characters_in_names_do_not_reach_the_terminal(tmp_path, capsys, models):
    forged = tmp_path / "a\n   1  forged    0.999\x1b[31m.ply"
    cloud(forged)
    assert main(rank(models, forged)) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\\x1b" in out and "a\\n" in out
    assert len(out.strip().splitlines()) == 3           # the heading, the columns, one row


def test_esf_names_that_look_like_formulas_stay_text(tmp_path, capsys):
    cloud(tmp_path / "in" / "=1+2.ply")
    cloud(tmp_path / "in" / "@SUM(A1).ply", 1)
    out = tmp_path / "out.csv"
    assert main(["esf", str(tmp_path / "in"), "-o", str(out)]) == 0
    cells = [line.split(",")[0] for line in out.read_text().splitlines()[1:]]
    assert all(c.startswith("'") for c in cells)
    assert sorted(read_esf_csv(out).objects) == ["=1+2.ply", "@SUM(A1).ply"]
    # A name that looks like a UTF-7 escape run reads back as written (a UTF-8 mark).
    cloud(tmp_path / "in" / "a+AF8-b.ply", 2)
    assert main(["esf", str(tmp_path / "in"), "-o", str(out)]) == 0
    assert "a+AF8-b.ply" in read_esf_csv(out).objects


def test_the_html_page_escapes_every_name_path_and_note(tmp_path, models):
    hostile = tmp_path / "<script>alert(1)<\\script>&amp;\".ply"
    cloud(hostile)
    scans = tmp_path / "s<b>.csv"
    scans.write_text(scio_text(["other<i>"], ["wood"], np.full((1, 331), 0.5)))
    out = tmp_path / "r.html"
    assert main(rank(models, hostile, "--spectra", scans, "--format", "html", "-o", out)) == 0
    page = out.read_text()
    assert "<script>" not in page and "<b>" not in page and "other<i>" not in page
    assert "&lt;script&gt;" in page


# --- writes that fail --------------------------------------------------------------------------

@pytest.mark.parametrize("target", ["long", "/proc/x.csv", "empty", "fifo", "/dev/null"])
@pytest.mark.parametrize("command", ["esf", "rank"])
def test_outputs_that_cannot_be_written_are_refused_before_work(tmp_path, capsys, models,
                                                                target, command):
    a = cloud(tmp_path / "a.ply")
    output = {"long": str(tmp_path / ("x" * 300 + ".csv")), "empty": ""}.get(target, target)
    if target == "fifo":
        output = str(tmp_path / "pipe.csv")
        os.mkfifo(output)
    args = ["esf", str(a), "-o", output] if command == "esf" else rank(models, a, "-o", output)
    assert main(args) == 2
    err = one_line(capsys.readouterr().err)
    assert len(err) == 1 and err[0].startswith("toolsub: error: ")
    assert ".: is a folder" not in err[0]
    assert not list(tmp_path.rglob("*.part"))
    if target == "/dev/null":
        assert Path("/dev/null").is_char_device()


def test_train_refuses_a_long_action_and_an_unwritable_set_before_training(tmp_path, capsys):
    for i in range(3):
        cloud(tmp_path / "good" / f"g{i}.ply", i)
        cloud(tmp_path / "bad" / f"b{i}.ply", 10 + i)
    base = ["train", "--suitable", str(tmp_path / "good"), "--unsuitable", str(tmp_path / "bad")]
    cases = [["--action", "a" * 300, "-o", str(tmp_path / "m")],
             ["--action", "ladle", "-o", "/proc/models"],
             ["--action", "ladle", "-o", str(tmp_path / "good" / "g0.ply")],
             ["--action", "ladle", "--materials", "metal", "-o", str(tmp_path / "m")],
             ["--action", "ladle", "--schedule", "slow", "-o", str(tmp_path / "m")]]
    for extra in cases:
        start = time.perf_counter()
        assert main(base + extra) == 2
        err = one_line(capsys.readouterr().err)
        assert len(err) == 1 and err[0].startswith("toolsub: error: ")
        assert time.perf_counter() - start < 2, extra       # before any ESF or training
    with pytest.raises(SystemExit):
        main(base + ["--action", "ladle", "--seed", "-1", "-o", str(tmp_path / "m")])


@pytest.mark.slow
def test_train_reports_a_save_that_fails_in_one_line(tmp_path, capsys, monkeypatch):
    from toolsub.modelset import ModelSet

    for i in range(3):
        cloud(tmp_path / "good" / f"g{i}.ply", i)
        cloud(tmp_path / "bad" / f"b{i}.ply", 10 + i)

    def read_only(self, folder):
        raise OSError(errno.EROFS, "Read-only file system", str(folder))

    monkeypatch.setattr(ModelSet, "save", read_only)
    assert main(["train", "--action", "ladle", "--suitable", str(tmp_path / "good"),
                 "--unsuitable", str(tmp_path / "bad"), "-o", str(tmp_path / "m"),
                 "--no-estimate", "--schedule", "quick"]) == 2   # the save is what fails
    err = one_line(capsys.readouterr().err)
    assert len(err) == 1 and "Read-only file system" in err[0]


def test_data_reports_a_read_only_published_folder_in_one_line(tmp_path, capsys, monkeypatch):
    from toolsub import fetch, published

    monkeypatch.setattr(fetch, "fetch", lambda dest, source: fetch.FetchReport(checked=1))

    def read_only(force=False):
        raise PermissionError(errno.EACCES, "Permission denied", str(tmp_path / "published"))

    monkeypatch.setattr(published, "convert_all", read_only)
    assert main(["data", "--dest", str(tmp_path)]) == 2
    err = one_line(capsys.readouterr().err)
    assert len(err) == 1 and "cannot write the converted models" in err[0]


# --- train: every input checked before the expensive step ----------------------------------------

def test_train_lists_every_bad_cloud_before_hashing_or_describing(tmp_path, capsys):
    good, bad = tmp_path / "good", tmp_path / "bad"
    for i in range(3):
        cloud(good / f"g{i}.ply", i)
        cloud(bad / f"b{i}.ply", 10 + i)
    os.mkfifo(good / "fifo.ply")
    (good / "zero.ply").symlink_to("/dev/zero")
    (good / "dir.ply").mkdir()
    (bad / "dangling.ply").symlink_to(tmp_path / "nowhere.ply")
    (bad / "loop.ply").symlink_to(bad / "loop.ply")
    (bad / "broken.ply").write_bytes(b"ply\nformat ascii 1.0\nend_header\n")
    start = time.perf_counter()
    assert main(["train", "--action", "ladle", "--suitable", str(good), "--unsuitable", str(bad),
                 "-o", str(tmp_path / "m")]) == 2
    assert time.perf_counter() - start < 5
    err = one_line(capsys.readouterr().err)
    assert len(err) == 7 and "6 of 12 clouds cannot be used" in err[-1]
    assert sum("broken.ply: " in line for line in err) == 1
    assert not (tmp_path / "m").exists()


def test_train_refuses_a_cloud_that_is_both_suitable_and_unsuitable(tmp_path, capsys):
    for i in range(3):
        cloud(tmp_path / "good" / f"g{i}.ply", i)
        cloud(tmp_path / "bad" / f"b{i}.ply", 10 + i)
    (tmp_path / "bad" / "copy.ply").write_bytes((tmp_path / "good" / "g1.ply").read_bytes())
    assert main(["train", "--action", "ladle", "--suitable", str(tmp_path / "good"),
                 "--unsuitable", str(tmp_path / "bad"), "-o", str(tmp_path / "m")]) == 2
    err = one_line(capsys.readouterr().err)
    assert len(err) == 2 and "copy.ply" in err[0] and "both suitable and unsuitable" in err[0]


def test_train_validates_arguments_as_a_library_too(tmp_path):
    from toolsub.errors import ToolsubError
    from toolsub.train import train_action

    for i in range(3):
        cloud(tmp_path / "good" / f"g{i}.ply", i)
    with pytest.raises(ToolsubError, match="seed"):
        train_action("ladle", [tmp_path / "good"], [tmp_path / "good" / "g0.ply"],
                     tmp_path / "m", seed=-1)


# --- broken pipes and messages -----------------------------------------------------------------

def test_rank_into_a_closed_pipe_ends_quietly(tmp_path, models):
    for i in range(30):
        cloud(tmp_path / f"c{i}.ply", i)
    command = f"{sys.executable} -m toolsub.cli " + " ".join(rank(models, tmp_path)) + " | head -1"
    out = subprocess.run(["bash", "-o", "pipefail", "-c", command], capture_output=True,
                         text=True, timeout=120)
    assert "Traceback" not in out.stderr and "BrokenPipe" not in out.stderr
    assert out.stdout.startswith("action: stir")


def test_a_reader_error_names_the_file_once(tmp_path, capsys, models):
    cloud(tmp_path / "c" / "good.ply")
    (tmp_path / "c" / "bad0.ply").write_bytes(b"plx\n")
    assert main(rank(models, tmp_path / "c")) == 2
    err = one_line(capsys.readouterr().err)
    bad = next(line for line in err if "bad0.ply" in line)
    assert bad.count("bad0.ply") == 1 and "line 1: " in bad


def test_an_unreadable_folder_says_so(tmp_path, capsys, monkeypatch):
    folder = tmp_path / "locked"
    folder.mkdir()
    real = os.scandir

    def scandir(path="."):
        if Path(path) == folder:
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real(path)

    monkeypatch.setattr(os, "scandir", scandir)
    assert main(["esf", str(folder), "-o", str(tmp_path / "o.csv")]) == 2
    err = one_line(capsys.readouterr().err)
    assert len(err) == 1 and "cannot read the folder" in err[0] and "no .ply" not in err[0]


# --- model sets with consistent checksums but hostile content ---------------------------------

def copy_set(models, folder):
    import shutil

    shutil.copytree(models, folder)
    return folder


def rewrite_manifest(folder, edit):
    import json

    path = folder / "manifest.json"
    path.write_text(edit(path.read_text(), json.loads(path.read_text())))


@pytest.mark.parametrize("hostile", ["deep", "infinity", "huge int", "draws"])
def test_rank_refuses_a_hostile_manifest_in_one_line(tmp_path, capsys, models, hostile):
    import json

    folder = copy_set(models, tmp_path / "set")

    def edit(text, manifest):
        entry = manifest["models"][0]
        if hostile == "deep":
            entry["training_data"] = "@"
            return json.dumps(manifest).replace('"@"', "[" * 100_000 + "]" * 100_000)
        if hostile == "infinity":
            entry["features"]["seed"] = "@"
            return json.dumps(manifest).replace('"@"', "Infinity")
        if hostile == "huge int":
            entry["features"]["seed"] = "@"
            return json.dumps(manifest).replace('"@"', "1" + "0" * 400)
        entry["features"]["draws"] = 1000
        return json.dumps(manifest)

    rewrite_manifest(folder, edit)
    a = cloud(tmp_path / "a.ply")
    start = time.perf_counter()
    assert main(rank(folder, a)) == 2
    assert time.perf_counter() - start < 5
    err = one_line(capsys.readouterr().err)
    assert len(err) == 1 and "manifest.json" in err[0] or "npz" in err[0]


@pytest.mark.parametrize("hostile", ["[" * 100_000 + "]" * 100_000, '{"format": Infinity}',
                                     '{"format": "toolsub.scorer", "kind": "superquadric-knn", '
                                     '"params": {"k": 1' + "0" * 400 + '}}'])
def test_a_hostile_model_metadata_with_a_good_checksum_is_refused(tmp_path, capsys, models,
                                                                   hostile):
    import json

    from toolsub.io.files import sha256_file

    folder = copy_set(models, tmp_path / "set")
    manifest = json.loads((folder / "manifest.json").read_text())
    entry = manifest["models"][0]
    target = folder / entry["file"]
    with np.load(target) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["__meta__"] = np.array(hostile)
    with open(target, "wb") as fh:
        np.savez(fh, **arrays)
    entry["sha256"] = sha256_file(target)
    (folder / "manifest.json").write_text(json.dumps(manifest))
    assert main(rank(folder, cloud(tmp_path / "a.ply"))) == 2
    err = one_line(capsys.readouterr().err)
    assert len(err) == 1 and entry["file"] in err[0]


@pytest.mark.parametrize("special", ["fifo", "/dev/zero", "outside"])
def test_a_manifest_that_is_a_fifo_a_device_or_outside_the_set_is_refused(tmp_path, capsys,
                                                                          models, special):
    folder = copy_set(models, tmp_path / "set")
    manifest = folder / "manifest.json"
    if special == "fifo":
        manifest.unlink()
        os.mkfifo(manifest)
    elif special == "/dev/zero":
        manifest.unlink()
        manifest.symlink_to("/dev/zero")
    else:
        manifest.rename(tmp_path / "elsewhere.json")
        manifest.symlink_to(tmp_path / "elsewhere.json")
    a = cloud(tmp_path / "a.ply")
    start = time.perf_counter()
    assert main(rank(folder, a)) == 2
    err = one_line(capsys.readouterr().err)
    assert len(err) == 1 and "manifest.json" in err[0]
    # train -o into such a set stops before any work, and so does toolsub data's check
    for i in range(3):
        cloud(tmp_path / "good" / f"g{i}.ply", i)
    assert main(["train", "--action", "ladle", "--suitable", str(tmp_path / "good"),
                 "--unsuitable", str(a), "-o", str(folder)]) == 2
    one_line(capsys.readouterr().err)
    from toolsub import published

    assert published._up_to_date(folder) is False
    assert time.perf_counter() - start < 5


def test_a_model_file_linked_from_outside_the_set_is_refused(tmp_path, capsys, models):
    import json

    folder = copy_set(models, tmp_path / "set")
    entry = json.loads((folder / "manifest.json").read_text())["models"][0]
    (folder / entry["file"]).rename(tmp_path / "outside.npz")
    (folder / entry["file"]).symlink_to(tmp_path / "outside.npz")
    assert main(rank(folder, cloud(tmp_path / "a.ply"))) == 2
    err = one_line(capsys.readouterr().err)
    assert len(err) == 1 and "outside the model set's folder" in err[0]
