import numpy as np
import pytest

from toolsub.errors import DataFormatError
from toolsub.io.npz_store import load_npz, save_npz


def test_round_trip(tmp_path, rng):
    arrays = {"w": rng.normal(size=(3, 2)).astype("f4"), "b": np.arange(2)}
    save_npz(tmp_path / "m.npz", arrays, {"action": "cut", "layers": [1, 2]})
    got, meta = load_npz(tmp_path / "m.npz")
    assert meta == {"action": "cut", "layers": [1, 2]}
    for key in arrays:
        np.testing.assert_array_equal(got[key], arrays[key])
    assert [p.name for p in tmp_path.iterdir()] == ["m.npz"]


def test_refuses_object_arrays(tmp_path):
    with pytest.raises(ValueError, match="object dtype"):
        save_npz(tmp_path / "m.npz", {"x": np.array([{}], dtype=object)}, {})
    assert not list(tmp_path.iterdir())


def test_corrupt_and_foreign_files(tmp_path):
    (tmp_path / "junk.npz").write_bytes(b"PK\x03\x04junk")
    with pytest.raises(DataFormatError, match="junk.npz"):
        load_npz(tmp_path / "junk.npz")
    np.savez(tmp_path / "plain.npz", x=np.ones(2))
    with pytest.raises(DataFormatError, match="not written by toolsub"):
        load_npz(tmp_path / "plain.npz")
    with pytest.raises(DataFormatError, match="no such file"):
        load_npz(tmp_path / "absent.npz")
