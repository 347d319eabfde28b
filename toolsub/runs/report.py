"""The README's results section and the reproduction page, written from ``results/`` alone.

>>> sections = build(Path("results"))
>>> sections.readme            # markdown for the README block "results"
>>> sections.reproduction      # docs/reproduction.md

Every number here is read from the experiments' CSV and JSON files; the paper's numbers are
the ones its text gives (its tables and figures are images). The paper's experiments make the
report; each study beyond the paper (:mod:`toolsub.runs.studies`: a report module with ``TITLE``,
``TARGET``, ``available``, ``headline_rows``, ``headline_after`` and ``details``) adds its rows
and its section where its results exist. The header says on which machine (CPU, BLAS kernel,
TensorFlow build) the results were computed, and whether that is another machine than this
one: each machine is reproducible, two machines need not be (docs/reproduction.md).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from toolsub.errors import ToolsubError
from toolsub.experiments import methods
from toolsub.experiments.exp3 import exp3_rows, paper_pipeline
from toolsub.experiments.exp3_sets import PAPER_CONDITIONS
from toolsub.io.files import write_atomically
from toolsub.machine import machine_differences, machine_record, machine_summary
from toolsub.markdown import percent, table_head
from toolsub.metrics import grade
from toolsub.experiments.headline import accuracy_rows, paper_value
from toolsub.paper import paper_number
from toolsub.runs.studies import STUDIES, reports
from toolsub.results import (RUN_RECORD, SUMMARY, figures_folder, read_run, read_table, run_file,
                             run_folder)

NAMES = methods.label
#: The paper's figures among the README's key figures (each study adds its ``FIGURES``).
PAPER_FIGURES = ("fig5_shape_accuracy_clean.png", "fig7_material_accuracy.png",
                 "fig8_material_shares_published.png", "fig10_rankings.png")
#: The paper's experiments' folders under results/, and the make target that writes each.
EXPERIMENTS = {"exp1": "make exp1", "exp2": "make exp2", "exp3": "make exp3"}


def study_reports() -> list:
    """The studies' report modules (:mod:`toolsub.runs.studies`), in the docs' order."""
    return list(reports().values())


def key_figures() -> tuple[str, ...]:
    """The README's figures: the paper's, then each study's, as ``make figures`` draws them."""
    return PAPER_FIGURES + tuple(f for study in study_reports()
                                 for f in getattr(study, "FIGURES", ()))


def current_codes() -> dict[str, str]:
    """The code fingerprint of each experiment's and study's driver as the code stands now."""
    from toolsub.experiments import exp1, exp2, exp3

    codes = {name: module.CODE.driver() for name, module in
             (("exp1", exp1), ("exp2", exp2), ("exp3", exp3))}
    for entry in STUDIES:
        codes[entry.folder] = entry.driver().CODE.driver()
    return codes


def check_results(results: Path, required=("exp1", "exp2", "exp3")) -> None:
    """Refuse results that the code beside them did not make, or experiment-3 results built
    on other experiment-1 or -2 runs than those in ``results``: a ToolsubError says which
    experiments to recompute."""
    codes = current_codes()
    stale = []
    targets = {**EXPERIMENTS, **{folder: module.TARGET for folder, module in reports().items()}}
    for name, target in targets.items():
        path = run_file(results, name, RUN_RECORD)
        if not path.is_file():
            if name in required:
                stale.append(f"{name} (no run.json: run `{target}`)")
            continue
        run = json.loads(path.read_text())
        if run.get("code") != codes[name]:
            stale.append(f"{name} (made by code {run.get('code')} at commit "
                         f"{run.get('commit')}; the code is now {codes[name]}: run `{target}`)")
    # Experiment 3 and every study that read experiment 1's and 2's models (its run.json
    # records their code as ``inputs_code``).
    for reader, target in targets.items():
        reader_run = run_file(results, reader, RUN_RECORD)
        if not reader_run.is_file():
            continue
        inputs = json.loads(reader_run.read_text()).get("inputs_code")
        if inputs is None:
            continue
        for name in ("exp1", "exp2"):
            run = run_file(results, name, RUN_RECORD)
            if run.is_file() and inputs.get(name) != json.loads(run.read_text()).get("code"):
                stale.append(f"{reader} (read the models of another {name} run: run "
                             f"`{target}`)")
    if stale:
        raise ToolsubError(f"{results}: results of other code; recompute: " + "; ".join(stale))


@dataclass(frozen=True)
class Report:
    """``readme``: the README's short results block; ``details``: every table, for
    docs/experiments.md; ``reproduction``: docs/reproduction.md."""

    readme: str
    details: str
    reproduction: str


def _run(results: Path, n: int) -> dict:
    return read_run(results, f"exp{n}")


def exp1_table(results: Path) -> str:
    summary = read_table(results, "exp1")
    timing = read_table(results, "exp1", "timing.csv").set_index("method")
    means = summary[summary["action"] == "mean"]
    lines = ["| method | protocol | mean accuracy (SD over seeds) | seeds | paper | "
             "s per object (paper) |", "|---|---|---:|---:|---:|---:|"]
    for method in [m.name for m in methods.for_experiment("exp1")]:
        for protocol in ("paper", "clean"):
            row = means[(means["method"] == method) & (means["protocol"] == protocol)]
            if row.empty:
                continue
            r = row.iloc[0]
            seconds = timing.loc[method, "total_s_per_object"] if method in timing.index \
                else float("nan")
            paper_time = paper_value("exp1", method, "seconds_per_object")
            lines.append(f"| {NAMES(method)} | {protocol} | {percent(r['accuracy'])} "
                         f"({100 * r['sd']:.1f}) | {int(r['seeds'])} | "
                         f"{percent(paper_value('exp1', method))} | "
                         f"{seconds:.3f} ({paper_time if paper_time else '-'}) |")
    run = _run(results, 1)
    if run.get("superquadric_fits_stored") is not None:
        lines += ["", f"Superquadric fits: {run['superquadric_fits_stored']} clouds read from "
                  f"the committed fits (`toolsub/resources/superquadric_fits.csv`, the same on "
                  f"every machine), the others fitted; the seconds per object are fits of the "
                  f"30 test clouds made in this run."]
    per_action = summary[(summary["protocol"] == "clean") & (summary["action"] != "mean")]
    wide = per_action.pivot(index="method", columns="action", values="accuracy")
    lines += ["", "Per action, clean protocol (mean over seeds):", "",
              *table_head(["method"], list(wide.columns))]
    for method, row in wide.iterrows():
        lines.append(f"| {NAMES(method)} | " +
                     " | ".join(f"{v:.3f}" for v in row) + " |")
    return "\n".join(lines)


def exp2_table(results: Path) -> str:
    summary = read_table(results, "exp2")
    run = _run(results, 2)
    means = summary[summary["action"] == "mean"]
    lines = ["| method | protocol | mean accuracy (SD over seeds) | seeds | paper |",
             "|---|---|---:|---:|---:|"]
    for method in [m.name for m in methods.for_experiment("exp2")]:
        for _, r in means[means["method"] == method].iterrows():
            lines.append(f"| {NAMES(method)} | {r['protocol']} | {percent(r['accuracy'])} "
                         f"({100 * r['sd']:.1f}) | {int(r['seeds'])} | "
                         f"{percent(paper_value('exp2', method))} |")
    scores = read_table(results, "exp2", "scores.csv")
    released = scores[scores["method"].isin([m.name for m in methods.for_experiment("exp2")
                                             if m.released])]
    correct = int((grade(released["score"]).astype(int) == released["label"]).sum())
    lines += ["", f"Released networks: {correct} of {len(released)} (action, reading) cells "
              f"correct. Retrained protocol: `{run['protocol']}`, {run['folds']} folds by object, "
              f"seeds {run['material_seeds']}."]
    return "\n".join(lines)


def exp3_table(results: Path) -> str:
    summary = read_table(results, "exp3")
    run = _run(results, 3)
    lines = ["| shape features | source | condition | avg rank | Hit@1 | Hit@5 | "
             f"Hit@1 over {run['draws']} draws | Hit@5 over draws | paper Hit@1 / Hit@5 |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|"]
    rows = exp3_rows()
    order = {row: i for i, row in enumerate(rows)}
    summary = summary[summary["condition"].isin(PAPER_CONDITIONS)]  # the others: below
    keyed = pd.Series(list(zip(summary["features"], summary["method"])), index=summary.index)
    random_rows = summary["condition"] == "random"
    # One random row (it does not depend on the source), after the sources' rows.
    chosen = summary[keyed.isin(rows) & ~random_rows].assign(
        _order=lambda f: [order[(p, m)] for p, m in zip(f["features"], f["method"])])
    chosen = chosen.sort_values("_order", kind="stable")
    features, paper_source = paper_pipeline()
    paper_random = summary[random_rows & (summary["features"] == features) &
                           (summary["method"] == paper_source)]
    chosen = pd.concat([chosen, paper_random])
    for _, r in chosen.iterrows():
        hit1, hit5 = (paper_number("exp3", r["condition"], m) for m in ("hit@1", "hit@5"))
        paper_text = f"{percent(hit1)} / {percent(hit5)}" if hit1 is not None else "-"
        lines.append(
            f"| {r['features']} | {methods.source_label(r['method'])} | {r['condition']} | "
            f"{r['rank']:.2f} | "
            f"{percent(r['hit@1'])} | {percent(r['hit@5'])} | {percent(r['hit@1_draws_mean'])} "
            f"± {100 * r['hit@1_draws_sd']:.1f} | {percent(r['hit@5_draws_mean'])} "
            f"± {100 * r['hit@5_draws_sd']:.1f} | {paper_text} |")
    posthoc = read_table(results, "exp3", "posthoc.csv")
    strong = posthoc[(posthoc["p_holm"] < 0.01) & (posthoc["features"] == features) &
                     (posthoc["method"] == paper_source)]
    pairs = sorted({f"{r.a} vs {r.b} ({r.metric})" for r in strong.itertuples()})
    lines += ["", "Differences significant at p < 0.01 (paired t-tests over the 36 sets of "
              "draw 0, Holm-corrected; released networks, authors' ESF): " +
              (", ".join(pairs) if pairs else "none") + ". Every other source and feature "
              "variant is in `results/exp3/summary.csv`."]
    return "\n".join(lines)


def build(results: Path, figures_link: str = "docs/figures", check: bool = True) -> Report:
    """The README block and the reproduction page from ``results`` (refused, unless
    ``check=False``, when the results were made by other code than this)."""
    results = Path(results)
    if check:
        check_results(results)
    runs = {n: _run(results, n) for n in (1, 2, 3)}
    seconds = {n: sum(r["seconds"].values()) for n, r in runs.items()}
    settings = runs[1]["settings"]
    def timing(n):
        """What experiment ``n``'s results cost: the run that computed its cells (a rerun
        served from the cache keeps its record), and the last run."""
        run = runs[n]
        cells, by = run.get("cells") or {}, run.get("computed_by")
        last = f"{seconds[n]:.0f} s"
        if not cells.get("total"):
            return last
        if by is None:
            return f"{last}, all {cells['total']} cells from the cache"
        if by.get("commit") == run.get("commit") and by.get("cells") == cells.get("computed"):
            return f"{last}, {by['cells']} of {cells['total']} cells computed"
        return (f"{by['seconds']:.0f} s computing {by['cells']} of {cells['total']} cells at "
                f"commit {str(by['commit'])[:12]}; last run {last}, from the cache")

    head = (f"Generated by `make report` from `results/` (commit {runs[1].get('commit')}, "
            f"schedule `{settings['schedule']}`, seeds {settings['seeds']}"
            f"{', QUICK' if settings['quick'] else ''}; experiment 1: {timing(1)}; "
            f"experiment 2: {timing(2)}; experiment 3: {timing(3)}; {settings['jobs']} workers). "
            f"{machine_sentence(runs)}")
    figures = [f for f in key_figures() if (figures_folder(results) / f).is_file()]
    details = "\n".join([
        head, "", "### Experiment 1: shape matching, 30 unseen test objects", "",
        exp1_table(results), "", "### Experiment 2: material matching, 58 unseen readings", "",
        exp2_table(results), "", "### Experiment 3: combined reasoning, 30 real objects", "",
        exp3_table(results), ""])
    for study in study_reports():
        if study.available(results):
            details += "\n".join(["", f"### {study.TITLE}", "", study.details(results), ""])
        else:
            details += "\n".join(["", f"### {study.TITLE}", "", f"Not run: `{study.TARGET}`.",
                                   ""])
    pictures = " ".join(f"![{f}]({figures_link}/{f})" for f in figures)
    readme = "\n".join([head, "", headline(results), "", pictures])
    details = details + "\n" + " ".join(f"![{f}](figures/{f})" for f in figures)
    # The docs pages sit beside reproduction.md; the README one folder up.
    beside = head.replace("(docs/reproduction.md#machines)", "(reproduction.md#machines)")
    details = details.replace(head, beside, 1)
    return Report(readme=readme, details=details,
                  reproduction=reproduction_page(results, beside))


def machine_sentence(runs: dict) -> str:
    """Where the results were computed (experiment 1's machine record), and whether the other
    runs or this machine differ from it in what can move a number."""
    record = runs[1].get("machine") or {}
    text = f"Computed on {machine_summary(record)}"
    others = [f"experiment {n}" for n, run in runs.items()
              if n != 1 and machine_differences(record, run.get("machine") or {})]
    if others:
        text += f" ({', '.join(others)} on another machine)"
    here = machine_differences(record, machine_record())
    text += "; this report was written on another machine (" + "; ".join(here) + ")" if here \
        else ""
    return text + ". Which numbers can move from one machine to another: " \
        "[docs/reproduction.md](docs/reproduction.md#machines)."


def headline(results: Path) -> str:
    """The README's results at a glance: every paper method's mean accuracy in experiments 1
    and 2, experiment 3's hit rates (mean over the extra draws) for the paper's pipeline, the
    paper's number beside each; then the rows of each study that has been run."""
    s1 = read_table(results, "exp1")
    s2 = read_table(results, "exp2")
    s3 = read_table(results, "exp3")
    lines = ["| experiment | method or source | measure | toolsub | paper |",
             "|---|---|---|---:|---:|"]
    for experiment, summary in (("exp1", s1), ("exp2", s2)):
        lines += accuracy_rows(summary, experiment, methods.for_experiment(experiment))
    features, paper_source = paper_pipeline()
    for condition in ("combined", "shape"):
        part = s3[(s3["features"] == features) & (s3["method"] == paper_source) &
                  (s3["condition"] == condition)]
        if not len(part):
            continue
        r = part.iloc[0]
        paper = (paper_number("exp3", condition, "hit@1"),
                 paper_number("exp3", condition, "hit@5"))
        lines.append(f"| 3 | {methods.source_label(paper_source)} [{features}; the paper's "
                     f"pipeline] | {condition} Hit@1 / Hit@5 (mean of {int(r['draws'])} draws) | "
                     f"{percent(r['hit@1_draws_mean'])} / {percent(r['hit@5_draws_mean'])} | "
                     f"{percent(paper[0])} / {percent(paper[1])} |")
    after = []
    for study in study_reports():
        if study.available(results):
            lines += study.headline_rows(results)
            after += study.headline_after(results)
    lines += after
    lines += ["", "Every table, the statistics and the ablation: "
              "[docs/experiments.md](docs/experiments.md); each number of the paper against "
              "toolsub's: [docs/reproduction.md](docs/reproduction.md)."]
    return "\n".join(lines)


#: How toolsub measured a paper's number, per protocol of the results files.
PROTOCOL_NOTES = {
    "paper": "the released training tables (the paper's protocol)",
    "clean": "without the experiment-1 test objects that the released tables leak into training",
    "released": "the released weights, the authors' forward-difference derivative",
    "pooled-kfold": "retrained on the readings here, folds by object; SMM50 is not here",
}


def reproduction_rows(results: Path) -> list[tuple[str, float, float, str]]:
    """(what, the paper's value, toolsub's, how toolsub measured it) for every number of the
    paper's file, measured by every method of the registry that stands for it."""
    from toolsub.paper import paper_names, paper_numbers

    summaries = {n: read_table(results, f"exp{n[-1]}")
                 for n in ("exp1", "exp2", "exp3")}
    paper_source = methods.paper_source()
    rows = []
    for (experiment, what, metric), value in paper_numbers().items():
        if metric == "seconds_per_object":
            continue
        summary = summaries[experiment]
        if experiment == "exp3":
            part = summary[(summary["features"] == paper_pipeline()[0]) &
                           (summary["method"] == paper_source.name) &
                           (summary["condition"] == what)]
            if len(part):
                rows.append((f"Exp. 3, {paper_names()['exp3', what]} "
                             f"{metric.replace('hit', 'Hit')}", value,
                             float(part[metric].iloc[0]), f"{paper_source.label}, authors' "
                             f"ESF, draw 0 of sets drawn at random as the text describes"))
            continue
        for method in methods.for_experiment(experiment):
            if method.paper_key() != what:
                continue
            means = summary[(summary["method"] == method.name) & (summary["action"] == "mean")]
            for _, r in means.iterrows():
                rows.append((f"Exp. {experiment[-1]}, {paper_names()[experiment, what]}, "
                             f"mean accuracy", value,
                             float(r["accuracy"]), f"{method.label}: "
                             f"{PROTOCOL_NOTES.get(r['protocol'], r['protocol'])}"))
    return rows


def reproduction_page(results: Path, head: str) -> str:
    def verdict(paper, ours, how, metric_is_rank=False):
        if pd.isna(ours):
            return "not run"
        if metric_is_rank:
            return "yes" if abs(ours - paper) <= 0.5 else f"no ({ours - paper:+.2f})"
        gap = 100 * (ours - paper)
        if "SMM50 is not here" in how:  # another training set: a comparison, not a replication
            return f"not comparable (other training data), {gap:+.1f} points"
        return "yes (within 3 points)" if abs(gap) <= 3 else f"no ({gap:+.1f} points)"

    lines = ["# Reproduction: each number of the paper, and what toolsub measures", "", head,
             "", "| the paper's number | paper | toolsub | how toolsub measured it | "
             "reproduced? |", "|---|---:|---:|---|---|"]
    for what, paper, ours, how in reproduction_rows(results):
        rank = "rank" in what
        shown = (f"{paper:.2f}", f"{ours:.2f}") if rank else (percent(paper), percent(ours))
        lines.append(f"| {what} | {shown[0]} | {shown[1]} | {how} | "
                     f"{verdict(paper, ours, how, rank)} |")
    lines += ["", "Why experiment 3 cannot be matched: the paper's 36 sets were not published; "
              "toolsub draws them at random as the text describes (one correct and nine "
              "incorrect objects, six distinct correct objects per action) and reports the "
              "spread over further draws. The sets are never tuned toward the paper's numbers.",
              "", "Why retrained networks differ: the released shape weights reach their "
              "accuracy on the same cells, so the gap to retrained networks lies in training; "
              "the material networks were trained on SMM50, which is not in the authors' "
              "release. " + " ".join(study.reproduction_note(results) for study in
                                     study_reports() if hasattr(study, "reproduction_note"))]
    lines += ["", *machines_section(results)]
    lines += ["", "The experiments' protocols are described in `toolsub/experiments/` and in "
              "[experiments.md](experiments.md); what toolsub found in the authors' data is in "
              "[authors-data.md](authors-data.md)."]
    return "\n".join(lines) + "\n"


#: Numbers measured on two machines (a data file with its provenance).
MACHINE_DIFFERENCES = "machine_differences.csv"


def _current(results: Path, row: dict) -> float:
    """This run's value of a row of :data:`MACHINE_DIFFERENCES` (NaN where not run)."""
    # The study column names a study by its target (real-objects), its folder with "_".
    folder = run_folder(results, row["study"].replace("-", "_") if row["study"]
                        else row["experiment"])
    if row["experiment"] == "exp3":
        path = folder / SUMMARY
        if not path.is_file():
            return float("nan")
        frame = pd.read_csv(path)
        part = frame[(frame["method"] == row["method"]) & (frame["condition"] == row["protocol"])
                     & (frame["features"] == "toolsub-esf-stable")]
        return float(part[f"{row['measure']}_draws_mean"].iloc[0]) if len(part) else float("nan")
    path = folder / SUMMARY
    if row["study"]:  # a study's own experiment-1 and -2 runs
        path = folder / ("shape" if row["experiment"] == "exp1" else "material") / SUMMARY
    if not path.is_file():
        return float("nan")
    frame = pd.read_csv(path)
    part = frame[(frame["method"] == row["method"]) & (frame["protocol"] == row["protocol"]) &
                 (frame["action"] == "mean")]
    return float(part["accuracy"].iloc[0]) if len(part) else float("nan")


def stored_fits_machine() -> str:
    """Where the committed superquadric fits were made (their file's header says)."""
    from importlib import resources

    from toolsub.experiments.shape_features import SQ_STORE

    for line in resources.files("toolsub.resources").joinpath(SQ_STORE).read_text().splitlines():
        if line.startswith("# Made on "):
            return "made on " + line.removeprefix("# Made on ").rstrip(".")
        if not line.startswith("#"):
            break
    return "where they were made is not recorded"


def machines_section(results: Path) -> list[str]:
    """Where each run was computed, which numbers are the same on every machine and which can
    move, and the differences measured so far beside this run's values."""
    from importlib import resources

    from toolsub.io.text import read_commented_csv

    lines = ["## Machines", "",
             "Each machine is reproducible: the same seed gives the same results file, and a "
             "cell recomputed in a new process is byte-identical. Two machines need not be: "
             "BLAS kernels and TensorFlow's CPU kernels are chosen by the processor's "
             "instruction sets, and a fit that iterates (a network's training with early "
             "stopping, a least-squares fit) amplifies differences in the last bits. "
             "`run.json` records each run's machine; these results were computed on:", ""]
    for name in (*EXPERIMENTS, *(entry.folder for entry in STUDIES)):
        path = run_file(results, name, RUN_RECORD)
        if path.is_file():
            record = json.loads(path.read_text()).get("machine") or {}
            lines.append(f"- `{name}`: {machine_summary(record)}")
    lines += ["", "The same on every x86-64 machine: the released networks' rows (scored in "
              "numpy from the converted weights), everything computed on the authors' ESF "
              "rows without training, toolsub's ESF (the C++ extension draws its point "
              "triples from its own seeded generator), and, as far as measured, the "
              "superquadric baseline (its fits are committed, keyed by each cloud's content; "
              "what remains is a nearest-neighbour vote on standardised parameters). "
              "Can move: every retrained network's row (TensorFlow), and the studies' rows "
              "whose features pass through floating-point linear algebra (simulated views, "
              "descriptor blocks, FPFH). Differences measured so far:", "",
              "| row | README at 14bb8e5 (machine not recorded) | AMD EPYC, OpenBLAS Haswell "
              "(b1b091e) | this run |", "|---|---:|---:|---:|"]
    rows = read_commented_csv(resources.files("toolsub.resources").joinpath(
        MACHINE_DIFFERENCES).read_text())
    for row in rows:
        what = (f"{row['experiment']}{' (' + row['study'] + ')' if row['study'] else ''}: "
                f"{methods.label(row['method'])}, {row['protocol']}, {row['measure']}")
        lines.append(f"| {what} | {percent(float(row['machine_a']))} | "
                     f"{percent(float(row['machine_b']))} | {percent(_current(results, row))} |")
    lines += ["", "The superquadric row moved with the machine until its fits were committed "
              f"({stored_fits_machine()}); it now reads the same everywhere."]
    for study in study_reports():
        note = study.machine_note(results) if hasattr(study, "machine_note") else ""
        lines[-1] += f" {note}" if note else ""
    return lines


def fill_block(path: Path, body: str, name: str = "results") -> None:
    """Replace what stands between ``<!-- results -->`` and ``<!-- /results -->`` (or the
    block called ``name``) in ``path`` with ``body``."""
    import re

    start, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    text = path.read_text(encoding="utf-8")
    pattern = re.compile(re.escape(start) + ".*?" + re.escape(end), re.S)
    if not pattern.search(text):
        raise ToolsubError(f"{path} has no {start} ... {end} block to fill")
    write_atomically(path, pattern.sub(lambda _: f"{start}\n{body}\n{end}", text).encode())


def write_report(results: Path, root: Path = Path(".")) -> None:
    """Fill the results blocks of the README and docs/experiments.md, and write
    docs/reproduction.md, under ``root``."""
    report = build(results)
    root = Path(root)
    fill_block(root / "README.md", report.readme)
    fill_block(root / "docs" / "experiments.md", report.details)
    write_atomically(root / "docs" / "reproduction.md", report.reproduction.encode())
    filled = [root / "README.md", root / "docs" / "experiments.md"]
    for study in study_reports():
        if hasattr(study, "doc_blocks") and study.available(results):
            for page, block, text in study.doc_blocks(results):
                fill_block(root / "docs" / page, text, name=block)
                filled.append(root / "docs" / page)
    print(f"rewrote the results blocks of {', '.join(map(str, dict.fromkeys(filled)))}, and "
          f"{root / 'docs' / 'reproduction.md'}")


def main(argv=None) -> None:
    """``python -m toolsub.runs report [--root DIR]`` (``make report``)."""
    import argparse

    from toolsub.experiments.settings import Settings

    parser = argparse.ArgumentParser(prog="python -m toolsub.runs report",
                                     description="write the README results block and "
                                                 "docs/reproduction.md from results/")
    parser.add_argument("--root", default=".", help="the repository root (default: here)")
    parser.add_argument("--out", type=Path,
                        help="instead, write a results page of RESULTS (any data set: tables "
                             "and figures, no paper numbers) to this markdown file")
    args = parser.parse_args(argv)
    results = Settings.from_env().results
    if args.out is not None:
        from toolsub.runs.results_page import write_results_page

        print(f"wrote {write_results_page(results, args.out)}")
        return
    write_report(results, Path(args.root))
