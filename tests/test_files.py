"""toolsub.io.files: remembered digests follow the file, not the name."""

import os

from toolsub.io.files import file_digest, sha256_file


def test_a_remembered_digest_changes_with_the_content(tmp_path):
    path = tmp_path / "cloud.ply"
    path.write_bytes(b"one")
    first = file_digest(path)
    assert first == sha256_file(path) and file_digest(path) == first
    path.write_bytes(b"two")                # same size, new content
    os.utime(path, ns=(1, os.stat(path).st_mtime_ns))   # even with an old modification time
    assert file_digest(path) == sha256_file(path) != first
    other = tmp_path / "other.ply"
    other.write_bytes(b"one")
    os.replace(other, path)                 # another file under the same name
    assert file_digest(path) == first


def test_staged_files_move_in_whole_the_record_last_and_leave_the_old_ones_on_an_error(tmp_path):
    import errno

    import pytest

    from toolsub.errors import ToolsubError
    from toolsub.io.files import staged_files

    out = tmp_path / "exp1"
    (out / "cells").mkdir(parents=True)
    (out / "cells" / "kept.npz").write_bytes(b"cache")
    (out / "scores.csv").write_text("old")
    (out / "run.json").write_text("old")
    moved = []
    real_replace = os.replace

    def recording(source, target):
        moved.append(os.path.basename(target))
        real_replace(source, target)

    with pytest.raises(RuntimeError):
        with staged_files(out, last=["run.json"]) as tables:
            (tables / "scores.csv").write_text("new")
            raise RuntimeError("the run failed midway")
    assert (out / "scores.csv").read_text() == "old" and (out / "run.json").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exp1"]    # no staging left
    os.replace = recording
    try:
        with staged_files(out, last=["run.json"]) as tables:
            for name in ("run.json", "summary.csv", "scores.csv"):
                (tables / name).write_text("new")
            assert not (out / "summary.csv").exists()      # nothing shows before the end
    finally:
        os.replace = real_replace
    assert moved == ["scores.csv", "summary.csv", "run.json"]
    assert all((out / n).read_text() == "new" for n in ("run.json", "summary.csv", "scores.csv"))
    assert (out / "cells" / "kept.npz").read_bytes() == b"cache"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exp1"]
    # A full disk: one line naming the folder, nothing left behind.
    with pytest.raises(ToolsubError, match="exp1: cannot be written .*nothing was written"):
        with staged_files(out) as tables:
            raise OSError(errno.ENOSPC, "No space left on device")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exp1"]
