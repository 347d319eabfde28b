"""Superquadric fitting speed and quality over the released clouds (one core).

    python benchmarks/superquadric_fits.py          # or: make bench-sq

Fits the two-part tool model (two SQs) to every training cloud under data/point_clouds and to
the 30 real-object clouds, one after the other on one core, and prints the median and worst fit
time per object and the median residual (RMS radial distance / the part's largest size), next
to the paper's 342.27 s per object for Abelha et al.'s fitting. Writes the per-object numbers
to results/benchmarks/superquadric_fits.csv. Then, through the common scorer interface, the
experiment-1 accuracy of the SQ scorer per action (trained on the authors' training table of
that action, tested on the 30 test objects), next to the paper's 67 % for Abelha et al.
"""

from __future__ import annotations

import csv
import statistics
import time
from pathlib import Path

import numpy as np

from readme_block import Report
from toolsub import datasets
from toolsub.actions import ACTIONS
from toolsub.features.superquadrics import fit_tool
from toolsub.io.ply import read_points
from toolsub.models.superquadric import SuperquadricNeighbourVoteScorer


def main() -> None:
    sets = {"training clouds": datasets.training_cloud_paths(),
            "real-object clouds": datasets.real_objects().cloud_paths}
    out = Path("results/benchmarks/superquadric_fits.csv")
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = []
    features = {}
    for label, paths in sets.items():
        for path in paths:
            points = read_points(path)
            start = time.perf_counter()
            tool = fit_tool(points, seed=0)
            rows.append({"set": label, "object": path.name, "points": len(points),
                         "seconds": time.perf_counter() - start, "residual": tool.residual})
            features[path.name] = tool.features
    with open(out, "w", newline="") as fh:
        writer = csv.DictWriter(fh, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    report = Report("superquadrics")
    report.line("| clouds | objects | median s/object | worst s/object (object) "
                "| median residual |")
    report.line("|---|---:|---:|---|---:|")
    for label in sets:
        part = [r for r in rows if r["set"] == label]
        worst = max(part, key=lambda r: r["seconds"])
        median = statistics.median(r['seconds'] for r in part)
        report.line(f"| {label} | {len(part)} | {median:.3f} | "
              f"{worst['seconds']:.2f} ({worst['object']}) | "
              f"{statistics.median(r['residual'] for r in part):.3f} |")
    report.line()
    report.line("Abelha et al. as reported in the paper: 342.27 s per object")

    report.line()
    report.line("| action | SQ scorer accuracy, experiment 1 (30 test objects) |")
    report.line("|---|---:|")
    accuracies = []
    for action in ACTIONS:
        train, test = datasets.shape_train(action), datasets.shape_test(action)
        scorer = SuperquadricNeighbourVoteScorer().fit(np.stack([features[n] for n in train.objects]),
                                          train.labels)
        predicted = scorer.predict(np.stack([features[n] for n in test.objects]))
        accuracies.append(float(np.mean(predicted == (test.labels == 1))))
        report.line(f"| {action} | {accuracies[-1]:.3f} |")
    report.line(f"| mean | {np.mean(accuracies):.3f} (paper, Abelha et al.: 0.67) |")
    report.write()


if __name__ == "__main__":
    main()
