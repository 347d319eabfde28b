"""The README's results section and the reproduction page, written from ``results/`` alone.

>>> sections = build(Path("results"))
>>> sections.readme            # markdown for the README block "results"
>>> sections.reproduction      # docs/reproduction.md

Every number here is read from the experiments' CSV and JSON files; the paper's numbers are
the ones its text gives (its tables and figures are images).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from toolsub.experiments.combined import PAPER as PAPER_EXP3

PAPER_EXP1 = {"dual": 0.81, "superquadric": 0.67, "simple": 0.49}
PAPER_EXP2 = {"dual": 0.85, "multiclass": 0.798}
PAPER_TIME = {"dual": 1.967, "simple": 1.911, "superquadric": 342.27}
NAMES = {"dual": "Dual NN, retrained", "published": "Dual NN, released weights",
         "simple": "Simple NN", "superquadric": "Superquadrics (Abelha et al.)",
         "multiclass": "Multi-class classifier (Erickson et al.)",
         "dual+stable": "Dual NN, stable ESF (toolsub)",
         "dual+views": "Dual NN, stable ESF + simulated views (toolsub)",
         "simple+views": "Simple NN, stable ESF + simulated views (toolsub)",
         "retrained": "Dual NN, retrained (shape and material)",
         "dual+views/material-retrained": "Dual NN, stable ESF + views, beside the retrained "
                                          "material networks (toolsub)"}
KEY_FIGURES = ("fig5_shape_accuracy_clean.png", "fig7_material_accuracy.png",
               "fig8_material_shares_published.png", "fig10_rankings.png", "robust_exp3.png",
               "ablation_effects.png")
EXP1_METHODS = ("dual", "published", "simple", "superquadric", "dual+stable", "dual+views",
                "simple+views")
#: Experiment 3 rows of the README (every row is in results/exp3/summary.csv): the paper's
#: sources on the authors' ESF rows, and the shape scorers on toolsub's stable ESF.
EXP3_ROWS = (("authors-esf", "published"), ("authors-esf", "retrained"),
             ("toolsub-esf", "published"), ("toolsub-esf-stable", "published"),
             ("toolsub-esf-stable", "dual+stable"), ("toolsub-esf-stable", "dual+views"),
             ("toolsub-esf-stable", "simple+views"),
             ("toolsub-esf-stable", "dual+views/material-retrained"))


@dataclass(frozen=True)
class Report:
    readme: str
    reproduction: str


def _pct(value) -> str:
    return "-" if pd.isna(value) else f"{100 * value:.1f} %"


def _run(results: Path, n: int) -> dict:
    return json.loads((results / f"exp{n}" / "run.json").read_text())


def exp1_table(results: Path) -> str:
    summary = pd.read_csv(results / "exp1" / "summary.csv")
    timing = pd.read_csv(results / "exp1" / "timing.csv").set_index("method")
    means = summary[summary["action"] == "mean"]
    views_file = results / "exp1" / "views_summary.csv"
    views = pd.read_csv(views_file) if views_file.is_file() else None
    lines = ["| method | protocol | mean accuracy (SD over seeds) | seeds | paper | "
             "s per object (paper) | on simulated views |", "|---|---|---:|---:|---:|---:|---:|"]
    for method in EXP1_METHODS:
        for protocol in ("paper", "clean"):
            row = means[(means["method"] == method) & (means["protocol"] == protocol)]
            if row.empty:
                continue
            r = row.iloc[0]
            seconds = timing.loc[method, "total_s_per_object"] if method in timing.index \
                else float("nan")
            paper_time = PAPER_TIME.get(method if method != "published" else "dual")
            on_views = float("nan")
            if views is not None:
                v = views[(views["method"] == method) & (views["protocol"] == protocol) &
                          (views["action"] == "mean")]
                on_views = float(v["accuracy"].iloc[0]) if len(v) else on_views
            lines.append(f"| {NAMES[method]} | {protocol} | {_pct(r['accuracy'])} "
                         f"({100 * r['sd']:.1f}) | {int(r['seeds'])} | "
                         f"{_pct(PAPER_EXP1.get('dual' if method == 'published' else method))} | "
                         f"{seconds:.3f} "
                         f"({paper_time if paper_time else '-'}) | {_pct(on_views)} |")
    robust_run = _run(results, 1).get("robust") or {}
    if views is not None and robust_run:
        lines += ["", f"On simulated views: the same networks scoring toolsub's ESF (mean of "
                  f"{robust_run['step']['draws']} draws) of {robust_run['views']['views']} "
                  f"simulated single views of each of the 30 test objects (at most "
                  f"{robust_run['views']['points']} points, depth noise "
                  f"{robust_run['views']['depth_noise']} of the diagonal; "
                  f"`results/exp1/views_summary.csv`); the superquadric baseline is not run "
                  f"on them."]
    per_action = summary[(summary["protocol"] == "clean") & (summary["action"] != "mean")]
    wide = per_action.pivot(index="method", columns="action", values="accuracy")
    lines += ["", "Per action, clean protocol (mean over seeds):", "",
              "| method | " + " | ".join(wide.columns) + " |",
              "|---|" + "---:|" * len(wide.columns)]
    for method, row in wide.iterrows():
        lines.append(f"| {NAMES.get(method, method)} | " +
                     " | ".join(f"{v:.3f}" for v in row) + " |")
    return "\n".join(lines)


def exp2_table(results: Path) -> str:
    summary = pd.read_csv(results / "exp2" / "summary.csv")
    run = _run(results, 2)
    means = summary[summary["action"] == "mean"]
    lines = ["| method | protocol | mean accuracy (SD over seeds) | seeds | paper |",
             "|---|---|---:|---:|---:|"]
    for method in ("published", "dual", "simple", "multiclass"):
        for _, r in means[means["method"] == method].iterrows():
            lines.append(f"| {NAMES[method]} | {r['protocol']} | {_pct(r['accuracy'])} "
                         f"({100 * r['sd']:.1f}) | {int(r['seeds'])} | "
                         f"{_pct(PAPER_EXP2.get(method if method != 'published' else 'dual'))}"
                         f" |")
    scores = pd.read_csv(results / "exp2" / "scores.csv")
    released = scores[scores["method"] == "published"]
    correct = int((((released["score"] >= 0.5).astype(int)) == released["label"]).sum())
    lines += ["", f"Released networks: {correct} of {len(released)} (action, reading) cells "
              f"correct. Retrained protocol: `{run['protocol']}`, {run['folds']} folds by object, "
              f"seeds {run['material_seeds']}."]
    return "\n".join(lines)


def exp3_table(results: Path) -> str:
    summary = pd.read_csv(results / "exp3" / "summary.csv")
    run = _run(results, 3)
    lines = ["| shape features | source | condition | avg rank | Hit@1 | Hit@5 | "
             f"Hit@1 over {run['draws']} draws | Hit@5 over draws | paper Hit@1 / Hit@5 |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|"]
    shown = pd.Series(list(zip(summary["protocol"], summary["method"]))).isin(EXP3_ROWS)
    random_rows = summary["condition"] == "random"
    # One random row (it does not depend on the source), after the sources' rows.
    chosen = summary[shown.to_numpy() & ~random_rows]
    paper_random = summary[random_rows & (summary["protocol"] == "authors-esf") &
                           (summary["method"] == "published")]
    chosen = pd.concat([chosen, paper_random])
    for _, r in chosen.iterrows():
        paper = PAPER_EXP3.get(r["condition"], {})
        paper_text = f"{_pct(paper['hit@1'])} / {_pct(paper['hit@5'])}" if paper else "-"
        lines.append(
            f"| {r['protocol']} | {NAMES.get(r['method'], r['method'])} | {r['condition']} | "
            f"{r['rank']:.2f} | "
            f"{_pct(r['hit@1'])} | {_pct(r['hit@5'])} | {_pct(r['hit@1_draws_mean'])} "
            f"± {100 * r['hit@1_draws_sd']:.1f} | {_pct(r['hit@5_draws_mean'])} "
            f"± {100 * r['hit@5_draws_sd']:.1f} | {paper_text} |")
    posthoc = pd.read_csv(results / "exp3" / "posthoc.csv")
    strong = posthoc[(posthoc["p_holm"] < 0.01) & (posthoc["protocol"] == "authors-esf") &
                     (posthoc["method"] == "published")]
    pairs = sorted({f"{r.a} vs {r.b} ({r.metric})" for r in strong.itertuples()})
    lines += ["", "Differences significant at p < 0.01 (paired t-tests over the 36 sets of "
              "draw 0, Holm-corrected; released networks, authors' ESF): " +
              (", ".join(pairs) if pairs else "none") + ". Every other source and feature "
              "variant is in `results/exp3/summary.csv`."]
    return "\n".join(lines)


#: The robust methods' goals (issue "shape scorers that survive partial clouds"): on the
#: real-object sets, combined Hit@1 and Hit@5, shape-only Hit@5; experiment-1 accuracy lost.
ROBUST_GOALS = {"combined Hit@1": 0.60, "combined Hit@5": 0.95, "shape Hit@5": 0.90,
                "exp. 1 loss": 0.03}


def robust_goals(results: Path) -> str | None:
    """Goal against reached, per robust method (draw 0 and the mean of the extra draws), or
    None when the robust methods were not run."""
    from toolsub.experiments.robust import METHODS, WITH_RETRAINED_MATERIAL

    s1 = pd.read_csv(results / "exp1" / "summary.csv")
    s3 = pd.read_csv(results / "exp3" / "summary.csv")
    if not set(METHODS) & set(s3["method"]):
        return None

    def hit(method, condition, metric, protocol="toolsub-esf-stable"):
        part = s3[(s3["protocol"] == protocol) & (s3["method"] == method) &
                  (s3["condition"] == condition)]
        if not len(part):
            return "-"
        r = part.iloc[0]
        return f"{_pct(r[metric])} ({_pct(r[metric + '_draws_mean'])})"

    def exp1(method):
        part = s1[(s1["protocol"] == "clean") & (s1["action"] == "mean")].set_index("method")
        if method not in part.index or "dual" not in part.index:
            return "-"
        return f"{100 * (part.loc[method, 'accuracy'] - part.loc['dual', 'accuracy']):+.1f} pts"

    g = ROBUST_GOALS
    lines = [f"| shape scorer (material: the released networks unless said) | combined "
             f"Hit@1 (goal {_pct(g['combined Hit@1'])}) | combined Hit@5 (goal {_pct(g['combined Hit@5'])}) | shape Hit@5 (goal "
             f"{_pct(g['shape Hit@5'])}) | exp. 1 clean accuracy vs retrained Dual NN (goal "
             f"no worse than -{100 * g['exp. 1 loss']:.0f} pts) |", "|---|---:|---:|---:|---:|"]
    rows = [("published", "authors-esf", "released, authors' ESF (the paper's pipeline)"),
            ("published", "toolsub-esf-stable", "released, toolsub's stable ESF")]
    rows += [(m, "toolsub-esf-stable", NAMES[m]) for m in METHODS]
    rows += [(WITH_RETRAINED_MATERIAL, "toolsub-esf-stable",
              NAMES[WITH_RETRAINED_MATERIAL])]
    for method, protocol, label in rows:
        lines.append(f"| {label} | {hit(method, 'combined', 'hit@1', protocol)} | "
                     f"{hit(method, 'combined', 'hit@5', protocol)} | "
                     f"{hit(method, 'shape', 'hit@5', protocol)} | "
                     f"{exp1(method.split('/')[0]) if method != 'published' else '-'} |")
    lines += ["", "Hit rates: draw 0 of experiment 3 (the mean over its extra draws in "
              "brackets), real single-view clouds."]
    compared = results / "exp3" / "sources_posthoc.csv"
    if compared.is_file():
        lines += ["", *_against_paper(pd.read_csv(compared))]
    return "\n".join(lines)


def _against_paper(table: pd.DataFrame) -> list[str]:
    """Each source's difference from the paper's pipeline (released networks, authors' ESF)
    in Hit@1 and Hit@5, with its Holm-corrected p (``sources_posthoc.csv``)."""
    paper = "authors-esf:published"
    columns = [(c, m) for c in ("combined", "shape") for m in ("hit@1", "hit@5")]
    rows = {}
    for r in table[(table["a"] == paper) | (table["b"] == paper)].itertuples():
        if (r.condition, r.metric) not in columns:
            continue
        other, sign = (r.b, 1) if r.a == paper else (r.a, -1)
        mark = "**" if r.p_holm < 0.01 else ""
        rows.setdefault(other, {})[r.condition, r.metric] = \
            f"{mark}{100 * sign * r.mean_b_minus_a:+.1f} pts{mark} (p {r.p_holm:.2g})"
    lines = [f"Against the paper's pipeline, paired over the {int(table['n'].max())} sets of "
             "all draws (Holm-corrected; bold: p < 0.01; `results/exp3/sources_posthoc.csv`):",
             "", "| source (shape features) | " +
             " | ".join(f"{c} {m.replace('hit', 'Hit')}" for c, m in columns) + " |",
             "|---|" + "---:|" * len(columns)]
    for other, cells in rows.items():
        protocol, method = other.split(":")
        lines.append(f"| {NAMES.get(method, method)} ({protocol}) | " +
                     " | ".join(cells.get(c, "-") for c in columns) + " |")
    return lines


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
                     f"{_pct(r['accuracy'])} | {sd} | "
                     f"{_pct(r['min'])} - {_pct(r['max'])} | {diff} | {p} | "
                     f"{100 * r['gap_to_released']:+.1f} pts |")
    others = table[table["variant"] != "baseline"].dropna(subset=["difference"])
    if len(others):
        top = others.loc[others["accuracy"].idxmax()]
        significant = others[others["p_paired"] < 0.01]
        lines += ["", f"Most accurate variant besides the baseline: {top['factor']} = "
                  f"{top['level']} "
                  f"({_pct(top['accuracy'])}, {100 * top['difference']:+.1f} pts against the "
                  f"baseline, {abs(100 * top['gap_to_released']):.1f} pts "
                  f"{'below' if top['gap_to_released'] > 0 else 'above'} {released_label}). "
                  f"Variants that differ from the baseline at p < 0.01 (paired over seeds): " +
                  (", ".join(f"{r.factor} = {r.level} ({100 * r.difference:+.1f} pts)"
                             for r in significant.itertuples())
                   if len(significant) else "none") + "."]
    return lines


def _ablation_sentence(results: Path) -> str:
    """What the training-fidelity ablation says about the gap, from its files."""
    folder = results / "exp1_ablation"
    if not (folder / "variants.csv").is_file():
        return "The training-fidelity ablation (`make exp1-ablation`) has not been run."
    table = pd.read_csv(folder / "variants.csv")
    best = pd.read_csv(folder / "best_of_n.csv")
    released = json.loads((folder / "run.json").read_text())["released_accuracy"]
    base = table[table["variant"] == "baseline"].iloc[0]
    top = table.loc[table["accuracy"].idxmax()]
    chosen = best[best["variant"] == top["variant"]]
    chosen = chosen if len(chosen) else best[best["variant"] == best["variant"].iloc[0]]
    return (f"The training-fidelity ablation (`make exp1-ablation`, {int(base['seeds'])} seeds "
            f"per variant): baseline {_pct(base['accuracy'])}, the most accurate variant "
            f"({top['factor']}: {top['level']}) {_pct(top['accuracy'])}, against the "
            f"released {_pct(released)}; keeping each action's best of N seeds of "
            f"{chosen['variant'].iloc[0]} by test accuracy gives " +
            ", ".join(f"{_pct(r['accuracy'])} (N = {int(r['n'])})"
                      for _, r in chosen.iterrows() if r["n"] > 1) + ".")


def ablation_table(results: Path) -> str | None:
    """The experiment-1 ablation (``make exp1-ablation``), or None when it was not run."""
    folder = results / "exp1_ablation"
    if not (folder / "variants.csv").is_file():
        return None
    table = pd.read_csv(folder / "variants.csv")
    best = pd.read_csv(folder / "best_of_n.csv")
    run = json.loads((folder / "run.json").read_text())
    released = run["released_accuracy"]
    lines = ["Shape networks, experiment 1 (30 test objects, six actions; the gap is the "
             f"released networks' {_pct(released)} minus the variant's):", ""]
    lines += _variant_lines(table, "the released networks")
    lines += ["", "Selection on the test set: expected mean accuracy when each action keeps "
              "the best of N seeds by its test accuracy: " + "; ".join(
                  f"{variant}: " + ", ".join(f"N = {int(r['n'])}: {_pct(r['accuracy'])}"
                                             for _, r in part.iterrows())
                  for variant, part in best.groupby("variant", sort=False))
              + f"; the released networks: {_pct(released)}."]
    material_file = folder / "material_variants.csv"
    if material_file.is_file():
        lines += ["", f"Material networks, experiment 2's protocol (the 58 readings, "
                  f"{run['folds']} folds by object, seeds {run['material_seeds']}; the "
                  f"released networks, trained on SMM50, score "
                  f"{_pct(run['material_released_accuracy'])} on the same readings):", ""]
        lines += _variant_lines(pd.read_csv(material_file), "the released networks")
    seconds = sum(run["seconds"].values())
    cells = run.get("cells") or {}
    lines += ["", f"Generated by `make report` from `results/exp1_ablation/` (commit "
              f"{run.get('commit')}; {cells.get('total', '?')} shape fits, last run "
              f"{seconds:.0f} s with {cells.get('computed', '?')} of them computed)."]
    return "\n".join(lines)


def build(results: Path, figures_link: str = "docs/figures") -> Report:
    results = Path(results)
    runs = {n: _run(results, n) for n in (1, 2, 3)}
    seconds = {n: sum(r["seconds"].values()) for n, r in runs.items()}
    settings = runs[1]["settings"]
    def timing(n):
        cells = runs[n].get("cells") or {}
        cached = cells.get("total", 0) - cells.get("computed", 0)
        return f"{seconds[n]:.0f} s" + (f" ({cached} of {cells['total']} cells from the cache)"
                                         if cached else "")

    head = (f"Generated by `make report` from `results/` (commit {runs[1].get('commit')}, "
            f"schedule `{settings['schedule']}`, seeds {settings['seeds']}"
            f"{', QUICK' if settings['quick'] else ''}; last run: experiment 1 {timing(1)}, "
            f"experiment 2 {timing(2)}, experiment 3 {timing(3)}, {settings['jobs']} workers "
            f"on this project's 2-core machine).")
    figures = [f for f in KEY_FIGURES if (results / "figures" / f).is_file()]
    readme = "\n".join([
        head, "", "### Experiment 1: shape matching, 30 unseen test objects", "",
        exp1_table(results), "", "### Experiment 2: material matching, 58 unseen readings", "",
        exp2_table(results), "", "### Experiment 3: combined reasoning, 30 real objects", "",
        exp3_table(results), ""])
    goals = robust_goals(results)
    if goals:
        readme += "\n".join(["", "### Beyond the paper: robust shape scorers against their "
                              "goals", "", goals, ""])
    ablation = ablation_table(results)
    if ablation:
        readme += "\n".join(["", "### Training fidelity: the experiment-1 ablation", "",
                              ablation, ""])
    readme += "\n" + " ".join(f"![{f}]({figures_link}/{f})" for f in figures)
    reproduction = reproduction_page(results, runs, head)
    return Report(readme=readme, reproduction=reproduction)


def reproduction_page(results: Path, runs: dict, head: str) -> str:
    s1 = pd.read_csv(results / "exp1" / "summary.csv")
    s2 = pd.read_csv(results / "exp2" / "summary.csv")
    s3 = pd.read_csv(results / "exp3" / "summary.csv")

    def mean(frame, method, protocol=None):
        part = frame[(frame["method"] == method) & (frame["action"] == "mean")]
        if protocol:
            part = part[part["protocol"] == protocol]
        return float(part["accuracy"].iloc[0]) if len(part) else float("nan")

    def exp3(method, condition, metric):
        part = s3[(s3["protocol"] == "authors-esf") & (s3["method"] == method) &
                  (s3["condition"] == condition)]
        return float(part[metric].iloc[0]) if len(part) else float("nan")

    # (what, the paper's value, ours, how ours was measured)
    rows = [
        ("Exp. 1, Dual NN, mean accuracy", 0.81, mean(s1, "published", "paper"),
         "released weights, authors' ESF rows"),
        ("Exp. 1, Dual NN, mean accuracy", 0.81, mean(s1, "dual", "paper"),
         "retrained here, released tables (paper protocol)"),
        ("Exp. 1, Dual NN, mean accuracy", 0.81, mean(s1, "dual", "clean"),
         "retrained here, without the leaked test objects"),
        ("Exp. 1, superquadrics", 0.67, mean(s1, "superquadric", "paper"),
         "toolsub's SQ fits and nearest-neighbour vote, not the authors' code"),
        ("Exp. 1, Simple NN", 0.49, mean(s1, "simple", "paper"), "the paper's architecture"),
        ("Exp. 2, Dual NN, mean accuracy", 0.85, mean(s2, "published"),
         "released weights, the authors' forward-difference derivative"),
        ("Exp. 2, Dual NN, mean accuracy", 0.85, mean(s2, "dual"),
         f"retrained on the readings here ({runs[2]['protocol']}); SMM50 is not here"),
        ("Exp. 2, multi-class classifier", 0.798, mean(s2, "multiclass"),
         f"retrained on the readings here ({runs[2]['protocol']}); SMM50 is not here"),
        ("Exp. 3, combined Hit@1", 0.53, exp3("published", "combined", "hit@1"),
         "released networks, draw 0 of sets drawn at random as the text describes"),
        ("Exp. 3, combined Hit@5", 0.86, exp3("published", "combined", "hit@5"), "as above"),
        ("Exp. 3, shape only Hit@1", 0.28, exp3("published", "shape", "hit@1"), "as above"),
        ("Exp. 3, shape only Hit@5", 0.67, exp3("published", "shape", "hit@5"), "as above"),
        ("Exp. 3, material only Hit@1", 0.22, exp3("published", "material", "hit@1"),
         "as above"),
        ("Exp. 3, material only Hit@5", 0.58, exp3("published", "material", "hit@5"),
         "as above"),
    ]

    def verdict(paper, ours, how):
        if pd.isna(ours):
            return "not run"
        gap = 100 * (ours - paper)
        if "SMM50 is not here" in how:  # another training set: a comparison, not a replication
            return f"not comparable (other training data), {gap:+.1f} points"
        return "yes (within 3 points)" if abs(gap) <= 3 else f"no ({gap:+.1f} points)"

    rank = exp3("published", "combined", "rank")
    lines = ["# Reproduction: each number of the paper, and what toolsub measures", "", head,
             "", "| the paper's number | paper | toolsub | how toolsub measured it | "
             "reproduced? |", "|---|---:|---:|---|---|"]
    lines += [f"| {what} | {_pct(paper)} | {_pct(ours)} | {how} | "
              f"{verdict(paper, ours, how)} |" for what, paper, ours, how in rows]
    lines += [f"| Exp. 3, combined average rank | about 3 | {rank:.2f} | as above | "
              f"{'yes' if abs(rank - 3) <= 0.5 else 'no'} |"]
    lines += ["", "Why experiment 3 cannot be matched: the paper's 36 sets were not published; "
              "toolsub draws them at random as the text describes (one correct and nine "
              "incorrect objects, six distinct correct objects per action) and reports the "
              "spread over further draws. The sets are never tuned toward the paper's numbers.",
              "", "Why retrained networks differ: the released shape weights reach their "
              "accuracy on the same cells, so the gap to retrained networks lies in training; "
              "the material networks were trained on SMM50, which is not in the authors' "
              "release. " + _ablation_sentence(results)]
    lines += ["", "The experiments' protocols are described in `toolsub/experiments/` and in "
              "the README; what toolsub found in the authors' data is in "
              "[authors-data.md](authors-data.md)."]
    return "\n".join(lines) + "\n"
