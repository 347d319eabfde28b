"""A small made-up data set of two actions and four materials that the paper does not have, to
try the own-data path end to end (``toolsub data example DIR``; docs/own-data.md).

>>> from toolsub.example_dataset import write_example_dataset
>>> write_example_dataset("mine")          # seeded: the same files every time

It holds every file a data set of one's own can bring, in the formats of docs/own-data.md:

- ``actions.csv``: ``turn`` (a screwdriver's job: long rods of metal or plastic) and ``wipe``
  (flat pads of microfibre or sponge);
- ``point_clouds/<KIND>/*.ply`` and ``shape_labels.csv``: rods, pads, balls and blocks, 4 of
  each for training and 2 of each for testing, labelled for both actions;
- ``spectra.csv`` and ``material_labels.csv``: 3 readings each of 5 objects per material (2 of
  them test objects), on a grid of 81 bands (900-1700 nm, another spectrometer than the
  SCiO), split by object;
- ``real_objects.csv`` and ``real_clouds/``: 13 objects seen from above (the upper half of each
  cloud), with readings of their own; some have the right shape and the wrong material (a
  foam stick, a steel plate), so that only shape and material together find the substitute.

The shapes and spectra are drawn from simple generators (boxes, ellipsoids; smooth curves with
absorption bands per material), so the experiments on it take minutes and their numbers say
only that everything runs: they are not a benchmark.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from toolsub.io.files import atomic_folder

MATERIALS = ("metal", "plastic", "microfibre", "sponge")
#: The actions, and the materials that suit each (written as ``actions.csv``).
SUITS = {"turn": ("metal", "plastic"), "wipe": ("microfibre", "sponge")}
#: Each kind of shape: its extents (a box or an ellipsoid) and the action it suits.
KINDS = {"rod": ((6.0, 0.4, 0.4), "box", "turn"), "pad": ((3.0, 2.0, 0.25), "box", "wipe"),
         "ball": ((1.6, 1.6, 1.6), "ellipsoid", None),
         "block": ((1.5, 1.2, 1.0), "box", None)}
WAVELENGTHS = np.arange(900.0, 1701.0, 10.0)
#: Per material: reflectance level, slope, and the centres (nm) of its absorption bands.
SPECTRA = {"metal": (0.62, 0.08, (1000.0,)), "plastic": (0.45, -0.05, (1200.0, 1400.0)),
           "microfibre": (0.55, 0.02, (1150.0, 1500.0)), "sponge": (0.35, 0.10, (1300.0,))}
TRAIN_PER_KIND, TEST_PER_KIND = 4, 2
OBJECTS_PER_MATERIAL, READINGS_PER_OBJECT, TEST_OBJECTS_PER_MATERIAL = 5, 3, 2
POINTS = 500
#: The real objects: name, kind of shape, material.
REAL_OBJECTS = (("steel_driver", "rod", "metal"), ("hex_key", "rod", "metal"),
                ("plastic_driver", "rod", "plastic"), ("nylon_rod", "rod", "plastic"),
                ("cloth_pad", "pad", "microfibre"), ("lens_cloth", "pad", "microfibre"),
                ("kitchen_sponge", "pad", "sponge"), ("bath_sponge", "pad", "sponge"),
                ("foam_stick", "rod", "sponge"), ("steel_plate", "pad", "metal"),
                ("plastic_ball", "ball", "plastic"), ("cloth_ball", "ball", "microfibre"),
                ("metal_cube", "block", "metal"))


def write_example_dataset(root: str | os.PathLike, seed: int = 0) -> Path:
    """Write the example data set into the folder ``root`` (created; it must be empty or
    absent) and return its path. The same ``seed`` writes the same files."""
    root = Path(root)
    if root.exists() and (not root.is_dir() or any(root.iterdir())):
        from toolsub.errors import ToolsubError

        raise ToolsubError(f"{root}: not an empty folder; the example data set is written into "
                           f"a new one")
    rng = np.random.default_rng(seed)
    with atomic_folder(root) as staging:    # all of it, or nothing (a full disk, say)
        (staging / "actions.csv").write_text(
            "# The example data set's actions and materials (the format of "
            "action_materials.csv)\n"
            + "\n".join([",".join(("action",) + MATERIALS)] +
                        [",".join([action] + [str(int(m in suits)) for m in MATERIALS])
                         for action, suits in SUITS.items()]) + "\n")
        _write_shapes(staging, rng)
        spectra = _write_readings(staging, rng)
        _write_real_objects(staging, rng, spectra)
        _write_spectra(staging, spectra)
    return root


def _cloud(rng: np.random.Generator, kind: str, from_above: bool = False) -> np.ndarray:
    """A cloud of a kind of shape: its extents jittered by a quarter, points on its surface
    with sensor noise, turned about the vertical axis; ``from_above``: only the half a camera
    above it sees."""
    size, form, _ = KINDS[kind]
    size = np.array(size) * rng.uniform(0.75, 1.25, 3)
    if form == "ellipsoid":
        direction = rng.normal(size=(POINTS, 3))
        points = direction / np.linalg.norm(direction, axis=1, keepdims=True) * size / 2
    else:
        points = rng.uniform(-0.5, 0.5, (POINTS, 3))
        face = rng.integers(0, 3, POINTS)        # push each point onto one face of the box
        points[np.arange(POINTS), face] = np.sign(points[np.arange(POINTS), face]) * 0.5
        points *= size
    points += rng.normal(0, 0.03, points.shape)
    angle = rng.uniform(0, 2 * np.pi)
    c, s = np.cos(angle), np.sin(angle)
    points = points @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    if from_above:
        points = points[points[:, 2] >= np.median(points[:, 2])]
    return points.astype(np.float32)


def _write_ply(path: Path, points: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    header = ("ply\nformat ascii 1.0\n"
              f"element vertex {len(points)}\nproperty float x\nproperty float y\n"
              "property float z\nend_header\n")
    body = "\n".join(f"{x:.5f} {y:.5f} {z:.5f}" for x, y, z in points)
    path.write_text(header + body + "\n")


def _write_shapes(root: Path, rng: np.random.Generator) -> None:
    lines = ["name,action,split,label"]
    for kind, (_, _, suits) in KINDS.items():
        for i in range(TRAIN_PER_KIND + TEST_PER_KIND):
            name = f"{kind}_{i}.ply"
            _write_ply(root / "point_clouds" / kind.upper() / name, _cloud(rng, kind))
            split = "train" if i < TRAIN_PER_KIND else "test"
            lines += [f"{name},{action},{split},{int(action == suits)}" for action in SUITS]
    (root / "shape_labels.csv").write_text("\n".join(lines) + "\n")


def _spectrum(rng: np.random.Generator, material: str, offset: float) -> np.ndarray:
    level, slope, bands = SPECTRA[material]
    x = (WAVELENGTHS - WAVELENGTHS[0]) / (WAVELENGTHS[-1] - WAVELENGTHS[0])
    curve = level + offset + slope * x
    for centre in bands:
        curve -= 0.08 * np.exp(-0.5 * ((WAVELENGTHS - centre) / 40.0) ** 2)
    return curve + rng.normal(0, 0.006, len(WAVELENGTHS))


def _write_readings(root: Path, rng: np.random.Generator) -> dict[str, np.ndarray]:
    spectra, lines = {}, ["reading,object,material,split"]
    for material in MATERIALS:
        for k in range(OBJECTS_PER_MATERIAL):
            obj = f"{material}_{k}"
            split = "test" if k < TEST_OBJECTS_PER_MATERIAL else "train"
            offset = rng.normal(0, 0.04)     # each object its own brightness
            for r in range(READINGS_PER_OBJECT):
                spectra[f"{obj}_r{r}"] = _spectrum(rng, material, offset)
                lines.append(f"{obj}_r{r},{obj},{material},{split}")
    (root / "material_labels.csv").write_text("\n".join(lines) + "\n")
    return spectra


def _write_real_objects(root: Path, rng: np.random.Generator,
                        spectra: dict[str, np.ndarray]) -> None:
    lines = ["name,cloud,reading,actions,material"]
    for name, kind, material in REAL_OBJECTS:
        _write_ply(root / "real_clouds" / f"{name}.ply", _cloud(rng, kind, from_above=True))
        # Named as the cloud's file stem: `toolsub rank --spectra` matches them by name.
        spectra[name] = _spectrum(rng, material, rng.normal(0, 0.04))
        action = KINDS[kind][2]     # what its shape suits; correct if its material does too
        correct = action if action is not None and material in SUITS[action] else ""
        lines.append(f"{name},real_clouds/{name}.ply,{name},{correct},{material}")
    (root / "real_objects.csv").write_text("\n".join(lines) + "\n")


def _write_spectra(root: Path, spectra: dict[str, np.ndarray]) -> None:
    header = "reading," + ",".join(f"{w:g}" for w in WAVELENGTHS)
    rows = [name + "," + ",".join(f"{v:.5f}" for v in values) for name, values in spectra.items()]
    (root / "spectra.csv").write_text("\n".join([header] + rows) + "\n")
