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
