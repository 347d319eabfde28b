"""What `make test` costs cold, as CI runs it: both tiers timed on this machine, with an empty
cache and the QUICK run recomputed (``make bench-tests``; it runs the suite, so it takes what
the suite takes, and writes the block ``test-times`` of docs/benchmarks.md).

    .venv/bin/python benchmarks/test_times.py            # PYTEST_JOBS=auto, as make test
    .venv/bin/python benchmarks/test_times.py --jobs 0   # in one process, for comparison

"Cold" here is what a fresh clone has after `make setup` and `make data`: no ESF cache
(``TOOLSUB_CACHE`` points at an empty folder), no QUICK results (``TOOLSUB_FRESH_QUICK=1``)
and no compiled bytecode of the package or the tests (their ``__pycache__`` folders removed).
Setup and `make data` are not counted. A tier that fails is reported as failed, not timed.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from readme_block import Report  # noqa: E402

from toolsub.machine import machine_record, machine_summary  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TIERS = (("fast tier", "not slow"), ("slow tier", "slow"))


def run_tier(marker: str, jobs: str, cache: Path) -> tuple[float, str, int]:
    """``(seconds, pytest's last line, exit code)`` of one tier, run cold."""
    # As `make test` runs it: bytecode may be written (the Makefile says why).
    env = {**os.environ, "TOOLSUB_CACHE": str(cache), "TOOLSUB_FRESH_QUICK": "1",
           "PYTHONDONTWRITEBYTECODE": ""}
    command = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", marker]
    if jobs != "0":
        command += ["-n", jobs]
    start = time.perf_counter()
    out = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    lines = [line for line in out.stdout.splitlines() if line.strip()]
    summary = re.sub(r"=+", "", lines[-1]).strip() if lines else "(no output)"
    return seconds, summary, out.returncode


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", default=os.environ.get("PYTEST_JOBS", "auto"),
                        help="pytest-xdist workers (auto: one per core; 0: one process)")
    args = parser.parse_args(argv)
    rows, total, failed = [], 0.0, False
    for folder in ("toolsub", "tests", "benchmarks"):
        for cache in (ROOT / folder).rglob("__pycache__"):
            shutil.rmtree(cache, ignore_errors=True)
    with tempfile.TemporaryDirectory(prefix="toolsub-bench-tests-") as cache:
        for name, marker in TIERS:
            print(f"running the {name} cold ...", file=sys.stderr, flush=True)
            seconds, summary, code = run_tier(marker, args.jobs, Path(cache))
            failed |= code != 0
            total += seconds
            rows.append(f"| {name} (`-m \"{marker}\"`) | {seconds / 60:.1f} | {summary} |")
    workers = "one process" if args.jobs == "0" else f"`-n {args.jobs}` ({os.cpu_count()} cores)"
    report = Report("test-times")
    report.line(f"`make test` cold (empty ESF cache, QUICK run recomputed; setup and `make data` "
                f"not included), {machine_summary(machine_record())}; {workers}:")
    report.line("")
    report.line("| tier | minutes | pytest's summary |")
    report.line("|---|---:|---|")
    for row in rows:
        report.line(row)
    report.line(f"| both (`make test`) | {total / 60:.1f} | |")
    if failed:
        print("a tier failed: the block is not written", file=sys.stderr)
        return 1
    report.write()
    return 0


if __name__ == "__main__":
    sys.exit(main())
