"""What the paper's command and the studies cost on this machine, cold: the seconds each run
recorded in its ``run.json`` (``make bench-runs``; no run is started here).

    make exp1 exp2 exp3 real-objects      # on a fresh clone: nothing cached
    .venv/bin/python benchmarks/run_times.py

Only a run that computed every one of its cells counts as cold; a run served (even partly)
from the cache is refused with a line saying so, so the block in docs/benchmarks.md always
shows what a fresh clone pays (setup and ``make data`` excluded: they are the same for every
target). The machine of each run is named from its record (:mod:`toolsub.machine`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from readme_block import Report  # noqa: E402

from toolsub.machine import machine_summary  # noqa: E402

#: The runs, in the order of the paper's command and then the studies: folder, target.
RUNS = (("exp1", "make exp1"), ("exp2", "make exp2"), ("exp3", "make exp3"),
        ("real_objects", "make real-objects"))


def cold_run(run: dict) -> dict | None:
    """``{"seconds", "stages"}`` of the run that computed every cell of this one: this run's
    own when it computed them all, else (a rerun served from the cache) those of the run that
    did (``computed_by``, kept in run.json by the rerun; its stages where it kept them); None
    when no run computed them all."""
    # Every run records its cells in one count (the study sums all its grids; experiment 3
    # has none: it computes everything each time). A cell that shared another's fit
    # (runner.Sharing) was served by a cell computed in the same run: cold means every cell
    # was computed or shared.
    cells = run.get("cells") or {}
    if not cells or cells.get("computed", 0) + cells.get("shared", 0) == cells.get("total"):
        return {"seconds": sum(run["seconds"].values()), "stages": run["seconds"]}
    by = run.get("computed_by") or {}
    if by.get("cells") is not None and \
            by.get("cells") == (cells.get("total") or 0) - cells.get("shared", 0):
        return {"seconds": float(by["seconds"]), "stages": by.get("stages")}
    return None


def largest_stages(cold: dict) -> str:
    """The three longest stages of a :func:`cold_run`."""
    if not cold["stages"]:
        return "(the computing run's stages are not kept)"
    return ", ".join(f"{k} {v:.0f} s" for k, v in sorted(cold["stages"].items(),
                                                         key=lambda kv: -kv[1])[:3])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--note", default="",
                        help="a line on the conditions of the runs (another job beside them)")
    args = parser.parse_args(argv)
    rows, machines, total = [], set(), {"paper": 0.0, "all": 0.0}
    for folder, target in RUNS:
        path = args.results / folder / "run.json"
        if not path.is_file():
            print(f"{path} is missing: run `{target}` first", file=sys.stderr)
            return 2
        run = json.loads(path.read_text())
        cold = cold_run(run)
        if cold is None:
            print(f"{path}: no run computed all its cells; rerun `{target}` on a fresh "
                  f"results folder (RESULTS=...) to time it cold", file=sys.stderr)
            return 2
        seconds = cold["seconds"]
        machines.add(machine_summary(run.get("machine") or {}))
        total["all"] += seconds
        if folder != "real_objects":
            total["paper"] += seconds
        stages = largest_stages(cold)
        rows.append(f"| `{target}` | {seconds / 60:.1f} | {stages} |")
    report = Report("run-times")
    report.line("Cold runs (every cell computed; setup and `make data` not included), "
                f"{'; '.join(sorted(machines))}; 2 worker processes:")
    report.line("")
    report.line("| target | minutes | largest stages |")
    report.line("|---|---:|---|")
    for row in rows:
        report.line(row)
    report.line(f"| `make exp1 exp2 exp3` (the paper) | {total['paper'] / 60:.1f} | |")
    report.line(f"| `make exp1 exp2 exp3 real-objects` (the paper and every study but the "
                f"ablation) | {total['all'] / 60:.1f} | |")
    report.write()
    return 0


if __name__ == "__main__":
    sys.exit(main())
