"""The household study's part of the report, read from ``results/household/`` (``make
household``) alone.

>>> available(Path("results"))        # whether the study has run
>>> print(details(Path("results")))   # its section of docs/experiments.md
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from toolsub.intervals import extra_draws
from toolsub.markdown import percent
from toolsub.results import SUMMARY, read_run, read_table, run_file
from toolsub.studies.household import FOLDER, TARGET  # noqa: F401  (read by the report)

TITLE = "Beyond the paper: household objects made in code, shape learners on their views"
#: The study's figure among the README's key figures (notebooks/household.ipynb draws it).
FIGURES = ("household_views.png",)
ACTIONS = ("scoop", "flip", "poke", "rake", "cut", "hit")


def available(results: Path) -> bool:
    return run_file(results, FOLDER, SUMMARY).is_file()


def headline_rows(results: Path) -> list[str]:
    """No row in the README's headline table while the study is under way."""
    return []


def headline_after(results: Path) -> list[str]:
    return []


def spearman(a, b) -> float:
    """The rank correlation of two sequences (average ranks for ties; NaN when constant)."""
    ranks = [pd.Series(v, dtype=float).rank().to_numpy() for v in (a, b)]
    if min(np.std(r) for r in ranks) == 0:
        return float("nan")
    return float(np.corrcoef(*ranks)[0, 1])


def _interval(row, metric: str) -> str:
    return (f"{percent(row[metric])} ({percent(row[metric + '_low'])}-"
            f"{percent(row[metric + '_high'])})")


def details(results: Path) -> str:
    run = read_run(results, FOLDER)
    shares = read_table(results, FOLDER, "label_shares.csv")
    views = read_table(results, FOLDER, "views.csv")
    summary = read_table(results, FOLDER)
    criterion = read_table(results, FOLDER, "criterion.csv")
    metrics = read_table(results, FOLDER, "set_metrics.csv")
    rig = run["rig"]
    plural = "s" if run["views"] > 1 else ""
    lines = [f"{run['objects_per_family']} objects a family ({len(run['families'])} families), "
             f"{run['views']} view{plural} of each through the rig read from the real scans (up "
             f"({', '.join(f'{v:.3f}' for v in rig['up'])}) from the {rig['up_source']}, "
             f"objects at {np.linalg.norm(rig['centre']):.2f} m, "
             f"{1000 * rig['pixel']:.2f} mrad a pixel, depth noise "
             f"{1000 * rig['noise']:.2f} mm). Share of the objects each test labels suitable:",
             "", "| family | " + " | ".join(ACTIONS) + " |",
             "|---|" + "---:|" * len(ACTIONS)]
    for _, r in shares.iterrows():
        lines.append(f"| {r['family']} | " + " | ".join(percent(r[a]) for a in ACTIONS) + " |")
    lines += ["", "Points a cloud holds (quartiles):", "", "| clouds | n | points |",
              "|---|---:|---:|"]
    lines += [f"| {r['clouds']} | {int(r['n'])} | {r['points_median']:.0f} "
              f"({r['points_q1']:.0f}-{r['points_q3']:.0f}) |" for _, r in views.iterrows()]
    shape = extra_draws(metrics[metrics["condition"] == "shape"])
    per_action = shape.groupby(["method", "action"])["hit@1"].mean()
    held = criterion.groupby(["learner", "action"])["hit@1"].mean()
    pairs = [(held.get((m, a), np.nan), per_action.get((m, a), np.nan))
             for m in summary["learner"] for a in ACTIONS]
    rho = spearman(*zip(*pairs, strict=True)) if pairs else float("nan")
    lines += ["", "Shape only, the learners trained on the generated views (those named "
              "+authors also on views from above of the authors' labelled training tools; no "
              "learner on a real object); criterion: Hit@1 on sets of generated "
              f"objects held out by {run['folds']} folds by object; real objects: experiment 3's "
              f"sets ({run['sets']}, and {run['draws']} extra draws), mean over the extra "
              f"draws with its 95 % interval over the correct objects (and each action's "
              f"Hit@1):", "",
              "| learner | criterion Hit@1 | real Hit@1 | real Hit@5 | rank | " +
              " | ".join(ACTIONS) + " |", "|---|---:|---:|---:|---:|" + "---:|" * len(ACTIONS)]
    for _, r in summary.iterrows():
        lines.append(f"| {r['learner']} | {percent(r['criterion_hit@1'])} | "
                     f"{_interval(r, 'hit@1')} | {_interval(r, 'hit@5')} | {r['rank']:.2f} | " +
                     " | ".join(percent(per_action.get((r['learner'], a), np.nan))
                                for a in ACTIONS) + " |")
    chosen = summary.loc[summary["criterion_hit@1"].idxmax()]
    best = summary.loc[summary["hit@1"].idxmax()]
    lines += ["", f"Chosen by the criterion: {chosen['learner']} (real Hit@1 "
              f"{percent(chosen['hit@1'])}); the best in hindsight: {best['learner']} "
              f"({percent(best['hit@1'])}; the optimism of choosing on the real objects "
              f"{100 * (best['hit@1'] - chosen['hit@1']):.1f} points)."]
    lines += ["", f"Rank correlation of the criterion with the real objects' Hit@1 over the "
              f"{len(pairs)} (learner, action) cells: {rho:.2f} (measured, never used to "
              f"choose). Generated by `make report` from `results/household/` (commit "
              f"{run.get('commit')}, {sum(run['seconds'].values()):.0f} s)."]
    return "\n".join(lines)
