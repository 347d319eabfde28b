import io
import pickle

import numpy as np
import pytest

from factories import joblib_scaler_bytes, write_keras2_weights
from toolsub.errors import DataFormatError
from toolsub.models.scaler import Standardiser
from toolsub.io.legacy import (RestrictedUnpickler, read_anchor_embeddings,
                               read_legacy_dual_weights, read_legacy_scaler)


def scaler_state(rng, d=6):
    var = rng.uniform(0.5, 2, d)
    var[2] = 0.0
    scale = np.sqrt(var)
    scale[2] = 1.0
    return {"with_mean": True, "with_std": True, "copy": True, "mean_": rng.normal(size=d),
            "var_": var, "scale_": scale, "n_samples_seen_": np.int64(42)}


def test_reads_a_joblib_scaler_pickle(tmp_path, rng):
    state = scaler_state(rng)
    path = tmp_path / "scaler.save"
    path.write_bytes(joblib_scaler_bytes(state))
    scaler = read_legacy_scaler(path)
    np.testing.assert_array_equal(scaler.mean, state["mean_"])
    np.testing.assert_array_equal(scaler.scale, state["scale_"])
    assert scaler.n_samples_seen == 42
    x = rng.normal(size=(3, 6))
    np.testing.assert_allclose(Standardiser.from_legacy(scaler).transform(x),
                               (x - state["mean_"]) / state["scale_"])


class Boom:
    def __reduce__(self):
        import os
        return (os.system, ("echo pwned > /dev/null",))


@pytest.mark.parametrize("payload", [
    Boom(),
    {"mean_": np.array([object()], dtype=object)},
    [eval],
])
def test_refuses_anything_but_arrays_and_plain_values(tmp_path, payload):
    path = tmp_path / "evil.save"
    try:
        path.write_bytes(pickle.dumps(payload, protocol=2))
    except (pickle.PicklingError, TypeError):
        pytest.skip("payload cannot be pickled here")
    with pytest.raises(DataFormatError, match=r"evil\.save: not a readable scaler pickle"):
        read_legacy_scaler(path)


def test_refused_global_is_named():
    data = pickle.dumps(Boom(), protocol=2)
    with pytest.raises(pickle.UnpicklingError, match="refused to load global (posix|os).system"):
        RestrictedUnpickler(io.BytesIO(data)).load()


def test_truncated_and_wrong_content(tmp_path, rng):
    good = joblib_scaler_bytes(scaler_state(rng))
    (tmp_path / "t.save").write_bytes(good[: len(good) // 2])
    with pytest.raises(DataFormatError, match="t.save"):
        read_legacy_scaler(tmp_path / "t.save")
    (tmp_path / "dict.save").write_bytes(pickle.dumps({"a": 1}, protocol=2))
    with pytest.raises(DataFormatError, match="holds a dict"):
        read_legacy_scaler(tmp_path / "dict.save")
    with pytest.raises(DataFormatError, match="cannot read"):
        read_legacy_scaler(tmp_path / "absent.save")


def test_scaler_without_scale_is_rejected(tmp_path, rng):
    state = scaler_state(rng)
    del state["scale_"]
    (tmp_path / "s.save").write_bytes(joblib_scaler_bytes(state))
    with pytest.raises(DataFormatError, match="no 'scale_'"):
        read_legacy_scaler(tmp_path / "s.save")


def dual_arrays(rng, sizes=(8, 5, 4, 3)):
    layers = [(rng.normal(size=(a, b)).astype("f4"), rng.normal(size=b).astype("f4"))
              for a, b in zip(sizes, sizes[1:])]
    head = (rng.normal(size=(sizes[-1], 1)).astype("f4"), np.array([0.5], "f4"))
    return layers, head


def test_reads_keras2_weights_in_layer_order(tmp_path, rng):
    layers, head = dual_arrays(rng)
    weights = read_legacy_dual_weights(write_keras2_weights(tmp_path / "w.h5", layers, head))
    assert len(weights.base) == 3
    for got, (kernel, bias) in zip(weights.base, layers):
        np.testing.assert_array_equal(got.kernel, kernel)
        np.testing.assert_array_equal(got.bias, bias)
    np.testing.assert_array_equal(weights.head.kernel, head[0])


def test_weights_with_mismatched_shapes(tmp_path, rng):
    layers, head = dual_arrays(rng)
    layers[1] = (layers[1][0][:3], layers[1][1])
    with pytest.raises(DataFormatError, match="mismatched shapes"):
        read_legacy_dual_weights(write_keras2_weights(tmp_path / "w.h5", layers, head))


def test_not_a_weights_file(tmp_path):
    (tmp_path / "junk.h5").write_bytes(b"not hdf5 at all")
    with pytest.raises(DataFormatError, match="junk.h5: not a readable Keras weights file"):
        read_legacy_dual_weights(tmp_path / "junk.h5")
    with pytest.raises(DataFormatError, match="no such file"):
        read_legacy_dual_weights(tmp_path / "absent.h5")
    import h5py
    with h5py.File(tmp_path / "empty.h5", "w"):
        pass
    with pytest.raises(DataFormatError, match="no 'layer_names'"):
        read_legacy_dual_weights(tmp_path / "empty.h5")


def test_anchor_embeddings(tmp_path, rng):
    np.save(tmp_path / "a.npy", rng.normal(size=(5, 3)).astype("f4"))
    assert read_anchor_embeddings(tmp_path / "a.npy").shape == (5, 3)
    np.save(tmp_path / "obj.npy", np.array([{"x": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(DataFormatError, match="obj.npy: not a readable .npy"):
        read_anchor_embeddings(tmp_path / "obj.npy")
    np.save(tmp_path / "flat.npy", np.ones(4, "f4"))
    with pytest.raises(DataFormatError, match=r"shape \(4,\)"):
        read_anchor_embeddings(tmp_path / "flat.npy")
    (tmp_path / "bad.npy").write_bytes(b"\x93NUMPY garbage")
    with pytest.raises(DataFormatError, match="bad.npy"):
        read_anchor_embeddings(tmp_path / "bad.npy")
