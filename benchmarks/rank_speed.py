"""How long ``toolsub rank`` takes, as a robot would call it: a new process each time.

    python benchmarks/rank_speed.py            # make bench-rank

Candidates: binary PLY clouds of 10,000 points (experiment-1 test clouds, subsampled) named
after real objects, and a SCiO export with one reading each (rows of the real objects' export).
Measured: 10 candidates with spectra, and 100 candidates, the released models, median of 3
runs of the whole command; the docs/benchmarks.md block ``rank-speed`` is rewritten.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from readme_block import Report
from toolsub import datasets
from toolsub.io.ply import read_points

POINTS = 10_000
TOOLSUB = Path(sys.executable).parent / "toolsub"


def write_ply(path: Path, points: np.ndarray) -> None:
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(points)}\n"
              "property float x\nproperty float y\nproperty float z\nend_header\n")
    path.write_bytes(header.encode() + np.ascontiguousarray(points, "<f4").tobytes())


def make_candidates(folder: Path, count: int, names: list[str]) -> None:
    rng = np.random.default_rng(0)
    sources = [read_points(datasets.cloud_path(n))
               for n in sorted(datasets.test_object_names())]
    sources = [s for s in sources if len(s) >= POINTS]
    folder.mkdir(parents=True)
    for i in range(count):
        cloud = sources[i % len(sources)]
        write_ply(folder / f"{names[i]}.ply", cloud[rng.choice(len(cloud), POINTS, False)])


def spectra_export(path: Path, names: set[str]) -> None:
    """The real objects' export, cut to the readings of ``names`` (10 metadata rows, the
    header and the type row are kept as they are)."""
    source = datasets.data_file("real_world_point_clouds/ICRA_2020_materials_test_ground_truth"
                                ".csv")
    lines = source.read_text(encoding="utf-8").splitlines(keepends=True)
    header = lines[10].split(",")
    column = next(i for i, c in enumerate(header) if c.strip() in ("Object", "Object_name",
                                                                   "Object Name"))
    kept = [line for line in lines[12:] if line.split(",")[column] in names]
    path.write_text("".join(lines[:12] + kept), encoding="utf-8")


def median_command(args: list[str], runs: int = 3) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    real = datasets.real_objects().names
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        make_candidates(tmp / "ten", 10, real)
        spectra_export(tmp / "ten.csv", set(real[:10]))
        make_candidates(tmp / "hundred", 100, [f"object_{i:03d}" for i in range(100)])
        ten = median_command([str(TOOLSUB), "rank", "--action", "scoop", str(tmp / "ten"),
                              "--spectra", str(tmp / "ten.csv")])
        hundred = median_command([str(TOOLSUB), "rank", "--action", "scoop",
                                  str(tmp / "hundred")])
        page = median_command([str(TOOLSUB), "rank", "--action", "scoop", str(tmp / "ten"),
                               "--spectra", str(tmp / "ten.csv"), "--format", "html", "-o",
                               str(tmp / "ten.html")])
    report = Report("rank-speed")
    report.line("`toolsub rank` as a new process (Python start, imports, the released model "
                "set loaded and verified, PLY reading, ESF, scoring), one ESF thread, median "
                "of 3 runs:")
    report.line()
    report.line("| candidates | time | target |")
    report.line("|---|---:|---:|")
    report.line(f"| 10 clouds of {POINTS:,} points + a SCiO export, table | {ten:.2f} s | 2 s |")
    report.line(f"| 10 clouds + SCiO export, HTML report with thumbnails | {page:.2f} s | |")
    report.line(f"| 100 clouds of {POINTS:,} points, table | {hundred:.2f} s | 5 s |")
    report.write()


if __name__ == "__main__":
    main()
