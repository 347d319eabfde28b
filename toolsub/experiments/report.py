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

from toolsub.errors import ToolsubError
from toolsub.experiments import methods, real_report
from toolsub.experiments.combined import PAPER_CONDITIONS
from toolsub.io.files import write_atomically
from toolsub.metrics import grade
from toolsub.paper import paper_number

NAMES = methods.label
KEY_FIGURES = ("fig5_shape_accuracy_clean.png", "fig7_material_accuracy.png",
               "fig8_material_shares_published.png", "fig10_rankings.png", "robust_exp3.png",
               "real_scans.png", "real_criterion.png", "real_decomposition.png",
               "ablation_effects.png")
#: The experiments' folders under results/, and the make target that writes each.
EXPERIMENTS = {"exp1": "make exp1", "exp2": "make exp2", "exp3": "make exp3",
               "exp1_ablation": "make exp1-ablation"}


def _paper(experiment: str, method: str, metric: str = "accuracy") -> float | None:
    return paper_number(experiment, methods.get(method).paper_key(), metric) \
        if method in {m.name for m in methods.all_methods()} else None


def exp3_rows() -> list[tuple[str, str]]:
    """(shape features, source) rows of the README's experiment-3 table: each source on the
    features its shape scorer was trained on, and the paper's source on toolsub's ESF too."""
    from toolsub.experiments.exp3 import source_features

    paper = methods.paper_source().name
    rows = []
    for source in methods.sources():
        rows.append((source_features(source), source.name))
        if source.name == paper:
            rows += [("toolsub-esf", paper), ("toolsub-esf-stable", paper)]
    return sorted(set(rows), key=lambda r: (r[0] != "authors-esf", r[0], rows.index(r)))


def current_codes() -> dict[str, str]:
    """The code fingerprint of each experiment's driver as the code stands now."""
    from toolsub.experiments import exp1, exp1_ablation, exp2, exp3

    return {name: module.CODE.driver() for name, module in
            (("exp1", exp1), ("exp2", exp2), ("exp3", exp3), ("exp1_ablation", exp1_ablation))}


def check_results(results: Path, required=("exp1", "exp2", "exp3")) -> None:
    """Refuse results that the code beside them did not make, or experiment-3 results built
    on other experiment-1 or -2 runs than those in ``results``: a ToolsubError says which
    experiments to recompute."""
    codes = current_codes()
    stale = []
    for name, target in EXPERIMENTS.items():
        path = Path(results) / name / "run.json"
        if not path.is_file():
            if name in required:
                stale.append(f"{name} (no run.json: run `{target}`)")
            continue
        run = json.loads(path.read_text())
        if run.get("code") != codes[name]:
            stale.append(f"{name} (made by code {run.get('code')} at commit "
                         f"{run.get('commit')}; the code is now {codes[name]}: run `{target}`)")
    exp3_run = Path(results) / "exp3" / "run.json"
    if exp3_run.is_file():
        inputs = json.loads(exp3_run.read_text()).get("inputs_code", {})
        for name in ("exp1", "exp2"):
            run = Path(results) / name / "run.json"
            if run.is_file() and inputs.get(name) != json.loads(run.read_text()).get("code"):
                stale.append(f"exp3 (read the models of another {name} run: run `make exp3`)")
    if stale:
        raise ToolsubError(f"{results}: results of other code; recompute: " + "; ".join(stale))


@dataclass(frozen=True)
class Report:
    """``readme``: the README's short results block; ``details``: every table, for
    docs/experiments.md; ``reproduction``: docs/reproduction.md."""

    readme: str
    details: str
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
             "s per object (paper) | on simulated views | on views from above |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for method in [m.name for m in methods.for_experiment("exp1")]:
        for protocol in ("paper", "clean"):
            row = means[(means["method"] == method) & (means["protocol"] == protocol)]
            if row.empty:
                continue
            r = row.iloc[0]
            seconds = timing.loc[method, "total_s_per_object"] if method in timing.index \
                else float("nan")
            paper_time = _paper("exp1", method, "seconds_per_object")
            on_views = {"view": float("nan"), "view-above": float("nan")}
            for kind in on_views if views is not None else ():
                v = views[(views["method"] == method) & (views["protocol"] == protocol) &
                          (views["action"] == "mean") & (views["input"] == kind)]
                on_views[kind] = float(v["accuracy"].iloc[0]) if len(v) else float("nan")
            lines.append(f"| {NAMES(method)} | {protocol} | {_pct(r['accuracy'])} "
                         f"({100 * r['sd']:.1f}) | {int(r['seeds'])} | "
                         f"{_pct(_paper('exp1', method))} | "
                         f"{seconds:.3f} "
                         f"({paper_time if paper_time else '-'}) | {_pct(on_views['view'])} | "
                         f"{_pct(on_views['view-above'])} |")
    robust_run = _run(results, 1).get("robust") or {}
    if views is not None and robust_run.get("sphere"):
        sphere, above = robust_run["sphere"], robust_run["above"]
        lines += ["", f"On simulated views: the same scorers on toolsub's features (ESF: mean "
                  f"of {sphere['step']['draws']} draws) of {sphere['views']['views']} "
                  f"simulated single views of each of the 30 test objects: cameras anywhere "
                  f"on a sphere (at most {sphere['views']['points']} points, depth noise "
                  f"{sphere['views']['depth_noise']} of the diagonal), and from above a table "
                  f"as the real scans were taken ({above['views']['views']} views, elevations "
                  f"{above['views']['elevation']:g}-90 degrees, {above['views']['min_points']}-"
                  f"{above['views']['points']} points, depth noise "
                  f"{above['views']['depth_noise']}); `results/exp1/views_summary.csv`. The "
                  f"superquadric baseline is not run on them."]
    per_action = summary[(summary["protocol"] == "clean") & (summary["action"] != "mean")]
    wide = per_action.pivot(index="method", columns="action", values="accuracy")
    lines += ["", "Per action, clean protocol (mean over seeds):", "",
              "| method | " + " | ".join(wide.columns) + " |",
              "|---|" + "---:|" * len(wide.columns)]
    for method, row in wide.iterrows():
        lines.append(f"| {NAMES(method)} | " +
                     " | ".join(f"{v:.3f}" for v in row) + " |")
    return "\n".join(lines)


def exp2_table(results: Path) -> str:
    summary = pd.read_csv(results / "exp2" / "summary.csv")
    run = _run(results, 2)
    means = summary[summary["action"] == "mean"]
    lines = ["| method | protocol | mean accuracy (SD over seeds) | seeds | paper |",
             "|---|---|---:|---:|---:|"]
    for method in [m.name for m in methods.for_experiment("exp2")]:
        for _, r in means[means["method"] == method].iterrows():
            lines.append(f"| {NAMES(method)} | {r['protocol']} | {_pct(r['accuracy'])} "
                         f"({100 * r['sd']:.1f}) | {int(r['seeds'])} | "
                         f"{_pct(_paper('exp2', method))} |")
    scores = pd.read_csv(results / "exp2" / "scores.csv")
    released = scores[scores["method"].isin([m.name for m in methods.for_experiment("exp2")
                                             if m.released])]
    correct = int((grade(released["score"]).astype(int) == released["label"]).sum())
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
    rows = exp3_rows()
    order = {row: i for i, row in enumerate(rows)}
    summary = summary[summary["condition"].isin(PAPER_CONDITIONS)]  # the others: below
    keyed = pd.Series(list(zip(summary["protocol"], summary["method"])), index=summary.index)
    random_rows = summary["condition"] == "random"
    # One random row (it does not depend on the source), after the sources' rows.
    chosen = summary[keyed.isin(rows) & ~random_rows].assign(
        _order=lambda f: [order[(p, m)] for p, m in zip(f["protocol"], f["method"])])
    chosen = chosen.sort_values("_order", kind="stable")
    features, paper_source = "authors-esf", methods.paper_source().name
    paper_random = summary[random_rows & (summary["protocol"] == features) &
                           (summary["method"] == paper_source)]
    chosen = pd.concat([chosen, paper_random])
    for _, r in chosen.iterrows():
        hit1, hit5 = (paper_number("exp3", r["condition"], m) for m in ("hit@1", "hit@5"))
        paper_text = f"{_pct(hit1)} / {_pct(hit5)}" if hit1 is not None else "-"
        lines.append(
            f"| {r['protocol']} | {methods.source_label(r['method'])} | {r['condition']} | "
            f"{r['rank']:.2f} | "
            f"{_pct(r['hit@1'])} | {_pct(r['hit@5'])} | {_pct(r['hit@1_draws_mean'])} "
            f"± {100 * r['hit@1_draws_sd']:.1f} | {_pct(r['hit@5_draws_mean'])} "
            f"± {100 * r['hit@5_draws_sd']:.1f} | {paper_text} |")
    posthoc = pd.read_csv(results / "exp3" / "posthoc.csv")
    strong = posthoc[(posthoc["p_holm"] < 0.01) & (posthoc["protocol"] == features) &
                     (posthoc["method"] == paper_source)]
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
    """Goal against reached for every source whose shape scorer trains on toolsub's stable ESF
    (draw 0 and the mean of the extra draws), or None when none of them was run."""
    s1 = pd.read_csv(results / "exp1" / "summary.csv")
    s3 = pd.read_csv(results / "exp3" / "summary.csv")
    stable = [src for src in methods.sources() if methods.get(src.shape).uses_stable_esf]
    if not {src.name for src in stable} & set(s3["method"]):
        return None
    baseline = next(m.name for m in methods.for_experiment("exp1")
                    if m.shape_input == "authors-esf" and not m.released and m.paper)

    def hit(method, condition, metric, protocol="toolsub-esf-stable"):
        part = s3[(s3["protocol"] == protocol) & (s3["method"] == method) &
                  (s3["condition"] == condition)]
        if not len(part):
            return "-"
        r = part.iloc[0]
        return f"{_pct(r[metric])} ({_pct(r[metric + '_draws_mean'])})"

    def exp1(method):
        part = s1[(s1["protocol"] == "clean") & (s1["action"] == "mean")].set_index("method")
        if method not in part.index or baseline not in part.index:
            return "-"
        return f"{100 * (part.loc[method, 'accuracy'] - part.loc[baseline, 'accuracy']):+.1f} pts"

    g = ROBUST_GOALS
    lines = [f"| source | combined "
             f"Hit@1 (goal {_pct(g['combined Hit@1'])}) | combined Hit@5 (goal "
             f"{_pct(g['combined Hit@5'])}) | shape Hit@5 (goal "
             f"{_pct(g['shape Hit@5'])}) | exp. 1 clean accuracy vs {NAMES(baseline)} (goal "
             f"no worse than -{100 * g['exp. 1 loss']:.0f} pts) |", "|---|---:|---:|---:|---:|"]
    paper = methods.paper_source()
    rows = [(paper.name, "authors-esf", f"{paper.label}, authors' ESF (the paper's pipeline)"),
            (paper.name, "toolsub-esf-stable", f"{paper.label}, toolsub's stable ESF")]
    rows += [(src.name, "toolsub-esf-stable", src.label) for src in stable]
    for name, protocol, label in rows:
        shape_method = methods.source(name).shape
        lines.append(f"| {label} | {hit(name, 'combined', 'hit@1', protocol)} | "
                     f"{hit(name, 'combined', 'hit@5', protocol)} | "
                     f"{hit(name, 'shape', 'hit@5', protocol)} | "
                     f"{'-' if methods.get(shape_method).released else exp1(shape_method)} |")
    lines += ["", "Hit rates: draw 0 of experiment 3 (the mean over its extra draws in "
              "brackets), real single-view clouds."]
    compared = results / "exp3" / "sources_posthoc.csv"
    if compared.is_file() and compared.stat().st_size > 1:  # empty: fewer than 2 compared
        lines += ["", *_against_paper(pd.read_csv(compared))]
    return "\n".join(lines)


def _against_paper(table: pd.DataFrame) -> list[str]:
    """Each source's difference from the paper's pipeline (released networks, authors' ESF)
    in Hit@1 and Hit@5, with its Holm-corrected p (``sources_posthoc.csv``)."""
    paper = "authors-esf:" + methods.paper_source().name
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
        lines.append(f"| {methods.source_label(method)} ({protocol}) | " +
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
            f"experiment 2: {timing(2)}; experiment 3: {timing(3)}; {settings['jobs']} workers "
            f"on this project's 2-core machine).")
    figures = [f for f in KEY_FIGURES if (results / "figures" / f).is_file()]
    details = "\n".join([
        head, "", "### Experiment 1: shape matching, 30 unseen test objects", "",
        exp1_table(results), "", "### Experiment 2: material matching, 58 unseen readings", "",
        exp2_table(results), "", "### Experiment 3: combined reasoning, 30 real objects", "",
        exp3_table(results), ""])
    goals = robust_goals(results)
    if goals:
        details += "\n".join(["", "### Beyond the paper: robust shape scorers against their "
                               "goals", "", goals, ""])
    if (results / "exp3" / "variants.csv").is_file():
        details += "\n".join(["", "### Real objects: the declared variants, the selection and "
                               "what decides the ranking", "", real_report.details(results),
                               ""])
    ablation = ablation_table(results)
    if ablation:
        details += "\n".join(["", "### Training fidelity: the experiment-1 ablation", "",
                               ablation, ""])
    pictures = " ".join(f"![{f}]({figures_link}/{f})" for f in figures)
    readme = "\n".join([head, "", headline(results), "", pictures])
    details = details + "\n" + " ".join(f"![{f}](figures/{f})" for f in figures)
    return Report(readme=readme, details=details,
                  reproduction=reproduction_page(results, head))


def headline(results: Path) -> str:
    """The README's results at a glance: every method's mean accuracy in experiments 1 and 2,
    and experiment 3's hit rates (mean over the extra draws) for the paper's pipeline, the
    variant selected for real objects and the best in hindsight (each under its own fusion),
    the paper's number beside each."""
    s1 = pd.read_csv(results / "exp1" / "summary.csv")
    s2 = pd.read_csv(results / "exp2" / "summary.csv")
    s3 = pd.read_csv(results / "exp3" / "summary.csv")
    lines = ["| experiment | method or source | measure | toolsub | paper |",
             "|---|---|---|---:|---:|"]
    for experiment, summary in (("exp1", s1), ("exp2", s2)):
        means = summary[summary["action"] == "mean"]
        for method in methods.for_experiment(experiment):
            for _, r in means[means["method"] == method.name].iterrows():
                if experiment == "exp1" and r["protocol"] != "clean":
                    continue  # the clean protocol: no test object in training
                lines.append(f"| {experiment[-1]} | {method.label} | accuracy ({r['protocol']}"
                             f", {int(r['seeds'])} seed{'s' if r['seeds'] > 1 else ''}) | "
                             f"{_pct(r['accuracy'])} | {_pct(_paper(experiment, method.name))} |")
    features, paper_source = "authors-esf", methods.paper_source().name
    rows = [(features, paper_source, "combined", "the paper's pipeline")]
    if (results / "exp3" / "variants.csv").is_file():
        selected, hindsight = real_report.chosen_rows(results)
        for row, what in ((selected, "selected for real objects"),
                          (hindsight, "best in hindsight")):
            rows.append((row["features"], row["source"],
                         real_report.FUSION_CONDITIONS[row["fusion"]],
                         f"{what}, fusion {row['fusion']}"))
    for protocol, source, fused, what in rows:
        for condition in dict.fromkeys((fused, "shape")):  # once, where it fuses by shape
            part = s3[(s3["protocol"] == protocol) & (s3["method"] == source) &
                      (s3["condition"] == condition)]
            if not len(part):
                continue
            r = part.iloc[0]
            paper = (paper_number("exp3", condition, "hit@1"),
                     paper_number("exp3", condition, "hit@5")) \
                if (protocol, source) == (features, paper_source) else (None, None)
            shown = "combined" if condition == fused != "shape" else condition
            lines.append(f"| 3 | {methods.source_label(source)} [{protocol}; {what}] | "
                         f"{shown} Hit@1 / Hit@5 (mean of {int(r['draws'])} draws) | "
                         f"{_pct(r['hit@1_draws_mean'])} / {_pct(r['hit@5_draws_mean'])} | "
                         f"{_pct(paper[0])} / {_pct(paper[1])} |".replace("- / -", "-"))
    if (results / "exp3" / "variants.csv").is_file():
        lines += ["", "Experiment 3, the variant for real objects (selected on training-side "
                  "data only) and the best in hindsight against the goals:", "",
                  real_report.goals_table(results)]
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

    summaries = {n: pd.read_csv(results / f"exp{n[-1]}" / "summary.csv")
                 for n in ("exp1", "exp2", "exp3")}
    paper_source = methods.paper_source()
    rows = []
    for (experiment, what, metric), value in paper_numbers().items():
        if metric == "seconds_per_object":
            continue
        summary = summaries[experiment]
        if experiment == "exp3":
            part = summary[(summary["protocol"] == "authors-esf") &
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
        shown = (f"{paper:.2f}", f"{ours:.2f}") if rank else (_pct(paper), _pct(ours))
        lines.append(f"| {what} | {shown[0]} | {shown[1]} | {how} | "
                     f"{verdict(paper, ours, how, rank)} |")
    lines += ["", "Why experiment 3 cannot be matched: the paper's 36 sets were not published; "
              "toolsub draws them at random as the text describes (one correct and nine "
              "incorrect objects, six distinct correct objects per action) and reports the "
              "spread over further draws. The sets are never tuned toward the paper's numbers.",
              "", "Why retrained networks differ: the released shape weights reach their "
              "accuracy on the same cells, so the gap to retrained networks lies in training; "
              "the material networks were trained on SMM50, which is not in the authors' "
              "release. " + _ablation_sentence(results)]
    lines += ["", "The experiments' protocols are described in `toolsub/experiments/` and in "
              "[experiments.md](experiments.md); what toolsub found in the authors' data is in "
              "[authors-data.md](authors-data.md)."]
    return "\n".join(lines) + "\n"


START, END = "<!-- results -->", "<!-- /results -->"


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
    if (Path(results) / "exp3" / "ground_truth_materials.csv").is_file():
        fill_block(root / "docs" / "authors-data.md", real_report.ground_truth_markdown(results),
                   name="ground-truth-materials")
    print(f"rewrote the results blocks of {root / 'README.md'}, "
          f"{root / 'docs' / 'experiments.md'} and {root / 'docs' / 'authors-data.md'}, and "
          f"{root / 'docs' / 'reproduction.md'}")


def main(argv=None) -> None:
    """``python -m toolsub.experiments report [--root DIR]`` (``make report``)."""
    import argparse

    from toolsub.experiments.settings import Settings

    parser = argparse.ArgumentParser(prog="python -m toolsub.experiments report",
                                     description="write the README results block and "
                                                 "docs/reproduction.md from results/")
    parser.add_argument("--root", default=".", help="the repository root (default: here)")
    args = parser.parse_args(argv)
    write_report(Settings.from_env().results, Path(args.root))
