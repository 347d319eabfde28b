"""The real-object part of the report: the declared variants, the selection, the decomposition,
the material channel on real readings and the scans beside the simulated views.

>>> print(goals_table(Path("results")))       # the selected variant against the goals
>>> print(details(Path("results")))           # every table, for docs/experiments.md

Everything here reads ``results/exp3/`` (written by ``make exp3``); nothing is typed by hand.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from toolsub.experiments import methods
from toolsub.experiments.decomposition import DECOMPOSITION
from toolsub.experiments.scans import scan_summary
from toolsub.experiments.selection import FUSION_CONDITIONS, SELECTED_FUSION

#: The goals for the variant selected for real objects (mean over the extra draws).
GOALS = {("shape", "hit@1"): 0.60, ("shape", "hit@5"): 0.95, ("combined", "hit@1"): 0.60,
         ("combined", "hit@5"): 0.95, ("combined", "rank"): 2.0}


def _pct(value) -> str:
    return "-" if value is None or pd.isna(value) else f"{100 * float(value):.1f} %"


def _read(results: Path, name: str) -> pd.DataFrame:
    return pd.read_csv(Path(results) / "exp3" / name)


def chosen_rows(results: Path) -> tuple[pd.Series, pd.Series]:
    """``(selected, best in hindsight)`` rows of the variants table."""
    table = _read(results, "variants.csv")
    return table[table["selected"]].iloc[0], table[table["hindsight"]].iloc[0]


def _measure(summary: pd.DataFrame, source: str, protocol: str, condition: str,
             metric: str) -> float:
    part = summary[(summary["method"] == source) & (summary["protocol"] == protocol) &
                   (summary["condition"] == condition)]
    return float(part.iloc[0][f"{metric}_draws_mean"]) if len(part) else float("nan")


def goals_table(results: Path) -> str:
    """The selected variant (and the best in hindsight) against :data:`GOALS`."""
    summary = _read(results, "summary.csv")
    selected, hindsight = chosen_rows(results)
    lines = ["| variant | shape Hit@1 | shape Hit@5 | combined Hit@1 | combined Hit@5 | "
             "combined avg rank |", "|---|---:|---:|---:|---:|---:|"]
    goal = " | ".join(f"<= {v:.0f}" if m == "rank" else f">= {_pct(v)}"
                      for (c, m), v in GOALS.items())
    lines.append(f"| goal | {goal} |")
    for what, row in (("selected (training-side criterion)", selected),
                      ("best in hindsight (chosen on the real objects)", hindsight)):
        combined = FUSION_CONDITIONS[row["fusion"]]
        cells = []
        for condition, metric in GOALS:
            c = combined if condition == "combined" else condition
            value = _measure(summary, row["source"], row["features"], c, metric)
            cells.append(f"{value:.2f}" if metric == "rank" else _pct(value))
        lines.append(f"| {what}: {methods.source_label(row['source'])}, fusion "
                     f"`{row['fusion']}` | " + " | ".join(cells) + " |")
    paper = _read(results, "variants.csv")
    paper = paper[(paper["source"] == methods.paper_source().name) &
                  (paper["fusion"] == "product")]
    if len(paper):
        gap = selected["hit@1"] - paper["hit@1"].iloc[0]
        lines += ["", f"Against the paper's pipeline as measured here (released networks, "
                  f"product, {_pct(paper['hit@1'].iloc[0])} combined Hit@1), the selected "
                  f"variant's combined Hit@1 is {abs(100 * gap):.1f} points "
                  f"{'higher' if gap > 0 else 'lower'}."]
    lines += ["", f"Optimism of choosing on the test objects: "
              f"{100 * (hindsight['hit@1'] - selected['hit@1']):+.1f} points of Hit@1 "
              f"(best in hindsight {_pct(hindsight['hit@1'])} against the selected "
              f"{_pct(selected['hit@1'])}). Combined = the variant's fusion; mean over the extra "
              f"draws and seeds."]
    return "\n".join(lines)


def variants_markdown(results: Path) -> str:
    """Every declared source under every fusion, the criterion beside experiment 3."""
    table = _read(results, "variants.csv")
    lines = ["| source | fusion | criterion: simulated-set shape Hit@1 | exp. 3 Hit@1 "
             "(± SD over seeds, where several) | exp. 3 Hit@5 | exp. 3 avg rank | seeds | |",
             "|---|---|---:|---:|---:|---:|---:|---|"]
    for _, r in table.iterrows():
        mark = " ".join(m for m, flag in (("**selected**", r["selected"]),
                                          ("best in hindsight", r["hindsight"])) if flag)
        candidate = "" if r["candidate"] else " (not a candidate)"
        spread = f" ± {100 * r['hit@1_seed_sd']:.1f}" if r["seeds"] > 1 else ""
        lines.append(f"| {r['source']}{candidate} | {r['fusion']} | "
                     f"{_pct(r['criterion_hit@1'])} | {_pct(r['hit@1'])}{spread} | "
                     f"{_pct(r['hit@5'])} | "
                     f"{r['rank']:.2f} | {int(r['seeds'])} | {mark} |")
    shape_only = table[table["candidate"] & (table["fusion"] == "shape")]
    if len(shape_only) > 2:
        agreement = shape_only["criterion_hit@1"].corr(shape_only["hit@1"], method="spearman")
        lines += ["", f"How well the criterion foretells the real objects: Spearman's rank "
                  f"correlation between the criterion and the real objects' shape-only Hit@1 "
                  f"over the {len(shape_only)} candidates: {agreement:.2f}."]
    lines += ["", f"The selected variant: the candidate whose shape method has the highest "
              f"criterion, with the `{SELECTED_FUSION}` fusion (declared in advance; "
              f"`toolsub/experiments/selection.py` says why). `results/exp3/variants.csv`."]
    return "\n".join(lines)


def decomposition_markdown(results: Path) -> str:
    """Per source: the combined ranking taken apart (Hit@1 / Hit@5, mean over the extra
    draws)."""
    frame = _read(results, "decomposition.csv")
    lines = ["| source | " + " | ".join(DECOMPOSITION) + " |",
             "|---|" + "---:|" * len(DECOMPOSITION)]
    for source, part in frame.groupby("method", sort=False):
        by = part.set_index("condition")
        cells = [f"{_pct(by.loc[c, 'hit@1'])} / {_pct(by.loc[c, 'hit@5'])}"
                 if c in by.index else "-" for c in DECOMPOSITION]
        lines.append(f"| {source} | " + " | ".join(cells) + " |")
    lines += ["", "Hit@1 / Hit@5. combined: the paper's product as measured; oracle-combined: "
              "shape x (1 where the object's true material suits the action by the action "
              "table, else 0); material / oracle-material: the material score alone, measured "
              "and perfect; random: chance. Per action: "
              "`results/exp3/decomposition_actions.csv`; per object, which channel fails it: "
              "`results/exp3/object_failures.csv`."]
    return "\n".join(lines)


def ground_truth_markdown(results: Path) -> str:
    """Per action: correct and not-correct real objects with a suitable material."""
    frame = _read(results, "ground_truth_materials.csv")
    lines = ["| action | correct objects with a suitable material | not-correct objects with "
             "a suitable material | correct objects the table calls unsuitable |",
             "|---|---:|---:|---|"]
    for _, r in frame.iterrows():
        names = r["correct_unsuitable"] if isinstance(r["correct_unsuitable"], str) else ""
        lines.append(f"| {r['action']} | {int(r['correct_suitable'])} of {int(r['correct'])} | "
                     f"{int(r['incorrect_suitable'])} of {int(r['incorrect'])} | "
                     f"{names.replace('_', ' ') or '-'} |")
    return "\n".join(lines)


def material_markdown(results: Path) -> str:
    """Every material scorer on the 30 real readings."""
    frame = _read(results, "material_real.csv")
    actions = [c.removeprefix("suitability_") for c in frame.columns
               if c.startswith("suitability_") and c != "suitability_accuracy"]
    lines = ["| material method | suitability accuracy (± SD over seeds) | " +
             " | ".join(actions) + " | material accuracy |",
             "|---|---:|" + "---:|" * len(actions) + "---:|"]
    for _, r in frame.iterrows():
        material = _pct(r["material_accuracy"]) if "material_accuracy" in frame.columns \
            else "-"
        spread = f" ± {100 * r['sd']:.1f}" if r["seeds"] > 1 else ""
        lines.append(f"| {methods.label(r['method'])} | {_pct(r['suitability_accuracy'])}"
                     f"{spread} ({int(r['seeds'])} seed{'s' if r['seeds'] > 1 else ''}) | " +
                     " | ".join(_pct(r[f"suitability_{a}"]) for a in actions) +
                     f" | {material} |")
    lines += ["", "Suitability at 0.5 against the action table and each object's known "
              "material, over the 180 (object, action) pairs; material accuracy for the "
              "classifiers (their most probable material)."]
    return "\n".join(lines)


def scans_markdown(results: Path) -> str:
    """The real scans beside the simulated views (median, quartiles in brackets)."""
    summary = scan_summary(_read(results, "scan_statistics.csv"))
    columns = {"points": "points", "middle_over_longest": "middle / longest extent",
               "shortest_over_longest": "shortest / longest", "spacing_over_diagonal":
               "point spacing / diagonal", "noise_over_diagonal": "noise / diagonal",
               "held_share": "share of the object held"}
    lines = ["| clouds | n | " + " | ".join(columns.values()) + " |",
             "|---|---:|" + "---:|" * len(columns)]
    for _, r in summary.iterrows():
        cells = []
        for c in columns:
            if pd.isna(r[c]):
                cells.append("-")
            elif c == "points":
                cells.append(f"{r[c]:.0f} ({r[c + '_q1']:.0f}-{r[c + '_q3']:.0f})")
            else:
                cells.append(f"{r[c]:.3g} ({r[c + '_q1']:.3g}-{r[c + '_q3']:.3g})")
        lines.append(f"| {r['group']} | {int(r['clouds'])} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def details(results: Path) -> str:
    """Every real-object table, for docs/experiments.md."""
    parts = [("The variant for real objects against the goals", goals_table),
             ("Every declared variant", variants_markdown),
             ("What decides the ranking", decomposition_markdown),
             ("The ground truth's materials", ground_truth_markdown),
             ("Material scorers on the real readings", material_markdown),
             ("Real scans beside the simulated views", scans_markdown)]
    out = []
    for title, make in parts:
        out += [f"#### {title}", "", make(results), ""]
    return "\n".join(out)
