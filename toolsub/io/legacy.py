"""Read the authors' released model files without trusting them.

The release (2019) holds, per action and modality:

* Keras 2.2.4 ``save_weights`` HDF5 files of a dual network: a base model of three Dense layers
  applied to both inputs, a weightless distance layer, and a ``Final_Layer`` Dense(1);
* Python-2 pickles (joblib, scikit-learn ~0.19) of a fitted ``StandardScaler``;
* ``.npy`` arrays of the embeddings of the positive training examples (the anchor is their mean).

>>> weights = read_legacy_dual_weights("data/models/shape/Model/model_weights_shape_cut.h5")
>>> scaler = read_legacy_scaler("data/models/shape/Scalar_wts/scaler_cut.save")
>>> anchors = read_anchor_embeddings("data/models/shape/Embeddings/embeddings_shape_cut.npy")

The pickles are read by :class:`RestrictedUnpickler`, which can build nothing but numpy arrays,
numpy dtypes and plain values: any other global in the stream is refused. HDF5 files are read
with h5py as plain arrays, so no Keras or TensorFlow is needed.
"""

from __future__ import annotations

import io
import os
import pickle
import struct
from dataclasses import dataclass

import numpy as np

from toolsub.errors import DataFormatError


@dataclass(frozen=True)
class LegacyScaler:
    """What a released ``StandardScaler`` pickle holds (``mean_``, ``scale_``, ``var_``,
    ``n_samples_seen_``); scorers use it as a :class:`toolsub.models.scaler.Standardiser`."""

    mean: np.ndarray    # (d,) float64
    scale: np.ndarray   # (d,) float64; 1 where the feature had zero variance
    var: np.ndarray | None = None
    n_samples_seen: int | None = None


@dataclass(frozen=True)
class DenseWeights:
    kernel: np.ndarray  # (inputs, units) float32
    bias: np.ndarray    # (units,) float32


@dataclass(frozen=True)
class LegacyDualWeights:
    """The arrays of a released dual network: the shared base layers and the sigmoid head."""

    base: tuple[DenseWeights, ...]
    head: DenseWeights


# --- scaler pickles ----------------------------------------------------------------------------

class _ScalerState:
    """Stands in for ``StandardScaler``: it only records the state the pickle sets."""

    state = None  # a pickle that never sets it leaves a scaler without state: refused below

    def __setstate__(self, state):
        if not isinstance(state, dict):
            raise pickle.UnpicklingError("scaler state is not a dict")
        self.state = state


class _JoblibArray:
    """Stands in for joblib's ``NumpyArrayWrapper``: the array's raw bytes follow in the stream."""

    state = None

    def __setstate__(self, state):
        self.state = state


#: No array in a legacy pickle may announce more than this (the scalers hold a few KB).
MAX_ARRAY_BYTES = 1 << 28


def _checked_nbytes(shape, dtype) -> int:
    """Bytes an array of ``shape`` would take, refused beyond MAX_ARRAY_BYTES before any
    allocation."""
    try:
        dims = [int(d) for d in (shape if isinstance(shape, (tuple, list)) else (shape,))]
    except (TypeError, ValueError):
        raise pickle.UnpicklingError("malformed array shape") from None
    if any(d < 0 for d in dims):
        raise pickle.UnpicklingError("negative array dimension")
    nbytes = dtype.itemsize
    for d in dims:
        nbytes *= d
        if nbytes > MAX_ARRAY_BYTES:
            raise pickle.UnpicklingError(f"an array of more than {MAX_ARRAY_BYTES} bytes is "
                                         f"refused")
    return nbytes


def _safe_reconstruct(subtype, shape, dtype_code):
    # numpy.core.multiarray._reconstruct, limited to plain ndarrays of non-object dtype.
    if subtype is not np.ndarray:
        raise pickle.UnpicklingError("only plain numpy arrays may be unpickled")
    dtype = _safe_dtype(dtype_code)
    _checked_nbytes(shape, dtype)
    return np.ndarray.__new__(np.ndarray, shape, dtype)


def _safe_dtype(code, align=False, copy=True):
    if isinstance(code, np.dtype):
        dtype = code
    else:
        # Plain type codes only ('f8', '<i4'): no field lists, no sub-arrays, flags as bools.
        if not isinstance(code, (str, bytes)) or not isinstance(align, (bool, int)) or \
                not isinstance(copy, (bool, int)):
            raise pickle.UnpicklingError("malformed dtype")
        dtype = np.dtype(code.decode("latin1") if isinstance(code, bytes) else code,
                         bool(align), bool(copy))
    if dtype.hasobject:
        raise pickle.UnpicklingError("object arrays are refused")
    return dtype


def _dtype_with_state(dtype: np.dtype, state) -> np.dtype:
    """``dtype`` with the byte order a pickled dtype state names; any other field of the state
    must be what a plain (unstructured) dtype has."""
    if not isinstance(state, tuple) or len(state) < 6 or state[1] not in ("<", ">", "|", "="):
        raise pickle.UnpicklingError("malformed dtype state")
    subarray, names, fields = (state[2], state[3], state[4]) if len(state) >= 8 else \
        (state[2], None, None)
    if subarray is not None or names is not None or fields is not None or dtype.names:
        raise pickle.UnpicklingError("structured or sub-array dtypes are refused")
    if state[1] in ("<", ">") and dtype.itemsize > 1:
        return dtype.newbyteorder(state[1])
    return dtype


def _safe_scalar(dtype, data=None):
    dtype = _safe_dtype(dtype)
    if isinstance(data, str):  # a Python-2 str, decoded as latin-1 by the unpickler
        data = data.encode("latin1")
    if not isinstance(data, (bytes, bytearray)):
        raise pickle.UnpicklingError("numpy scalar without raw bytes")
    return np.frombuffer(bytes(data), dtype=dtype, count=1)[0]


def _safe_latin1_encode(text, encoding="latin1"):
    # How protocol-2 pickles written by Python 3 spell a bytes object: _codecs.encode(str, latin1).
    if not isinstance(text, str) or encoding not in ("latin1", "latin-1"):
        raise pickle.UnpicklingError("only latin-1 text may be encoded")
    return text.encode("latin1")


# The pure-Python unpickler, because its opcodes can be hooked (the C one's cannot).
class RestrictedUnpickler(pickle._Unpickler):
    """An unpickler for the released scaler files that builds only what it knows is harmless.

    Allowed globals: the ``StandardScaler`` class (replaced by a state holder), joblib's array
    wrapper (its bytes are read here, as raw numbers), ``numpy.dtype``, ``numpy.ndarray`` and
    numpy's array/scalar reconstructors limited to non-object dtypes, and the latin-1 encoder
    through which Python 3 pickles spell bytes. Everything else raises
    :class:`pickle.UnpicklingError`.
    """

    _ALLOWED = {
        ("sklearn.preprocessing.data", "StandardScaler"): _ScalerState,
        ("sklearn.preprocessing._data", "StandardScaler"): _ScalerState,
        ("sklearn.externals.joblib.numpy_pickle", "NumpyArrayWrapper"): _JoblibArray,
        ("joblib.numpy_pickle", "NumpyArrayWrapper"): _JoblibArray,
        ("numpy", "dtype"): _safe_dtype,
        ("numpy", "ndarray"): np.ndarray,
        ("numpy.core.multiarray", "_reconstruct"): _safe_reconstruct,
        ("numpy._core.multiarray", "_reconstruct"): _safe_reconstruct,
        ("numpy.core.multiarray", "scalar"): _safe_scalar,
        ("numpy._core.multiarray", "scalar"): _safe_scalar,
        ("_codecs", "encode"): _safe_latin1_encode,
    }

    def __init__(self, file, *, max_array_bytes: int = 1 << 28):
        super().__init__(file, encoding="latin1")
        self._max_array_bytes = max_array_bytes

    def find_class(self, module, name):
        try:
            return self._ALLOWED[(module, name)]
        except KeyError:
            raise pickle.UnpicklingError(f"refused to load global {module}.{name}") from None

    def load_build(self):
        target, state = self.stack[-2], self.stack[-1]
        # BUILD may only set the state of what the allowed globals make; anything else (a
        # list, a string) would have arbitrary attributes poked into it.
        if not isinstance(target, (np.ndarray, np.dtype, _ScalerState, _JoblibArray)):
            raise pickle.UnpicklingError(f"refused to set the state of a "
                                         f"{type(target).__name__}")
        if isinstance(target, np.dtype):
            # numpy's own dtype.__setstate__ trusts its input (a hostile state can crash the
            # interpreter): read the byte order from the state and set nothing else.
            self.stack.pop()
            self.stack[-1] = _dtype_with_state(target, state)
            return
        if isinstance(target, np.ndarray):
            self._check_array_state(state)
        super().load_build()
        obj = self.stack[-1]
        if isinstance(obj, _JoblibArray):
            # joblib writes the array's bytes right after the BUILD opcode of its wrapper.
            self.stack[-1] = self._read_wrapped_array(obj.state)

    @staticmethod
    def _check_array_state(state) -> None:
        # ndarray.__setstate__((version, shape, dtype, fortran, data)): the data must be
        # exactly what the shape announces, checked before numpy allocates anything.
        if not isinstance(state, tuple) or len(state) not in (4, 5):
            raise pickle.UnpicklingError("malformed array state")
        shape, dtype, fortran, data = state[-4], state[-3], state[-2], state[-1]
        if not isinstance(shape, tuple) or not isinstance(fortran, bool) or \
                (len(state) == 5 and not isinstance(state[0], int)):
            raise pickle.UnpicklingError("malformed array state")
        if not isinstance(dtype, np.dtype) or dtype.hasobject:
            raise pickle.UnpicklingError("array state without a plain dtype")
        nbytes = _checked_nbytes(shape, dtype)
        if isinstance(data, str):
            data = data.encode("latin1")
        if not isinstance(data, (bytes, bytearray)) or len(data) != nbytes:
            raise pickle.UnpicklingError("array data do not match the announced shape")

    def _read_wrapped_array(self, state) -> np.ndarray:
        if not isinstance(state, dict) or "dtype" not in state or "shape" not in state:
            raise pickle.UnpicklingError("malformed joblib array wrapper")
        dtype = _safe_dtype(state["dtype"])
        shape = tuple(int(s) for s in state["shape"])
        if any(s < 0 for s in shape):
            raise pickle.UnpicklingError("negative array dimension")
        nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        if nbytes > self._max_array_bytes:
            raise pickle.UnpicklingError(f"array of {nbytes} bytes exceeds the limit")
        raw = self.read(nbytes)
        if len(raw) != nbytes:
            raise pickle.UnpicklingError("truncated array data")
        order = "F" if state.get("order") == "F" else "C"
        return np.frombuffer(raw, dtype=dtype).reshape(shape, order=order).copy()

    dispatch = dict(pickle._Unpickler.dispatch)
    dispatch[pickle.BUILD[0]] = load_build


_UNPICKLE_ERRORS = (pickle.UnpicklingError, EOFError, ValueError, TypeError, KeyError, IndexError,
                    AttributeError, UnicodeDecodeError, struct.error, MemoryError,
                    OverflowError, RecursionError, SystemError)


def _unpickle(path: str, what: str):
    raw = _read_bytes(path)
    try:
        return RestrictedUnpickler(io.BytesIO(raw)).load()
    except _UNPICKLE_ERRORS as exc:
        raise DataFormatError(path, f"not a readable {what} ({exc})") from None


def read_legacy_pickle(path: str | os.PathLike):
    """Read a Python-2 era pickle that should hold only plain values and numpy arrays (lists,
    tuples, dicts, strings, numbers), through :class:`RestrictedUnpickler`."""
    path = os.fspath(path)
    obj = _unpickle(path, "pickle of plain data")
    if isinstance(obj, (_ScalerState, _JoblibArray)):
        raise DataFormatError(path, "holds a scikit-learn object, not plain data")
    return obj


def read_legacy_scaler(path: str | os.PathLike) -> LegacyScaler:
    """Read a released ``StandardScaler`` pickle (Python 2, joblib) into a :class:`LegacyScaler`."""
    path = os.fspath(path)
    obj = _unpickle(path, "scaler pickle")
    if not isinstance(obj, _ScalerState):
        raise DataFormatError(path, f"the pickle holds a {type(obj).__name__}, not a "
                                    f"StandardScaler")
    state = obj.state
    if not isinstance(state, dict):
        raise DataFormatError(path, "the StandardScaler in the pickle has no state")
    try:
        mean = np.asarray(state["mean_"], dtype=np.float64)
        scale = np.asarray(state["scale_"], dtype=np.float64)
    except KeyError as exc:
        raise DataFormatError(path, f"the scaler has no {exc.args[0]!r}") from None
    except (TypeError, ValueError):
        raise DataFormatError(path, "the scaler's mean_ or scale_ is not an array of "
                                    "numbers") from None
    if mean.ndim != 1 or mean.shape != scale.shape:
        raise DataFormatError(path, f"mean_ {mean.shape} and scale_ {scale.shape} disagree")
    if not (np.isfinite(mean).all() and np.isfinite(scale).all() and (scale > 0).all()):
        raise DataFormatError(path, "mean_/scale_ hold non-finite or non-positive values")
    try:
        var = state.get("var_")
        var = np.asarray(var, dtype=np.float64) if var is not None else None
        seen = state.get("n_samples_seen_")
        seen = int(seen) if seen is not None and np.ndim(seen) == 0 else None
    except (TypeError, ValueError, OverflowError):
        var, seen = None, None  # informative only: scoring uses mean_ and scale_
    return LegacyScaler(mean=mean, scale=scale, var=var, n_samples_seen=seen)


# --- Keras-2 weight files ----------------------------------------------------------------------

def read_legacy_dual_weights(path: str | os.PathLike) -> LegacyDualWeights:
    """Read a Keras-2 ``save_weights`` HDF5 file of a dual network into plain arrays.

    Keras 2 stores, in ``layer_names`` order, one group per layer with its ``weight_names``;
    the base model is the one layer with several Dense layers inside (its group names, such as
    ``model_7/Features1_3``, vary from file to file, so the order is what is trusted).
    """
    import h5py  # imported here: reading CSV or PLY files should not pay for it

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise DataFormatError(path, "no such file")
    try:
        with h5py.File(path, "r") as h5:
            layers = [_layer_arrays(h5, name) for name in _names(h5.attrs, "layer_names", path)]
    except DataFormatError:
        raise
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise DataFormatError(path, f"not a readable Keras weights file ({exc})") from None
    with_weights = [(name, arrays) for name, arrays in layers if arrays]
    if len(with_weights) != 2:
        raise DataFormatError(path, f"expected a base model and a head with weights, found "
                                    f"{[n for n, _ in with_weights]}")
    (base_name, base_arrays), (head_name, head_arrays) = with_weights
    if len(base_arrays) % 2 or len(head_arrays) != 2:
        raise DataFormatError(path, f"layer {base_name!r} or {head_name!r} is not kernel/bias "
                                    f"pairs")
    base = tuple(DenseWeights(base_arrays[i], base_arrays[i + 1])
                 for i in range(0, len(base_arrays), 2))
    head = DenseWeights(*head_arrays)
    width = base[0].kernel.shape[0]
    for i, layer in enumerate(base + (head,)):
        if layer.kernel.ndim != 2 or layer.kernel.shape[0] != width or \
                layer.bias.shape != (layer.kernel.shape[1],):
            raise DataFormatError(path, f"dense layer {i} has mismatched shapes "
                                        f"{layer.kernel.shape} / {layer.bias.shape}")
        width = layer.kernel.shape[1]
    if head.kernel.shape[1] != 1:
        raise DataFormatError(path, f"the head has {head.kernel.shape[1]} outputs, expected 1")
    for layer in base + (head,):
        if not (np.isfinite(layer.kernel).all() and np.isfinite(layer.bias).all()):
            raise DataFormatError(path, "the weights hold NaN or infinite values")
    return LegacyDualWeights(base=base, head=head)


def _names(attrs, key: str, path: str) -> list[str]:
    if key not in attrs:
        raise DataFormatError(path, f"no {key!r} attribute: not a Keras save_weights file")
    return [n.decode("utf8") if isinstance(n, bytes) else str(n) for n in attrs[key]]


def _layer_arrays(h5, name: str) -> tuple[str, list[np.ndarray]]:
    group = h5[name]
    weight_names = _names(group.attrs, "weight_names", h5.filename)
    return name, [np.asarray(group[w], dtype=np.float32) for w in weight_names]


# --- anchor embeddings -------------------------------------------------------------------------

def read_anchor_embeddings(path: str | os.PathLike) -> np.ndarray:
    """Read a released ``(n, d)`` float32 ``.npy`` of embeddings (never with pickle allowed)."""
    path = os.fspath(path)
    try:
        array = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise DataFormatError(path, "no such file") from None
    except (OSError, ValueError, EOFError) as exc:
        raise DataFormatError(path, f"not a readable .npy array ({exc})") from None
    if array.ndim != 2 or array.shape[0] == 0:
        raise DataFormatError(path, f"expected a non-empty (n, d) array, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise DataFormatError(path, "the embeddings hold NaN or infinite values")
    return array.astype(np.float32, copy=False)


def _read_bytes(path: str) -> bytes:
    try:
        with open(path, "rb") as fh:
            return fh.read()
    except OSError as exc:
        raise DataFormatError(path, f"cannot read the file ({exc.strerror or exc})") from None
