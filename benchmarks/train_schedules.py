"""Training time and experiment-1 accuracy of the shape dual network: paper vs fast schedule.

    python benchmarks/train_schedules.py                    # 6 actions x 5 seeds x 2 schedules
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
    parser.add_argument("--schedules", nargs="+", default=["fast", "paper"])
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
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    by = {}
    for r in rows:
        by.setdefault((r["schedule"], r["action"]), []).append(r)
    actions = sorted({r["action"] for r in rows})
    print("\n| action | paper accuracy | fast accuracy | fast - paper | paper s/run | fast s/run "
          "| seeds (paper, fast) |")
    print("|---|---:|---:|---:|---:|---:|---|")
    means = {"paper": [], "fast": []}
    for action in actions:
        cells = []
        for schedule in ("paper", "fast"):
            runs = by.get((schedule, action), [])
            acc = statistics.mean(float(r["accuracy"]) for r in runs) if runs else None
            sec = statistics.mean(float(r["seconds"]) for r in runs) if runs else None
            cells.append((acc, sec, len(runs)))
            if acc is not None:
                means[schedule].append(acc)
        (pa, ps, pn), (fa, fs, fn) = cells
        fmt = lambda v, spec: format(v, spec) if v is not None else "-"  # noqa: E731
        diff = f"{100 * (fa - pa):+.1f} pts" if pa is not None and fa is not None else "-"
        print(f"| {action} | {fmt(pa, '.3f')} | {fmt(fa, '.3f')} | {diff} | {fmt(ps, '.0f')} | "
              f"{fmt(fs, '.0f')} | {pn}, {fn} |")
    if means["paper"] and means["fast"]:
        print(f"| mean | {statistics.mean(means['paper']):.3f} | "
              f"{statistics.mean(means['fast']):.3f} | "
              f"{100 * (statistics.mean(means['fast']) - statistics.mean(means['paper'])):+.1f} "
              f"pts | | | |")


if __name__ == "__main__":
    main()
