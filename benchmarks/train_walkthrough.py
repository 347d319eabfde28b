"""How long ``toolsub train`` takes on the walkthrough's few examples, as a user would run it.

    python benchmarks/train_walkthrough.py       # make bench-train-walkthrough

The "ladle" of docs/using.md: 5 scooping tools against 12 cutting and poking ones (the
authors' clouds), with and without the 58 labelled readings for the material network, for the
default method (the shipped one) and for ``--method paper``; each run is the whole command in
a new process with an empty cache (nothing cached), once; the last trains another action after
the walkthrough's, on its cache. The estimate's line (its folds and the pool of 100 other
shapes) is part of the time unless ``--no-estimate`` is given; the share of sets of ten drawn from the pool in which a held-out suitable example
comes first (the estimate's pool Hit@1) is shown beside the time. The docs/benchmarks.md block
``train-walkthrough`` is rewritten.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from readme_block import Report
from toolsub import datasets

TOOLSUB = Path(sys.executable).parent / "toolsub"
#: The walkthrough's examples, as docs/using.md copies them.
SUITABLE = [("SCOOP", f"scoop_{i}") for i in (1, 3, 4, 5, 6)]
UNSUITABLE = [("CUT", f"cut_{i}") for i in range(1, 7)] + [("POKE", f"poke_{i}")
                                                          for i in range(1, 7)]
SPECTRA = ["--spectra", "material_synthetic_test.csv", "--materials", "metal,plastic"]
#: (what is run, extra arguments, the run whose cache it starts from or None): the
#: walkthrough's command first.
RUNS = [("default method, with --spectra (the walkthrough)", SPECTRA, None),
        ("default method, shape only", [], None),
        ("default method, shape only, --no-estimate", ["--no-estimate"], None),
        ("--method paper, with --spectra", ["--method", "paper", *SPECTRA], None),
        ("--method paper, shape only", ["--method", "paper"], None),
        ("default method, with --spectra, another action trained after the walkthrough "
         "(its cache: the readings' network and the pool's features read back)",
         ["--action", "dipper", *SPECTRA], 0)]
POOL_HIT = re.compile(r"would come first in ([0-9.]+) %")


def copy_examples(folder: Path, examples) -> None:
    folder.mkdir(parents=True)
    for action, name in examples:
        shutil.copy(datasets.data_file(f"point_clouds/{action}/{name}.ply"), folder)


def timed_train(tmp: Path, extra: list[str], index: int, cache: int) -> tuple[float, str]:
    """Seconds of one ``toolsub train`` (its feature cache: that of run ``cache``) and the
    estimate's pool Hit@1 (or "-")."""
    action = [] if "--action" in extra else ["--action", "ladle"]
    args = [str(TOOLSUB), "train", *action, "--suitable", str(tmp / "scoops"),
            "--unsuitable", str(tmp / "others"), "-o", str(tmp / f"models-{index}")]
    args += [str(datasets.data_file(a)) if a.endswith(".csv") else a for a in extra]
    env = {**os.environ, "TOOLSUB_CACHE": str(tmp / f"cache-{cache}")}
    start = time.perf_counter()
    done = subprocess.run(args, capture_output=True, text=True, env=env)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"toolsub train failed ({done.returncode}): {done.stderr.strip()}")
    found = POOL_HIT.search(done.stdout + done.stderr)
    return seconds, f"{float(found.group(1)):.0f} %" if found else "-"


def main() -> None:
    report = Report("train-walkthrough")
    report.line("`toolsub train` on the walkthrough's \"ladle\" (docs/using.md: 5 scooping tools "
                "against 12 cutting and poking ones; with `--spectra`, the material network "
                "learns from the 58 labelled readings), each run a new process with an empty "
                "cache, once, but the last (on the walkthrough's cache):")
    report.line()
    report.line("| command | time | estimate: first in sets of 10 drawn from the pool |")
    report.line("|---|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        copy_examples(tmp / "scoops", SUITABLE)
        copy_examples(tmp / "others", UNSUITABLE)
        for index, (what, extra, cache) in enumerate(RUNS):
            seconds, hit = timed_train(tmp, extra, index, index if cache is None else cache)
            report.line(f"| {what} | {seconds:.0f} s | {hit} |")
    report.line()
    report.line("The difference between a row with `--spectra` and the one without is the "
                "material network, whose training does not depend on how many clouds are "
                "given (it runs in a worker process beside the shape work, and a later "
                "training on the same readings and materials reads it back from the cache); "
                "the difference with `--no-estimate` is the estimate (its folds' fits, in one "
                "worker process per core for a network, and the pool's features).")
    report.write()


if __name__ == "__main__":
    main()
