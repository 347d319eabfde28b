"""How fast the released tool models score candidates, numpy only (``make bench-toolmodel``).

Three measurements on one core: scoring 10 candidates whose ESF and spectrum derivative are
given (the scoring itself), 10 candidates given as clouds of 10,000 points plus spectra (ESF
included), and a new Python process that imports toolsub, loads the model set and scores 10
candidates (what a robot's first call costs). The docs/benchmarks.md block ``tool-model-speed`` is
rewritten with the table.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

import numpy as np

from readme_block import Report
from toolsub import datasets, published
from toolsub.features.spectra import first_derivative
from toolsub.io.ply import read_points
from toolsub.toolmodel import Candidate

POINTS = 10_000
CANDIDATES = 10

COLD = """
import time
start = time.perf_counter()
import numpy as np
from toolsub import datasets, published
from toolsub.toolmodel import Candidate
real = datasets.real_objects()
models = published.model_set()
scores = models["scoop"].score([Candidate(n, esf=e, spectrum=s, wavelengths=real.wavelengths)
                                for n, e, s in zip(real.names[:10], real.esf, real.spectra)])
assert np.isfinite(scores.combined).all()
print(time.perf_counter() - start)
"""


def median_seconds(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def big_clouds() -> list[np.ndarray]:
    """10 experiment-1 test clouds (full size) cut to 10,000 points each."""
    rng = np.random.default_rng(0)
    clouds = []
    for name in sorted(datasets.test_object_names()):
        points = read_points(datasets.cloud_path(name))
        if len(points) >= POINTS:
            clouds.append(points[rng.choice(len(points), POINTS, replace=False)])
        if len(clouds) == CANDIDATES:
            return clouds
    raise SystemExit(f"fewer than {CANDIDATES} test clouds have {POINTS} points")


def main() -> None:
    real = datasets.real_objects()
    start = time.perf_counter()
    models = published.model_set()
    load = time.perf_counter() - start
    model = models["scoop"]
    derivative = first_derivative(real.spectra, real.wavelengths)
    given = [Candidate(n, esf=e, spectrum_derivative=d)
             for n, e, d in zip(real.names[:CANDIDATES], real.esf, derivative)]
    clouds = big_clouds()
    raw = [Candidate(f"cloud {i}", points=c, spectrum=s, wavelengths=real.wavelengths)
           for i, (c, s) in enumerate(zip(clouds, real.spectra))]
    features = median_seconds(lambda: model.score(given), 50)
    with_esf = median_seconds(lambda: model.score(raw, n_jobs=1), 7)
    cold = statistics.median(
        float(subprocess.run([sys.executable, "-c", COLD], capture_output=True, text=True,
                             check=True).stdout) for _ in range(3))

    report = Report("tool-model-speed")
    report.line("Released tool model of scoop, one core, numpy only (TensorFlow is never "
                "imported); medians.")
    report.line()
    report.line("| what | time | target |")
    report.line("|---|---:|---:|")
    report.line(f"| score {CANDIDATES} candidates, ESF and derivative given | "
                f"{1000 * features:.2f} ms | 10 ms |")
    report.line(f"| score {CANDIDATES} clouds of {POINTS:,} points + spectra, ESF included | "
                f"{1000 * with_esf:.0f} ms | 500 ms |")
    report.line("| load the 12 released networks, first call in a process (imports "
                f"included) | "
                f"{1000 * load:.0f} ms | |")
    report.line(f"| new process: import, load, score {CANDIDATES} candidates | "
                f"{cold:.2f} s | |")
    report.write()


if __name__ == "__main__":
    main()
