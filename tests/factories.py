"""Small files made by the tests themselves: PLY clouds, SCiO exports, ESF tables, model files."""

from __future__ import annotations

import pickle
import sys
import types
from contextlib import contextmanager
from pathlib import Path

import numpy as np

PLY_CODES = {"f4": "float", "f8": "double", "u1": "uchar", "i4": "int", "u4": "uint"}


def write_ply(path: Path, points: np.ndarray, *, fmt: str = "binary_little_endian",
              extra: dict[str, np.ndarray] | None = None, camera: bool = False,
              faces: list[list[int]] | None = None, announce: int | None = None,
              truncate: int = 0, dtype: str = "f4") -> Path:
    """Write a PLY cloud with optional extra vertex properties, a PCL camera element after the
    vertices, a face element, a lying vertex count (``announce``) or a truncated body."""
    points = np.asarray(points)
    extra = extra or {}
    n = len(points) if announce is None else announce
    order = {"binary_little_endian": "<", "binary_big_endian": ">", "ascii": None}[fmt]
    lines = ["ply", f"format {fmt} 1.0", "comment made by the tests", f"element vertex {n}"]
    fields = [("x", dtype), ("y", dtype), ("z", dtype)] + \
        [(k, v.dtype.str[1:]) for k, v in extra.items()]
    lines += [f"property {PLY_CODES[code]} {name}" for name, code in fields]
    if camera:
        lines += ["element camera 1"] + [f"property float c{i}" for i in range(3)]
    if faces is not None:
        lines += [f"element face {len(faces)}", "property list uchar int vertex_indices"]
    lines.append("end_header")
    head = ("\n".join(lines) + "\n").encode("ascii")
    columns = [points[:, 0], points[:, 1], points[:, 2], *extra.values()]
    if order is None:
        body = "".join(" ".join(repr(float(c[i])) if c.dtype.kind == "f" else str(int(c[i]))
                                for c in columns) + "\n" for i in range(len(points)))
        if camera:
            body += "0 0 0\n"
        if faces is not None:
            body += "".join(f"{len(f)} {' '.join(map(str, f))}\n" for f in faces)
        data = head + body.encode("ascii")
    else:
        table = np.zeros(len(points), dtype=[(name, order + code) for name, code in fields])
        for (name, _), column in zip(fields, columns):
            table[name] = column
        data = head + table.tobytes()
        if camera:
            data += np.zeros(3, dtype=order + "f4").tobytes()
        if faces is not None:
            for face in faces:
                data += np.array([len(face)], dtype="u1").tobytes()
                data += np.array(face, dtype=order + "i4").tobytes()
    if truncate:
        data = data[:-truncate]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


def scio_text(objects, materials, spectra, *, actions=None, object_column="Object",
              wavelengths_start=740, declared_bands=None) -> str:
    """A SCiO export in the vendor's layout: 10 metadata rows, header, type row, readings."""
    spectra = np.asarray(spectra, dtype=float)
    bands = spectra.shape[1]
    meta = [("name", " made"), ("user", " tests"), ("description", " a test export"),
            ("num_records", f" {len(objects)}"), ("num_samples", f" {len(objects)}"),
            ("num_auto_attributes", " 8"), ("num_custom_attributes", " 2"),
            ("num_wavelengths", f" {declared_bands or bands}"),
            ("wavelengths_start", f" {wavelengths_start}"), ("wavelengths_resolution", " 1")]
    lead = ["id", "sample_id", "sampling_time", object_column, "Material"]
    if actions is not None:
        lead.append("Action")
    lead += ["device_id", "comment", "temperature", "location", "outlier"]
    header = lead + [f"{kind}_{i} + {wavelengths_start}" for kind in ("spectrum", "wr_raw",
                                                                     "sample_raw")
                     for i in range(bands)]
    types_row = ["int", "unicode", "datetime", "unicode", "unicode"] + \
        (["unicode"] if actions is not None else []) + \
        ["unicode", "NoneType", "float", "GPS", "str"] + ["float"] * (3 * bands)
    rows = [f"{k},{v}" for k, v in meta] + [",".join(header), ",".join(types_row)]
    for i, (name, material) in enumerate(zip(objects, materials)):
        cells = [str(i + 1), "uuid", "1/1/19", name, material]
        if actions is not None:
            cells.append(f'"{actions[i]}"' if "," in actions[i] else actions[i])
        cells += ["DEV", "None", "0", "lat 0 lon 0", "no"]
        cells += [repr(float(v * k)) for k in (1, 2, 3) for v in spectra[i]]
        rows.append(",".join(cells))
    return "\n".join(rows) + "\n"


def esf_text(objects, features, labels=None) -> str:
    features = np.asarray(features)
    header = ["Object"] + (["Label"] if labels is not None else []) + \
        [f"Feature{i}" for i in range(1, features.shape[1] + 1)]
    rows = [",".join(header)]
    for i, name in enumerate(objects):
        rows.append(",".join([name] + ([str(labels[i])] if labels is not None else []) +
                             [repr(float(v)) for v in features[i]]))
    return "\n".join(rows) + "\n"


# --- the released scaler pickle layout (Python 2, joblib, scikit-learn 0.19) -------------------

@contextmanager
def _fake_modules(names: dict[str, dict[str, type]]):
    """Make classes importable under the released files' module names while pickling."""
    saved = {m: sys.modules.get(m) for m in names}
    try:
        for module, members in names.items():
            fake = types.ModuleType(module)
            for name, cls in members.items():
                cls.__module__, cls.__qualname__, cls.__name__ = module, name, name
                setattr(fake, name, cls)
            sys.modules[module] = fake
        yield
    finally:
        for module, old in saved.items():
            if old is None:
                sys.modules.pop(module, None)
            else:
                sys.modules[module] = old


class StandardScaler:
    pass


class NumpyArrayWrapper:
    def __init__(self, array):
        self.dtype, self.shape, self.order = array.dtype, array.shape, "C"
        self.subclass, self.allow_mmap = np.ndarray, True
        self.array = array

    def __reduce_ex__(self, protocol):
        state = {k: getattr(self, k) for k in ("dtype", "shape", "order", "subclass",
                                                "allow_mmap")}
        return (type(self), (), state)


class _JoblibPickler(pickle._Pickler):
    """Writes each wrapped array's raw bytes right after the wrapper, as joblib does."""

    def save(self, obj, save_persistent_id=True):
        if isinstance(obj, np.ndarray):
            obj = NumpyArrayWrapper(obj)
        super().save(obj, save_persistent_id)
        if isinstance(obj, NumpyArrayWrapper):
            self.write(obj.array.tobytes("C"))


def joblib_scaler_bytes(state: dict) -> bytes:
    """Bytes in the layout of the released ``scaler_*.save`` files."""
    import io

    scaler = StandardScaler()
    scaler.__dict__.update(state)
    with _fake_modules({"sklearn.preprocessing.data": {"StandardScaler": StandardScaler},
                        "sklearn.externals.joblib.numpy_pickle":
                            {"NumpyArrayWrapper": NumpyArrayWrapper}}):
        buffer = io.BytesIO()
        _JoblibPickler(buffer, protocol=2).dump(scaler)
    return buffer.getvalue()


def write_keras2_weights(path: Path, layers: list[tuple[np.ndarray, np.ndarray]],
                         head: tuple[np.ndarray, np.ndarray]) -> Path:
    """An HDF5 file in Keras 2.2.4's ``save_weights`` layout of a dual network."""
    import h5py

    with h5py.File(path, "w") as h5:
        h5.attrs["keras_version"] = b"2.2.4"
        h5.attrs["layer_names"] = [b"input_1", b"input_2", b"model_3", b"L1_Distance",
                                   b"Final_Layer"]
        for name in ("input_1", "input_2", "L1_Distance"):
            h5.create_group(name).attrs["weight_names"] = np.array([], dtype="S1")
        base = h5.create_group("model_3")
        names = []
        for i, (kernel, bias) in enumerate(layers, start=1):
            group = base.create_group(f"Features{i}_7")
            group["kernel:0"], group["bias:0"] = kernel, bias
            names += [f"Features{i}_7/kernel:0".encode(), f"Features{i}_7/bias:0".encode()]
        base.attrs["weight_names"] = names
        final = h5.create_group("Final_Layer")
        sub = final.create_group("Final_Layer_2")
        sub["kernel:0"], sub["bias:0"] = head
        final.attrs["weight_names"] = [b"Final_Layer_2/kernel:0", b"Final_Layer_2/bias:0"]
    return path


# --- a made-up data set in data/'s layout ------------------------------------------------------

def write_shape_dataset(root: Path, rng: np.random.Generator, per_class: int = 8,
                        tests: int = 6) -> Path:
    """The shape part of data/'s layout, made up: for every action, long thin boxes suit it and
    cubes do not; clouds under point_clouds/<ACTION>/, ESF tables under shape_data/<action>/
    (computed from the clouds), and shape_synthetic_test.csv listing the test objects."""
    from toolsub.actions import ACTIONS
    from toolsub.features.esf import esf

    def cloud(long: bool) -> np.ndarray:
        size = np.array([4.0, 0.5, 0.4]) if long else np.array([1.0, 1.0, 1.0])
        size = size * rng.uniform(0.8, 1.2, 3)
        return (rng.uniform(-0.5, 0.5, (400, 3)) * size).astype(np.float32)

    test_rows = []
    for action in ACTIONS:
        folder = root / "point_clouds" / action.upper()
        folder.mkdir(parents=True, exist_ok=True)
        names, labels, rows = [], [], []
        for i in range(2 * per_class + tests):
            label = int(i % 2 == 0)
            name = f"{action}_{'t' if i >= 2 * per_class else ''}{i}.ply"
            points = cloud(bool(label))
            write_ply(folder / name, points, fmt="ascii")
            names.append(name)
            labels.append(label)
            rows.append(esf(points, seed=0))
        train, test = slice(0, 2 * per_class), slice(2 * per_class, None)
        tables = root / "shape_data" / action
        tables.mkdir(parents=True, exist_ok=True)
        (tables / f"esf_{action}_train.csv").write_text(
            esf_text(names[train], np.array(rows[train]), labels[train]))
        test_rows.append((names[test], np.array(rows[test]), labels[test]))
    # Every action is tested on the same objects (as in the paper): all the test clouds.
    objects = [n for names, _, _ in test_rows for n in names]
    features = np.vstack([f for _, f, _ in test_rows])
    long = [label for _, _, labels in test_rows for label in labels]
    for action in ACTIONS:
        (root / "shape_data" / action / f"esf_{action}_test.csv").write_text(
            esf_text(objects, features, long))
    (root / "shape_synthetic_test.csv").write_text(esf_text(objects, features))
    return root


def write_cloud_dataset(root: Path, rng: np.random.Generator, per_class: int = 8,
                        tests: int = 6) -> Path:
    """The made-up data set of :func:`write_shape_dataset` as a researcher with clouds would
    have it: ``point_clouds/<ACTION>/*.ply`` and ``shape_labels.csv`` (name,action,split,label)
    holding the labels of the ESF tables, which are then removed."""
    import shutil

    from toolsub.actions import ACTIONS
    from toolsub.io.esf_csv import read_esf_csv

    write_shape_dataset(root, rng, per_class=per_class, tests=tests)
    lines = ["name,action,split,label"]
    for split in ("train", "test"):
        for action in ACTIONS:
            table = read_esf_csv(root / "shape_data" / action / f"esf_{action}_{split}.csv")
            lines += [f"{n},{action},{split},{y}" for n, y in zip(table.objects, table.labels)]
    (root / "shape_labels.csv").write_text("\n".join(lines) + "\n")
    shutil.rmtree(root / "shape_data")
    (root / "shape_synthetic_test.csv").unlink()
    return root


def write_own_actions_dataset(root: Path, rng: np.random.Generator, per_class: int = 4,
                              tests: int = 2) -> Path:
    """A data set that brings its own actions and materials: ``actions.csv`` with "turn"
    (screwdriver-like: long thin rods, of metal or plastic) and "wipe" (flat slabs, of foam or
    fabric); clouds under ``point_clouds/<ACTION>/`` and ``shape_labels.csv``. The two actions'
    test objects are the same clouds (both are tested on every test object)."""
    shapes = {"turn": (4.0, 0.3, 0.3), "wipe": (2.0, 2.0, 0.2)}
    (root).mkdir(parents=True, exist_ok=True)
    (root / "actions.csv").write_text("# A lab's own actions (the format of action_materials.csv)\n"
                                      "action,metal,plastic,foam,fabric\n"
                                      "turn,1,1,0,0\nwipe,0,0,1,1\n")
    lines, test_names = ["name,action,split,label"], []

    def cloud(folder: str, name: str, size) -> str:
        points = rng.uniform(-0.5, 0.5, (300, 3)) * np.array(size) * rng.uniform(0.9, 1.1, 3)
        write_ply(root / "point_clouds" / folder / name, points.astype(np.float32), fmt="ascii")
        return name

    for action, size in shapes.items():
        other = shapes["wipe" if action == "turn" else "turn"]
        for i in range(per_class):
            lines.append(f"{cloud(action.upper(), f'{action}_{i}.ply', size)},{action},train,1")
            lines.append(f"{cloud(action.upper(), f'{action}_not_{i}.ply', other)},{action},"
                         f"train,0")
        for i in range(tests):
            test_names.append((cloud("TEST", f"{action}_t{i}.ply", size), action))
    for action in shapes:
        lines += [f"{name},{action},test,{int(kind == action)}" for name, kind in test_names]
    (root / "shape_labels.csv").write_text("\n".join(lines) + "\n")
    return root


def write_large_ascii_cloud(path: Path, n: int, *, blank_line: bool = False) -> Path:
    """An ASCII PLY of ``n`` random vertices (7 decimals, about 31 bytes a vertex), written fast:
    one block of 100,000 vertices repeated (``np.savetxt`` of the whole would take ~8 s for
    100 MB); ``blank_line`` puts an empty line after the header (off the reader's fast path)."""
    import io

    block_rows = 100_000
    buffer = io.StringIO()
    np.savetxt(buffer, np.random.default_rng(0).normal(size=(block_rows, 3)), fmt="%.7f")
    block = buffer.getvalue()
    with open(path, "w") as fh:
        fh.write(f"ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\n"
                 "property float y\nproperty float z\nend_header\n" + ("\n" if blank_line else ""))
        full, rest = divmod(n, block_rows)
        for _ in range(full):
            fh.write(block)
        if rest:
            fh.write("".join(block.splitlines(keepends=True)[:rest]))
    return path


def peak_memory_kb(code: str) -> tuple[str, int]:
    """Run ``code`` in a new Python process: ``(its stdout, its peak resident memory in KB)``."""
    import subprocess

    # VmHWM is this process's own peak (ru_maxrss would carry the parent's over exec).
    wrapped = code + "\nimport re\nprint('PEAK', re.search(r'VmHWM:\\s+(\\d+)', " \
                     "open('/proc/self/status').read()).group(1))\n"
    out = subprocess.run([sys.executable, "-c", wrapped], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout, int(out.stdout.rsplit("PEAK", 1)[1])
