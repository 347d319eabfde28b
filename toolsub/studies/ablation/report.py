"""The ablation's part of the report: its tables and the sentence the reproduction page
quotes, read from ``results/ablation/`` (``make ablation``) alone.

>>> print(table(Path("results")))       # None when the study has not been run
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from toolsub.markdown import percent
from toolsub.studies.ablation import FOLDER, TARGET  # noqa: F401  (read by the report)
from toolsub.results import RUN_RECORD, run_file, run_folder

TITLE = "Training fidelity: the experiment-1 ablation"


def available(results: Path) -> bool:
    return run_file(results, FOLDER, "variants.csv").is_file()


def details(results: Path) -> str | None:
    return table(results)


def headline_rows(results: Path) -> list[str]:
    """The ablation has no row in the README's headline table."""
    return []


def headline_after(results: Path) -> list[str]:
    return []


def _variant_lines(table: pd.DataFrame, released_label: str) -> list[str]:
    """An ablation table (``variants.csv`` or ``material_variants.csv``) as markdown, with
    a generated sentence on the best variant and the significant ones."""
    lines = ["| factor | level | seeds | mean accuracy | SD over seeds | min - max | "
             f"vs baseline | paired p | gap to {released_label} |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for _, r in table.iterrows():
        diff = "-" if pd.isna(r.get("difference")) else f"{100 * r['difference']:+.1f} pts"
        p = "-" if pd.isna(r.get("p_paired")) else f"{r['p_paired']:.3f}"
        sd = "-" if pd.isna(r["sd"]) else f"{100 * r['sd']:.1f}"
        lines.append(f"| {r['factor']} | {r['level']} | {int(r['seeds'])} | "
                     f"{percent(r['accuracy'])} | {sd} | "
                     f"{percent(r['min'])} - {percent(r['max'])} | {diff} | {p} | "
                     f"{100 * r['gap_to_released']:+.1f} pts |")
    others = table[table["variant"] != "baseline"].dropna(subset=["difference"])
    if len(others):
        top = others.loc[others["accuracy"].idxmax()]
        significant = others[others["p_paired"] < 0.01]
        lines += ["", f"Most accurate variant besides the baseline: {top['factor']} = "
                  f"{top['level']} "
                  f"({percent(top['accuracy'])}, {100 * top['difference']:+.1f} pts against the "
                  f"baseline, {abs(100 * top['gap_to_released']):.1f} pts "
                  f"{'below' if top['gap_to_released'] > 0 else 'above'} {released_label}). "
                  f"Variants that differ from the baseline at p < 0.01 (paired over seeds): " +
                  (", ".join(f"{r.factor} = {r.level} ({100 * r.difference:+.1f} pts)"
                             for r in significant.itertuples())
                   if len(significant) else "none") + "."]
    return lines


#: The study's figure among the README's key figures.
FIGURES = ("ablation_effects.png",)


def reproduction_note(results: Path) -> str:
    """What the training-fidelity ablation says about the gap, from its files."""
    folder = run_folder(results, FOLDER)
    if not (folder / "variants.csv").is_file():
        return "The training-fidelity ablation (`make ablation`) has not been run."
    table = pd.read_csv(folder / "variants.csv")
    best = pd.read_csv(folder / "best_of_n.csv")
    released = json.loads((folder / RUN_RECORD).read_text())["released_accuracy"]
    base = table[table["variant"] == "baseline"].iloc[0]
    top = table.loc[table["accuracy"].idxmax()]
    chosen = best[best["variant"] == top["variant"]]
    chosen = chosen if len(chosen) else best[best["variant"] == best["variant"].iloc[0]]
    return (f"The training-fidelity ablation (`make ablation`, {int(base['seeds'])} seeds "
            f"per variant): baseline {percent(base['accuracy'])}, the most accurate variant "
            f"({top['factor']}: {top['level']}) {percent(top['accuracy'])}, against the "
            f"released {percent(released)}; keeping each action's best of N seeds of "
            f"{chosen['variant'].iloc[0]} by test accuracy gives " +
            ", ".join(f"{percent(r['accuracy'])} (N = {int(r['n'])})"
                      for _, r in chosen.iterrows() if r["n"] > 1) + ".")


def table(results: Path) -> str | None:
    """The ablation's tables (``make ablation``), or None when it was not run."""
    folder = run_folder(results, FOLDER)
    if not (folder / "variants.csv").is_file():
        return None
    table = pd.read_csv(folder / "variants.csv")
    best = pd.read_csv(folder / "best_of_n.csv")
    run = json.loads((folder / RUN_RECORD).read_text())
    released = run["released_accuracy"]
    lines = ["Shape networks, experiment 1 (30 test objects, six actions; the gap is the "
             f"released networks' {percent(released)} minus the variant's):", ""]
    lines += _variant_lines(table, "the released networks")
    lines += ["", "Selection on the test set: expected mean accuracy when each action keeps "
              "the best of N seeds by its test accuracy: " + "; ".join(
                  f"{variant}: " + ", ".join(f"N = {int(r['n'])}: {percent(r['accuracy'])}"
                                             for _, r in part.iterrows())
                  for variant, part in best.groupby("variant", sort=False))
              + f"; the released networks: {percent(released)}."]
    material_file = folder / "material_variants.csv"
    if material_file.is_file():
        lines += ["", f"Material networks, experiment 2's protocol (the 58 readings, "
                  f"{run['folds']} folds by object, seeds {run['material_seeds']}; the "
                  f"released networks, trained on SMM50, score "
                  f"{percent(run['material_released_accuracy'])} on the same readings):", ""]
        lines += _variant_lines(pd.read_csv(material_file), "the released networks")
    seconds = sum(run["seconds"].values())
    cells = run.get("cells") or {}
    lines += ["", f"Generated by `make report` from `results/ablation/` (commit "
              f"{run.get('commit')}; {cells.get('total', '?')} shape fits, last run "
              f"{seconds:.0f} s with {cells.get('computed', '?')} of them computed)."]
    return "\n".join(lines)
