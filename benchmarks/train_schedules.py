"""Training time and experiment-1 accuracy of the shape dual network: paper vs fast schedule.

    python benchmarks/train_schedules.py                    # 6 actions x 5 seeds x 3 schedules
    python benchmarks/train_schedules.py --seeds 0 --schedules fast

Each run trains a DualScorer (SHAPE_DUAL) on the authors' training table of one action and
measures its accuracy (threshold 0.5) on the 30 experiment-1 test objects, and the seconds
``fit`` took. Runs go to a CSV as they finish (rerunning skips the runs already there), on
``--jobs`` worker processes, one thread each. The summary table compares the schedules' mean
accuracy per action over the seeds.
"""

from __future__ import annotations

import argparse
import csv
import multiprocessing
import os
import statistics
import time
from pathlib import Path

from readme_block import Report

FIELDS = ["schedule", "action", "seed", "accuracy", "seconds", "epochs"]


def run_one(task: tuple[str, str, int]) -> dict:
    from toolsub import datasets
    from toolsub.models import SHAPE_DUAL, DualScorer

    schedule, action, seed = task
    train, test = datasets.shape_train(action), datasets.shape_test(action)
    start = time.perf_counter()
    scorer = DualScorer(SHAPE_DUAL, schedule=schedule, random_state=seed)
    scorer.fit(train.features, train.labels, groups=train.objects)
    seconds = time.perf_counter() - start
    accuracy = float((scorer.predict(test.features) == (test.labels == 1)).mean())
    return {"schedule": schedule, "action": action, "seed": seed, "accuracy": round(accuracy, 4),
            "seconds": round(seconds, 1), "epochs": len(scorer.history_.train_loss)}


def main() -> None:
    from toolsub.actions import ACTIONS

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--schedules", nargs="+", default=["fast", "scaled", "paper"])
    parser.add_argument("--actions", nargs="+", default=list(ACTIONS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=Path("results/benchmarks/train_schedules.csv"))
    args = parser.parse_args()

    args.out.parent.mkdir(parents=True, exist_ok=True)
    done = set()
    if args.out.exists():
        with open(args.out, newline="") as fh:
            done = {(r["schedule"], r["action"], int(r["seed"])) for r in csv.DictReader(fh)}
    tasks = [(s, a, seed) for s in args.schedules for seed in args.seeds for a in args.actions
             if (s, a, seed) not in done]
    print(f"{len(tasks)} runs to do, {len(done)} already in {args.out}", flush=True)
    if tasks:
        new_file = not args.out.exists()
        with open(args.out, "a", newline="") as fh, \
                multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
            writer = csv.DictWriter(fh, FIELDS)
            if new_file:
                writer.writeheader()
            for row in pool.imap_unordered(run_one, tasks):
                writer.writerow(row)
                fh.flush()
                print(f"{row['schedule']:>5} {row['action']:>5} seed {row['seed']}: accuracy "
                      f"{row['accuracy']:.3f}, {row['seconds']:.0f} s, {row['epochs']} epochs",
                      flush=True)
    summarise(args.out)


def summarise(path: Path) -> None:
    """Per action: mean accuracy and seconds of each schedule over its seeds, and each other
    schedule's difference to "paper"."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    schedules = sorted({r["schedule"] for r in rows}, key=lambda s: (s != "paper", s))
    actions = sorted({r["action"] for r in rows})
    cell = {}
    for schedule in schedules:
        for action in actions:
            runs = [r for r in rows if r["schedule"] == schedule and r["action"] == action]
            if runs:
                cell[schedule, action] = (statistics.mean(float(r["accuracy"]) for r in runs),
                                          statistics.mean(float(r["seconds"]) for r in runs),
                                          len(runs))
    report = Report("train-schedules")
    report.line("Shape dual network, authors' training tables, accuracy at 0.5 on the 30 "
                "experiment-1 test objects; seconds per run on this machine, two runs at a time.")
    report.line()
    others = [s for s in schedules if s != "paper"]
    header = ["action"] + [f"{s} accuracy (seeds)" for s in schedules] + \
        [f"{s} - paper" for s in others if "paper" in schedules] + [f"{s} s/run" for s in schedules]
    report.line("| " + " | ".join(header) + " |")
    report.line("|---" + "|---:" * (len(header) - 1) + "|")
    for action in actions + ["mean"]:
        values = []
        for schedule in schedules:
            if action == "mean":
                accs = [cell[schedule, a][0] for a in actions if (schedule, a) in cell]
                values.append(f"{statistics.mean(accs):.3f}" if accs else "-")
            else:
                got = cell.get((schedule, action))
                values.append(f"{got[0]:.3f} ({got[2]})" if got else "-")
        for schedule in others:
            if "paper" not in schedules:
                continue
            pairs = [(cell[schedule, a][0], cell["paper", a][0]) for a in
                     (actions if action == "mean" else [action])
                     if (schedule, a) in cell and ("paper", a) in cell]
            values.append(f"{100 * statistics.mean(o - p for o, p in pairs):+.1f} pts"
                          if pairs else "-")
        for schedule in schedules:
            secs = [cell[schedule, a][1] for a in (actions if action == "mean" else [action])
                    if (schedule, a) in cell]
            values.append(f"{statistics.mean(secs):.0f}" if secs else "-")
        report.line(f"| {action} | " + " | ".join(values) + " |")
    complete = all(cell.get((s, a), (0, 0, 0))[2] >= 5 for s in ("paper", "fast", "scaled")
                   for a in actions) and len(actions) == 6
    if complete:  # only the full grid (3 schedules x 6 actions x 5 seeds) goes into docs/benchmarks.md
        report.write()


if __name__ == "__main__":
    main()
