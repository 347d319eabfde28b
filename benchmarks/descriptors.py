"""Shape descriptors (toolsub/features/descriptors.py): time per cloud of each block, their
invariance to scale, position and rotation, and threads against processes for many clouds.

    .venv/bin/python benchmarks/descriptors.py

Clouds: (a) 20 complete training clouds (every 27th of data/point_clouds), (b) the 30 real
single-view scans, (c) 2500-point seeded subsets of the training clouds of (a) that have as
many (the size of a simulated view). Times are single-threaded Python calls of each block on a
checked cloud (Open3D runs its own OpenMP threads inside ``fpfh``), median over the clouds;
``check`` is the validation every row starts with. Invariance: the largest difference between
a cloud's block and that of the cloud scaled by 1000, moved by 5 diagonals, or rotated, over
sets (a) and (b), beside the largest value of the block. Prints Markdown tables and rewrites
their block in docs/benchmarks.md.
"""

from __future__ import annotations

import os
import statistics
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from readme_block import Report
from toolsub import datasets
from toolsub.features.descriptors import BLOCKS, DescriptorStep, check_cloud, esf_block
from toolsub.io.ply import read_points

REPORT = Report("descriptors")

SUBSET = 2500
#: ESF draws of the benchmark's ESF block (the step's default).
DRAWS = 8


def cloud_sets() -> dict[str, list[np.ndarray]]:
    """The three sets of clouds, float64."""
    training = [read_points(p).astype(np.float64)
                for p in datasets.training_cloud_paths()[::27][:20]]
    real = [read_points(p).astype(np.float64) for p in datasets.real_objects().cloud_paths]
    rng = np.random.default_rng(0)
    subsets = [c[np.sort(rng.choice(len(c), SUBSET, replace=False))]
               for c in training if len(c) >= SUBSET]
    return {f"(a) {len(training)} training clouds": training,
            f"(b) {len(real)} real scans": real,
            f"(c) {len(subsets)} {SUBSET}-point subsets": subsets}


def block(part: str):
    """The block ``part`` as ``f(points) -> row`` with the step's defaults."""
    if part == "esf":
        return lambda p: esf_block(p, 0, DRAWS)
    return lambda p: BLOCKS[part].function(p, 0)


def median_ms(fn, clouds) -> float:
    fn(clouds[0])  # warm up (imports Open3D)
    times = []
    for cloud in clouds:
        start = time.perf_counter()
        fn(cloud)
        times.append(time.perf_counter() - start)
    return 1000 * statistics.median(times)


def speed_table(sets: dict[str, list[np.ndarray]]) -> None:
    names = list(sets)
    REPORT.line("| block (width) | " + " | ".join(f"{n}: ms/cloud" for n in names) + " |")
    REPORT.line("|---|" + "---:|" * len(names))
    rows = [("check", lambda p: check_cloud(p))] + \
        [(f"{part} ({BLOCKS[part].width})", block(part)) for part in BLOCKS]
    for label, fn in rows:
        REPORT.line(f"| {label} | " + " | ".join(f"{median_ms(fn, sets[n]):.1f}" for n in names)
              + " |")
    points = {n: int(statistics.median(len(c) for c in sets[n])) for n in names}
    REPORT.line(f"\nMedian points per cloud: {', '.join(f'{n}: {v}' for n, v in points.items())}.")


def invariance_table(clouds: list[np.ndarray]) -> None:
    rotation = Rotation.from_euler("xyz", [0.3, 1.1, -0.7]).as_matrix()
    changes = {"x 1000": lambda p: p * 1000.0,
               "moved": lambda p: p + 5 * np.linalg.norm(np.ptp(p, axis=0)),
               "rotated": lambda p: p @ rotation.T}
    REPORT.line("\n| block | largest value | " + " | ".join(f"max diff, {c}" for c in changes)
          + " |")
    REPORT.line("|---|---:|" + "---:|" * len(changes))
    for part in BLOCKS:
        fn = block(part)
        base = [fn(c) for c in clouds]
        diffs = [max(float(np.abs(fn(change(c)) - b).max()) for c, b in zip(clouds, base))
                 for change in changes.values()]
        top = max(float(np.abs(b).max()) for b in base)
        REPORT.line(f"| {part} | {top:.3g} | " + " | ".join(f"{d:.2g}" for d in diffs) + " |")


def jobs_table(clouds: list[np.ndarray]) -> None:
    """The whole step on many clouds: one thread, two threads (the step's n_jobs), and two
    processes (joblib's loky, start-up included)."""
    from joblib import Parallel, delayed

    step = DescriptorStep()
    step(clouds[:2])  # warm up
    runs = {"1 thread": lambda: step(clouds, n_jobs=1).values,
            "2 threads (n_jobs=2)": lambda: step(clouds, n_jobs=2).values,
            "2 processes (loky)": lambda: np.stack(Parallel(n_jobs=2, backend="loky")(
                delayed(step.row)(c) for c in clouds))}
    REPORT.line(f"\n| all blocks ({step.width()} values), {len(clouds)} clouds | seconds | "
          "vs 1 thread | rows equal |")
    REPORT.line("|---|---:|---:|---|")
    base = reference = None
    for label, run in runs.items():
        start = time.perf_counter()
        rows = run()
        elapsed = time.perf_counter() - start
        base = base or elapsed
        reference = rows if reference is None else reference
        REPORT.line(f"| {label} | {elapsed:.2f} | {base / elapsed:.2f}x | "
              f"{np.array_equal(rows, reference)} |")


def main() -> None:
    REPORT.line(f"Machine: {os.cpu_count()} cores; {Path(__file__).name}.\n")
    sets = cloud_sets()
    speed_table(sets)
    first, second = list(sets.values())[:2]
    invariance_table(first + second)
    jobs_table(first + second)


if __name__ == "__main__":
    main()
    REPORT.write()
