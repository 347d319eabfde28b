"""ESF speed: toolsub's seeded extractor against stock PCL 1.13, measured in the same run.

    python benchmarks/esf_speed.py            # or: make bench-esf

Per-cloud times use random subsets (1k, 10k, 40k, 100k points) of a 107,648-point test cloud,
single-threaded, median of repeated calls. Throughput runs the whole batch of clouds under
data/point_clouds (reading included) with 1 and 2 threads. Prints a Markdown table.
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

from readme_block import Report
from toolsub import datasets
from toolsub.features.esf import esf, stock_esf
from toolsub.features.extract import extract_files

SIZES = (1_000, 10_000, 40_000, 100_000)
REPEATS = 15


def median_ms(fn, points) -> float:
    fn(points)  # warm up
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        fn(points)
        times.append(time.perf_counter() - start)
    return 1000 * statistics.median(times)


def main() -> None:
    from toolsub.io.ply import read_points

    report = Report("esf-speed")

    source = read_points(datasets.cloud_path("cut_64.ply"))
    rng = np.random.default_rng(0)
    report.line(f"Machine: {os.cpu_count()} cores, one thread per call, median of 15 calls.")
    report.line()
    report.line("| points | toolsub esf (ms) | stock PCL (ms) | speed-up |")
    report.line("|---:|---:|---:|---:|")
    for n in SIZES:
        points = source[rng.choice(len(source), n, replace=False)]
        ours = median_ms(lambda p: esf(p, seed=1), points)
        stock = median_ms(stock_esf, points)
        report.line(f"| {n:,} | {ours:.1f} | {stock:.1f} | {stock / ours:.2f}x |")

    files = datasets.training_cloud_paths()
    report.line()
    report.line(f"| batch: {len(files)} clouds in data/point_clouds | seconds | clouds/s "
                "| vs 1 job |")
    report.line("|---|---:|---:|---:|")
    base = None
    for jobs in (1, 2):
        start = time.perf_counter()
        result = extract_files(files, seed=0, n_jobs=jobs)
        elapsed = time.perf_counter() - start
        assert not result.failed, result.failed
        base = base or elapsed
        label = f"{jobs} job{'s' if jobs > 1 else ''}"
        report.line(f"| {label} | {elapsed:.2f} | {len(files) / elapsed:.0f} | "
              f"{base / elapsed:.2f}x |")
    report.write()


if __name__ == "__main__":
    main()
