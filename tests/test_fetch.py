import hashlib
import tarfile

import numpy as np
import pytest

from factories import write_ply
from toolsub import fetch
from toolsub.errors import ToolsubError
from toolsub.fetch import ManifestEntry


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@pytest.fixture
def release(tmp_path, rng):
    """A tiny release laid out like the authors' repository, and its manifest. The training
    cloud is held reduced (40 of 100 points); its full-size original is kept aside."""
    src = tmp_path / "release"
    (src / "data" / "point_clouds" / "CUT").mkdir(parents=True)
    (src / "models" / "shape").mkdir(parents=True)
    (src / "LICENSE").write_text("MIT\n")
    (src / "models" / "shape" / "w.h5").write_bytes(b"weights" * 10)
    original = rng.normal(size=(100, 3)).astype(np.float32)
    write_ply(tmp_path / "original.ply", original)
    cloud = write_ply(src / "data" / "point_clouds" / "CUT" / "cut_1.ply", original[:40])
    manifest = [
        ManifestEntry("LICENSE", sha((src / "LICENSE").read_bytes()), None),
        ManifestEntry("models/shape/w.h5", sha((src / "models/shape/w.h5").read_bytes()), None),
        ManifestEntry("data/point_clouds/CUT/cut_1.ply", sha(cloud.read_bytes()), 100),
    ]
    return src, manifest


def test_first_run_copies_everything_with_local_paths(tmp_path, release):
    src, manifest = release
    report = fetch.fetch(tmp_path / "data", src, manifest=manifest)
    assert report.ok and sorted(report.copied) == ["LICENSE", "models/shape/w.h5",
                                                   "point_clouds/CUT/cut_1.ply"]
    assert (tmp_path / "data" / "point_clouds" / "CUT" / "cut_1.ply").read_bytes() == \
        (src / "data" / "point_clouds" / "CUT" / "cut_1.ply").read_bytes()


def test_second_run_copies_nothing_and_needs_no_source(tmp_path, release):
    src, manifest = release
    fetch.fetch(tmp_path / "data", src, manifest=manifest)
    report = fetch.fetch(tmp_path / "data", tmp_path / "no-such-source", manifest=manifest)
    assert report.ok and not report.copied and not report.repaired and report.source is None


def test_corrupt_byte_is_named_and_repaired(tmp_path, release):
    src, manifest = release
    fetch.fetch(tmp_path / "data", src, manifest=manifest)
    target = tmp_path / "data" / "models" / "shape" / "w.h5"
    data = bytearray(target.read_bytes())
    data[3] ^= 0xFF
    target.write_bytes(bytes(data))
    report = fetch.fetch(tmp_path / "data", src, manifest=manifest)
    assert report.repaired == [("models/shape/w.h5", "checksum mismatch (corrupt or edited)")]
    assert sha(target.read_bytes()) == manifest[1].sha256


def test_missing_or_corrupt_source_files_are_reported_not_written(tmp_path, release):
    src, manifest = release
    (src / "LICENSE").unlink()
    (src / "models" / "shape" / "w.h5").write_bytes(b"tampered")
    report = fetch.fetch(tmp_path / "data", src, manifest=manifest)
    assert not report.ok
    assert dict(report.failed).keys() == {"LICENSE", "models/shape/w.h5"}
    assert "not in the source" in dict(report.failed)["LICENSE"]
    assert "checksum mismatch" in dict(report.failed)["models/shape/w.h5"]
    assert not (tmp_path / "data" / "models" / "shape" / "w.h5").exists()
    assert report.copied == ["point_clouds/CUT/cut_1.ply"]


def test_full_size_original_is_accepted_and_then_guarded(tmp_path, release):
    src, manifest = release
    (src / "data" / "point_clouds" / "CUT" / "cut_1.ply").write_bytes(
        (tmp_path / "original.ply").read_bytes())
    dest = tmp_path / "data"
    assert fetch.fetch(dest, src, manifest=manifest).ok
    assert "point_clouds/CUT/cut_1.ply" in (dest / fetch.ORIGINALS_LEDGER).read_text()
    assert not fetch.fetch(dest, src, manifest=manifest).copied  # valid: nothing to do
    cloud = dest / "point_clouds" / "CUT" / "cut_1.ply"
    data = bytearray(cloud.read_bytes())
    data[-1] ^= 0xFF
    cloud.write_bytes(bytes(data))
    assert fetch.fetch(dest, src, manifest=manifest).repaired[0][0] == "point_clouds/CUT/cut_1.ply"


def test_cloud_with_wrong_point_count_is_not_an_original(tmp_path, release, rng):
    src, manifest = release
    write_ply(src / "data" / "point_clouds" / "CUT" / "cut_1.ply", rng.normal(size=(77, 3)))
    report = fetch.fetch(tmp_path / "data", src, manifest=manifest)
    assert "77 points, the original has 100" in dict(report.failed)["point_clouds/CUT/cut_1.ply"]


def test_interrupted_write_leaves_nothing_behind(tmp_path, release, monkeypatch):
    src, manifest = release

    def crash(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(fetch.os, "replace", crash)
    with pytest.raises(KeyboardInterrupt):
        fetch.fetch(tmp_path / "data", src, manifest=manifest)
    leftovers = [p for p in (tmp_path / "data").rglob("*") if p.is_file()]
    assert leftovers == []


def test_archive_url_source(tmp_path, release):
    src, manifest = release
    archive = tmp_path / "release.tar.gz"
    with tarfile.open(archive, "w:gz") as tar:
        tar.add(src, arcname="Tool-Substitution-1f3d650")
    report = fetch.fetch(tmp_path / "data", archive.as_uri(), manifest=manifest)
    assert report.ok and len(report.copied) == 3


def test_unreachable_url_and_missing_folder_say_what_to_do(tmp_path, release):
    _, manifest = release
    with pytest.raises(ToolsubError, match="TOOLSUB_DATA_SOURCE"):
        fetch.fetch(tmp_path / "data", (tmp_path / "none.tar.gz").as_uri(), manifest=manifest)
    with pytest.raises(ToolsubError, match="not a folder"):
        fetch.fetch(tmp_path / "data", tmp_path / "nowhere", manifest=manifest)


def test_default_source_prefers_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("TOOLSUB_DATA_SOURCE", str(tmp_path))
    assert fetch.default_source() == str(tmp_path)
    monkeypatch.delenv("TOOLSUB_DATA_SOURCE")
    assert fetch.default_source().endswith("toolsub-data") or \
        fetch.default_source() == fetch.UPSTREAM_ARCHIVE


def test_project_manifest_covers_the_release():
    entries = fetch.read_manifest()
    paths = [e.path for e in entries]
    assert len(paths) == len(set(paths)) == 649
    assert sum(e.original_points is not None for e in entries) == 519
    assert all(len(e.sha256) == 64 for e in entries)
    assert {e.local.split("/")[0] for e in entries} >= {"point_clouds", "models", "shape_data"}


def test_a_header_only_original_is_not_accepted(tmp_path, release):
    src, manifest = release
    header = (tmp_path / "original.ply").read_bytes().split(b"end_header\n")[0]
    (src / "data" / "point_clouds" / "CUT" / "cut_1.ply").write_bytes(header + b"end_header\n")
    report = fetch.fetch(tmp_path / "data", src, manifest=manifest)
    assert "truncated" in dict(report.failed)["point_clouds/CUT/cut_1.ply"]


def test_a_folder_where_a_file_belongs_is_reported(tmp_path, release, capsys):
    from toolsub.cli import main

    src, manifest = release
    dest = tmp_path / "data"
    (dest / "LICENSE").mkdir(parents=True)
    report = fetch.fetch(dest, src, manifest=manifest)
    assert "a folder stands where this file belongs" in dict(report.failed)["LICENSE"]
    (tmp_path / "plain-file").write_text("x")
    assert main(["data", "--dest", str(tmp_path / "plain-file"), "--source", str(src)]) == 2
    err = capsys.readouterr().err
    assert "is a file, not a folder" in err and "Traceback" not in err


def test_a_few_restored_files_are_named(tmp_path, release, capsys, monkeypatch):
    from toolsub import cli

    src, manifest = release
    dest = tmp_path / "data"
    monkeypatch.setattr(fetch, "read_manifest", lambda path=None: manifest)
    monkeypatch.setattr("toolsub.published.convert_all", lambda force=False: [])
    assert cli.main(["data", "--dest", str(dest), "--source", str(src)]) == 0
    (dest / "LICENSE").unlink()
    capsys.readouterr()
    assert cli.main(["data", "--dest", str(dest), "--source", str(src)]) == 0
    assert f"fetched {dest / 'LICENSE'} (it was missing)" in capsys.readouterr().out


def test_a_fifo_or_a_device_in_the_source_is_refused_not_read(tmp_path, release):
    import os

    src, manifest = release
    (src / "LICENSE").unlink()
    os.mkfifo(src / "LICENSE")
    (src / "models" / "shape" / "w.h5").unlink()
    (src / "models" / "shape" / "w.h5").symlink_to("/dev/zero")
    report = fetch.fetch(tmp_path / "data", src, manifest=manifest)
    assert sorted(p for p, _ in report.failed) == ["LICENSE", "models/shape/w.h5"]
    assert all("not a regular file" in why for _, why in report.failed)


def test_a_damaged_ledger_is_only_a_cost(tmp_path, release):
    src, manifest = release
    dest = tmp_path / "data"
    assert fetch.fetch(dest, src, manifest=manifest).ok
    (dest / fetch.ORIGINALS_LEDGER).write_bytes(b"\xff\xfe not a ledger \x00" * 100)
    assert fetch.fetch(dest, src, manifest=manifest).ok


@pytest.mark.parametrize("mine", ["shape_labels.csv", "point_clouds/TURN/screwdriver_1.ply"])
def test_a_data_set_of_ones_own_is_never_written_into(tmp_path, release, mine):
    src, manifest = release
    dest = tmp_path / "mine"
    (dest / mine).parent.mkdir(parents=True, exist_ok=True)
    (dest / mine).write_text("my own\n")
    # One of the user's clouds at a path of the release, different from the authors' copy:
    (dest / "point_clouds" / "CUT").mkdir(parents=True, exist_ok=True)
    (dest / "point_clouds" / "CUT" / "cut_1.ply").write_bytes(b"my cut_1")
    before = sorted(p.relative_to(dest).as_posix() for p in dest.rglob("*"))
    with pytest.raises(ToolsubError) as info:
        fetch.fetch(dest, src, manifest=manifest)
    assert "holds a data set of your own" in str(info.value) and mine in str(info.value)
    assert "TOOLSUB_DATA_DIR" in str(info.value)
    assert sorted(p.relative_to(dest).as_posix() for p in dest.rglob("*")) == before
    assert (dest / "point_clouds" / "CUT" / "cut_1.ply").read_bytes() == b"my cut_1"


def test_the_refusal_is_one_line_and_exit_2_from_the_cli(tmp_path, capsys):
    from toolsub.cli import main

    dest = tmp_path / "mine"
    for i in range(7):
        write_ply(dest / "point_clouds" / "WIPE" / f"sponge_{i}.ply",
                  np.random.default_rng(i).normal(size=(20, 3)).astype(np.float32))
    assert main(["data", "--dest", str(dest), "--source", str(tmp_path / "nowhere")]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and "point_clouds/WIPE/sponge_0.ply" in err[0] and "2 more" in err[0]
    assert not (dest / "LICENSE").exists()


def test_a_complete_release_is_left_alone_beside_files_of_ones_own(tmp_path, release):
    src, manifest = release
    fetch.fetch(tmp_path / "data", src, manifest=manifest)
    (tmp_path / "data" / "shape_labels.csv").write_text("name,action,split,label\n")
    # Nothing to write: nothing refused (a valid release with a labels table beside it).
    assert fetch.fetch(tmp_path / "data", src, manifest=manifest).ok
