"""A results page of one results folder, for any data set: what experiments 1-3 measured, as
tables and figures (``python -m toolsub.runs report --out FILE``).

>>> write_results_page(Path("results-mine"), Path("results-mine/report.md"))

``make report`` writes the paper's comparison into the README and docs/; this page is for a run
on a data set of one's own (or a second look at any run): per experiment its mean accuracy per
method and protocol with the spread over seeds, the accuracy per action (in the data set's
order), experiment 3's ranks and hits per condition with the spread over the extra draws, and
a figure of each beside the page (``<stem>_exp1.png``, ...). It compares with no paper number,
and reads only the results' CSV and JSON files; an experiment that has not been run is named as
such.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from toolsub.errors import ToolsubError
from toolsub.experiments import methods
from toolsub.experiments.exp3_sets import PAPER_CONDITIONS
from toolsub.io.files import write_atomically
from toolsub.machine import machine_summary
from toolsub.markdown import percent, table_head
from toolsub.results import RUN_RECORD, SUMMARY, run_file

ACCURACY_EXPERIMENTS = {"exp1": "Experiment 1: shape matching on the test objects",
                        "exp2": "Experiment 2: material matching on the test readings"}
EXP3_TITLE = "Experiment 3: combined reasoning on the real objects"


def _run(results: Path, name: str) -> dict | None:
    path = run_file(results, name, RUN_RECORD)
    return json.loads(path.read_text()) if path.is_file() else None


def header(results: Path) -> list[str]:
    """Where the results come from: data folder, commit, settings, machine."""
    runs = {n: r for n in ("exp1", "exp2", "exp3") if (r := _run(results, n))}
    if not runs:
        raise ToolsubError(f"{results}: no results of experiments 1-3 (no exp*/run.json): run "
                           f"them first")
    first = next(iter(runs.values()))
    settings = first.get("settings", {})
    data = next((r["data"] for r in runs.values() if r.get("data")), "?")
    return [f"# Results in `{results}`", "",
            f"Data folder `{data}`; commit {first.get('commit')}; schedule "
            f"`{settings.get('schedule')}`, seeds {settings.get('seeds')}"
            f"{', QUICK' if settings.get('quick') else ''}; computed on "
            f"{machine_summary(first.get('machine') or {})}. Written by `python -m "
            f"toolsub.experiments report --out` from the results files.", ""]


def accuracy_section(results: Path, name: str, figure: Path | None) -> list[str]:
    """One accuracy experiment: mean per method and protocol, then per action."""
    path = run_file(results, name, SUMMARY)
    if not path.is_file():
        return [f"## {ACCURACY_EXPERIMENTS[name]}", "", f"Not run (`make {name}`).", ""]
    summary = pd.read_csv(path)
    means = summary[summary["action"] == "mean"]
    lines = [f"## {ACCURACY_EXPERIMENTS[name]}", "",
             "| method | protocol | mean accuracy (SD over seeds) | seeds |",
             "|---|---|---:|---:|"]
    for r in means.itertuples():
        lines.append(f"| {methods.label(r.method)} | {r.protocol} | {percent(r.accuracy)} "
                     f"({100 * r.sd:.1f}) | {int(r.seeds)} |")
    per_action = summary[summary["action"] != "mean"]
    actions = list(dict.fromkeys(per_action["action"]))   # the data set's order, as written
    wide = per_action.pivot_table(index=["method", "protocol"], columns="action",
                                  values="accuracy")[actions]
    lines += ["", "Accuracy per action (mean over seeds):", "",
              *table_head(["method", "protocol"], actions)]
    for (method, protocol), row in wide.iterrows():
        lines.append(f"| {methods.label(method)} | {protocol} | " +
                     " | ".join(percent(v) for v in row) + " |")
    if figure is not None:
        _accuracy_figure(wide, ACCURACY_EXPERIMENTS[name], figure)
        lines += ["", f"![{name}]({figure.name})"]
    return lines + [""]


def exp3_section(results: Path, figure: Path | None) -> list[str]:
    """Experiment 3: rank and hits per feature variant, source and the paper's conditions."""
    path = run_file(results, "exp3", SUMMARY)
    if not path.is_file():
        return [f"## {EXP3_TITLE}", "", "Not run (`make exp3`).", ""]
    summary = pd.read_csv(path)
    summary = summary[summary["condition"].isin(PAPER_CONDITIONS)]
    run = _run(results, "exp3") or {}
    plan = run.get("set_plan")
    lines = [f"## {EXP3_TITLE}", "",
             (f"{plan[0]} sets per action of {plan[1]} objects, one correct" if plan else
              "Sets") + f" (draw 0: {run.get('sets')}); {run.get('draws')} extra draws give "
             f"the spread.", "",
             "| shape features | source | condition | avg rank | Hit@1 | Hit@5 | "
             "Hit@1 over draws |", "|---|---|---|---:|---:|---:|---:|"]
    for _, r in summary.iterrows():
        spread = percent(r["hit@1_draws_mean"]) + \
            ("" if pd.isna(r["hit@1_draws_sd"]) else f" ± {100 * r['hit@1_draws_sd']:.1f}")
        lines.append(f"| {r['features']} | {methods.source_label(r['method'])} | "
                     f"{r['condition']} | {r['rank']:.2f} | {percent(r['hit@1'])} | "
                     f"{percent(r['hit@5'])} | {spread} |")
    if figure is not None:
        _exp3_figure(summary, figure)
        lines += ["", f"![exp3]({figure.name})"]
    return lines + [""]


def write_results_page(results: Path, out: Path) -> Path:
    """Write the page for ``results`` to ``out`` (markdown) and its figures beside it."""
    results, out = Path(results), Path(out)
    lines = header(results)
    stem = out.with_suffix("")
    for name in ACCURACY_EXPERIMENTS:
        lines += accuracy_section(results, name, Path(f"{stem}_{name}.png"))
    lines += exp3_section(results, Path(f"{stem}_exp3.png"))
    write_atomically(out, ("\n".join(lines) + "\n").encode())
    return out


def _accuracy_figure(wide: pd.DataFrame, title: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.8 + 1.2 * len(wide.columns), 3.4))
    width = 0.8 / max(1, len(wide))
    for i, ((method, protocol), row) in enumerate(wide.iterrows()):
        ax.bar([j + i * width for j in range(len(row))], row.to_numpy(), width,
               label=f"{methods.label(method)} ({protocol})", color=methods.colour(method),
               alpha=1.0 if protocol != "paper" else 0.55)
    ax.set_xticks([j + 0.4 - width / 2 for j in range(len(wide.columns))], wide.columns)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("accuracy")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    _save(fig, path)


def _exp3_figure(summary: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(dict.fromkeys(zip(summary["features"], summary["method"])))
    fig, ax = plt.subplots(figsize=(3.5 + 2.4 * len(rows), 3.4))
    width = 0.8 / len(PAPER_CONDITIONS)
    for i, condition in enumerate(PAPER_CONDITIONS):
        part = summary[summary["condition"] == condition].set_index(["features", "method"])
        ax.bar([j + i * width for j in range(len(rows))],
               [part["hit@1"].get(row, float("nan")) for row in rows], width, label=condition)
    ax.set_xticks([j + 0.4 - width / 2 for j in range(len(rows))],
                  [f"{methods.source_label(m).replace(' (', chr(10) + '(')}\n{f}"
                   for f, m in rows], fontsize=7)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("Hit@1 (draw 0)")
    ax.set_title(EXP3_TITLE, fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    _save(fig, path)


def _save(fig, path: Path) -> None:
    import io

    buffer = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buffer, format="png", dpi=110)
    write_atomically(path, buffer.getvalue())
    import matplotlib.pyplot as plt

    plt.close(fig)
