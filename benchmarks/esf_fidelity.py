"""How close toolsub's ESF comes to the authors' released ESF tables.

    python benchmarks/esf_fidelity.py          # or: make bench-esf

For the 30 experiment-1 test clouds and the 30 real-object clouds: correlation with, and L1
distance to, the authors' row for the same object, and whether that row is the best match among
the 60. For every training cloud with a row in the authors' tables: how many differ by more than
L1 0.2, per action, and how many of those carry the 90-degree A3 spike of the authors' poke rows.
The seed noise floor (two seeds of one cloud) is printed for scale. Prints Markdown.
"""

from __future__ import annotations

import collections

import numpy as np

from readme_block import Report
from toolsub import datasets
from toolsub.actions import ACTIONS
from toolsub.features.esf import esf, esf_many
from toolsub.io.ply import read_points


def a3_right_angle_share(row: np.ndarray) -> float:
    a3 = row[:192].reshape(3, 64)
    return float(a3[:, 63].sum() / a3.sum())


def main() -> None:
    test = datasets.shape_test_objects()
    real = datasets.real_objects()
    names = list(test.objects) + [p.name for p in real.cloud_paths]
    authors = np.vstack([test.features, real.esf])
    paths = [datasets.cloud_path(n) for n in test.objects] + list(real.cloud_paths)
    clouds = [read_points(p) for p in paths]
    ours = esf_many(clouds, seed=0, n_jobs=-1)
    corr = np.corrcoef(np.vstack([ours, authors]))[:60, 60:]
    l1 = np.abs(ours - authors).sum(axis=1)
    noise = np.array([np.abs(esf(c, seed=1) - esf(c, seed=2)).sum() for c in clouds])

    report = Report("esf-fidelity")
    report.line("| set | objects | corr >= 0.98 | own row best | median L1 | worst L1 (object) |")
    report.line("|---|---:|---:|---:|---:|---|")
    for label, part in (("experiment-1 test clouds", slice(0, 30)),
                        ("real-object clouds", slice(30, 60))):
        idx = np.arange(60)[part]
        good = int((np.diag(corr)[idx] >= 0.98).sum())
        best = int((corr[idx].argmax(axis=1) == idx).sum())
        worst = idx[l1[idx].argmax()]
        report.line(f"| {label} | {len(idx)} | {good} | {best} | {np.median(l1[idx]):.3f} | "
              f"{l1[worst]:.3f} ({names[worst]}) |")
    report.line()
    report.line(f"Seed noise floor (L1 between seeds 1 and 2, same cloud): median "
          f"{np.median(noise):.3f}, worst {noise.max():.3f}")
    report.line()
    report.line("Correlation < 0.98: " + ", ".join(
        f"{names[i]} ({corr[i, i]:.3f}, A3 at 90 deg {a3_right_angle_share(authors[i]):.0%})"
        for i in range(60) if corr[i, i] < 0.98))

    rows = {}
    for action in ACTIONS:
        for table in (datasets.shape_train(action), datasets.shape_anchor_examples(action),
                      datasets.shape_anchor_examples(action, suitable=False)):
            rows.update({n: r for n, r in zip(table.objects, table.features) if n not in rows})
    skip = datasets.test_object_names()
    files = [p for p in datasets.training_cloud_paths() if p.name in rows and p.name not in skip]
    recomputed = esf_many([read_points(p) for p in files], seed=0, n_jobs=-1)
    far = collections.Counter()
    spiked = collections.Counter()
    total = collections.Counter()
    for path, row in zip(files, recomputed):
        action = path.parent.name.lower()
        total[action] += 1
        if np.abs(row - rows[path.name]).sum() > 0.2:
            far[action] += 1
            spiked[action] += a3_right_angle_share(rows[path.name]) > 0.3
    report.line()
    report.line(f"Training clouds recomputed: {sum(total.values())}; rows with L1 > 0.2 from the "
          f"authors': {sum(far.values())}")
    report.line()
    report.line("| action | clouds | L1 > 0.2 | of which A3 spike at 90 deg |")
    report.line("|---|---:|---:|---:|")
    for action in ACTIONS:
        report.line(f"| {action} | {total[action]} | {far[action]} | {spiked[action]} |")
    report.write()


if __name__ == "__main__":
    main()
