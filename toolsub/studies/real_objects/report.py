"""The real-object study's part of the report: its shape scorers on complete clouds and views,
the declared variants, the selection, the decomposition, the material channel on real readings
and the scans beside the simulated views.

>>> available(Path("results"))                # whether `make real-objects` has run
>>> print(goals_table(Path("results")))       # the selected variant against the goals
>>> print(details(Path("results")))           # every table, for docs/experiments.md
>>> headline_rows(Path("results"))            # its rows of the README's results table

Everything here reads ``results/real_objects/`` (written by ``make real-objects``) and the
paper runs' summaries beside it; nothing is typed by hand.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from toolsub.experiments import methods
from toolsub.experiments.exp3 import paper_pipeline
from toolsub.experiments.shape_features import AUTHORS_ESF
from toolsub.experiments.headline import accuracy_rows
from toolsub.markdown import percent, table_head, table_row
from toolsub.studies.real_objects.criterion import FUSION_CONDITIONS, SELECTED_FUSION
from toolsub.studies.real_objects.cue_weights import WEIGHTED
from toolsub.studies.real_objects.decomposition import DECOMPOSITION
from toolsub.intervals import (LEVEL, RESAMPLES, difference_interval,
                                                    differences_from, hit_intervals)
from toolsub.studies.real_objects.methods import STUDY
from toolsub.studies.real_objects import FOLDER, TARGET  # noqa: F401  (read by the report)
from toolsub.studies.real_objects.scans import scan_summary
from toolsub.results import (RUN_RECORD, SUMMARY, read_run, read_table, run_file,
                             run_folder)

TITLE = "Beyond the paper: shape scorers for partial clouds and the variant for real objects"
#: How the README's results table marks the study's rows (beside the experiment's number).
WHERE = " (real-object study)"

#: The study's goals on the real objects (mean over the extra draws): for the variant selected
#: for real objects, and for the robust shape scorers (their table, :func:`robust_goals`).
GOALS = {("shape", "hit@1"): 0.60, ("shape", "hit@5"): 0.95, ("combined", "hit@1"): 0.60,
         ("combined", "hit@5"): 0.95, ("combined", "rank"): 2.0}


def available(results: Path) -> bool:
    return run_file(results, FOLDER, "variants.csv").is_file()


def _read(results: Path, name: str) -> pd.DataFrame:
    return read_table(results, FOLDER, name)


def chosen_rows(results: Path) -> tuple[pd.Series, pd.Series]:
    """``(selected, best in hindsight)`` rows of the variants table."""
    table = _read(results, "variants.csv")
    return table[table["selected"]].iloc[0], table[table["hindsight"]].iloc[0]


def _measure(summary: pd.DataFrame, source: str, features: str, condition: str,
             metric: str) -> float:
    part = summary[(summary["method"] == source) & (summary["features"] == features) &
                   (summary["condition"] == condition)]
    return float(part.iloc[0][f"{metric}_draws_mean"]) if len(part) else float("nan")


def goals_table(results: Path) -> str:
    """The selected variant (and the best in hindsight) against :data:`GOALS`."""
    summary = _read(results, "summary.csv")
    selected, hindsight = chosen_rows(results)
    lines = ["| variant | shape Hit@1 | shape Hit@5 | combined Hit@1 | combined Hit@5 | "
             "combined avg rank |", "|---|---:|---:|---:|---:|---:|"]
    goal = " | ".join(f"<= {v:.0f}" if m == "rank" else f">= {percent(v)}"
                      for (c, m), v in GOALS.items())
    lines.append(f"| goal | {goal} |")
    for what, row in (("selected (training-side criterion)", selected),
                      ("best in hindsight (chosen on the real objects)", hindsight)):
        combined = FUSION_CONDITIONS[row["fusion"]]
        cells = []
        for condition, metric in GOALS:
            c = combined if condition == "combined" else condition
            value = _measure(summary, row["source"], row["features"], c, metric)
            cells.append(f"{value:.2f}" if metric == "rank" else percent(value))
        lines.append(f"| {what}: {methods.source_label(row['source'])}, fusion "
                     f"`{row['fusion']}` | " + " | ".join(cells) + " |")
    metrics = _read(results, "set_metrics.csv")
    paper = _read(results, "variants.csv")
    paper = paper[(paper["source"] == methods.paper_source().name) &
                  (paper["fusion"] == "product")]
    if len(paper):
        gap = selected["hit@1"] - paper["hit@1"].iloc[0]
        lines += ["", f"Against the paper's pipeline as measured here (released networks, "
                  f"product, {percent(paper['hit@1'].iloc[0])} combined Hit@1), the selected "
                  f"variant's combined Hit@1 is {abs(100 * gap):.1f} points "
                  f"{'higher' if gap > 0 else 'lower'} "
                  f"({_difference(metrics, selected, paper.iloc[0])})."]
    lines += ["", f"Optimism of choosing on the test objects: "
              f"{100 * (hindsight['hit@1'] - selected['hit@1']):+.1f} points of Hit@1 "
              f"(best in hindsight {percent(hindsight['hit@1'])} against the selected "
              f"{percent(selected['hit@1'])}; {_difference(metrics, hindsight, selected)}). "
              f"Combined = the variant's fusion; mean over the extra draws and seeds. "
              f"{INTERVALS}"]
    return "\n".join(lines)


#: How the intervals were made, said under every table that shows them.
INTERVALS = (f"Intervals: {100 * LEVEL:.0f} % bootstrap over the real objects ({RESAMPLES} "
             f"resamples of each action's correct objects; "
             f"`toolsub/intervals.py`); a difference whose interval "
             f"holds 0 is within the noise of the real objects.")


def _variant(row) -> tuple[str, str, str]:
    return row["features"], row["source"], FUSION_CONDITIONS[row["fusion"]]


def _difference(metrics: pd.DataFrame, a, b) -> str:
    """The paired interval of ``a - b`` in Hit@1 points, as text."""
    _, low, high = difference_interval(metrics, _variant(a), _variant(b))
    return f"{100 * LEVEL:.0f} % interval of the difference {100 * low:+.1f} to " \
           f"{100 * high:+.1f} points"


def variants_markdown(results: Path) -> str:
    """Every declared source under every fusion, the criterion beside experiment 3."""
    table = _read(results, "variants.csv")
    intervals = hit_intervals(_read(results, "set_metrics.csv"),
                              [_variant(r) for _, r in table.iterrows()])
    has_cv = "cv_criterion_hit@1" in table and table["cv_criterion_hit@1"].notna().any()
    cv_head, cv_rule = (" CV criterion (± SD over folds) |", "---:|") if has_cv else ("", "")
    lines = ["| source | fusion | criterion: test tools' views | criterion: generated objects' "
             "views | selection criterion (their mean) |" + cv_head +
             " exp. 3 Hit@1 (± SD over seeds, where several) | 95 % interval | exp. 3 Hit@5 | "
             "exp. 3 avg rank | seeds | |",
             "|---|---|---:|---:|---:|" + cv_rule + "---:|---:|---:|---:|---:|---|"]
    for (_, r), (_, ci) in zip(table.iterrows(), intervals.iterrows()):
        mark = " ".join(m for m, flag in (("**selected**", r["selected"]),
                                          ("best in hindsight", r["hindsight"])) if flag)
        candidate = "" if r["candidate"] else " (not a candidate)"
        spread = f" ± {100 * r['hit@1_seed_sd']:.1f}" if r["seeds"] > 1 else ""
        cv = (f" {percent(r['cv_criterion_hit@1'])} ± {100 * r['cv_criterion_sd']:.1f} |"
              if pd.notna(r['cv_criterion_hit@1']) else " - |") if has_cv else ""
        lines.append(f"| {r['source']}{candidate} | {r['fusion']} | "
                     f"{percent(r['criterion_hit@1'])} | "
                     f"{_percent_or_dash(r.get('generated_criterion_hit@1'))} | "
                     f"{_percent_or_dash(r.get('selection_hit@1'))} |{cv} "
                     f"{percent(r['hit@1'])}{spread} | "
                     f"{percent(ci['hit@1_low'])} - {percent(ci['hit@1_high'])} | "
                     f"{percent(r['hit@5'])} | "
                     f"{r['rank']:.2f} | {int(r['seeds'])} | {mark} |")
    shape_only = table[table["candidate"] & (table["fusion"] == "shape")]
    if len(shape_only) > 2:
        folds = int(_read(results, "criterion_cv.csv")["folds"].max()) if has_cv else 0
        lines += ["", foretelling(shape_only, folds)]
    lines += ["", INTERVALS]
    lines += ["", f"The selected variant: the candidate whose shape method has the highest "
              f"selection criterion (the mean of the simulated-set shape Hit@1 over the test "
              f"tools' views from above and over the held-out generated objects' views), with "
              f"the `{SELECTED_FUSION}` fusion (declared in advance; "
              f"`toolsub/studies/real_objects/criterion.py` says why). `results/real_objects/variants.csv`."]
    return "\n".join(lines)


def _percent_or_dash(value) -> str:
    return "-" if value is None or pd.isna(value) else percent(value)


def _correlations(rows: pd.DataFrame) -> str:
    """Spearman's correlation of each criterion with the real objects' Hit@1 over ``rows``."""
    parts = []
    for column, words in (("criterion_hit@1", "the test tools' views"),
                          ("generated_criterion_hit@1", "the generated objects' views"),
                          ("selection_hit@1", "the selection criterion (their mean)")):
        if column in rows and rows[column].notna().sum() > 2:
            rho = rows[column].corr(rows["hit@1"], method="spearman")
            parts.append(f"{words} {rho:.2f}")
    return ", ".join(parts)


def _made_in_code(shape: str) -> bool:
    """Whether the shape method ``shape`` trains on the household objects made in code."""
    from toolsub.errors import ToolsubError
    from toolsub.studies.real_objects.generated import GeneratedViews

    try:
        return isinstance(methods.get(shape).features, GeneratedViews)
    except ToolsubError:
        return False


def foretelling(shape_only: pd.DataFrame, folds: int) -> str:
    """How well each training-side criterion foretells the real objects (Spearman over the
    candidates' shape-only rows), and what the second criterion (of ``folds`` folds; 0: not
    run) would have chosen."""
    text = (f"How well the criteria foretell the real objects: Spearman's rank correlation "
            f"between a criterion and the real objects' shape-only Hit@1 over the "
            f"{len(shape_only)} candidates: {_correlations(shape_only)}")
    # The generated objects' criterion favours the methods trained on their siblings: the
    # same correlations without those methods.
    others = shape_only[~shape_only["shape"].map(_made_in_code)]
    if len(others) > 2 and len(others) < len(shape_only):
        text += (f"; over the {len(others)} candidates trained on no object made in code: "
                 f"{_correlations(others)}")
    if not folds:
        return text + "."
    scored = shape_only.dropna(subset=["cv_criterion_hit@1"])
    second = scored["cv_criterion_hit@1"].corr(scored["hit@1"], method="spearman")
    top = scored.loc[scored["cv_criterion_hit@1"].idxmax()]
    return (text + f"; the cross-validated criterion (every labelled training tool, "
            f"{folds} folds by object, one seed; measured, not used to choose): {second:.2f} "
            f"over {len(scored)}. Its highest candidate, {top['source']} "
            f"({percent(top['cv_criterion_hit@1'])}), has shape-only Hit@1 "
            f"{percent(top['hit@1'])} on the real objects. `results/real_objects/criterion_cv.csv`.")


def decomposition_markdown(results: Path) -> str:
    """Per source: the combined ranking taken apart (Hit@1 / Hit@5, mean over the extra
    draws)."""
    frame = _read(results, "decomposition.csv")
    lines = table_head(["source"], DECOMPOSITION)
    for source, part in frame.groupby("method", sort=False):
        by = part.set_index("condition")
        cells = [f"{percent(by.loc[c, 'hit@1'])} / {percent(by.loc[c, 'hit@5'])}"
                 if c in by.index else "-" for c in DECOMPOSITION]
        lines.append(table_row([source, *cells]))
    lines += ["", "Hit@1 / Hit@5. combined: the paper's product as measured; oracle-combined: "
              "shape x (1 where the object's true material suits the action by the action "
              "table, else 0); material / oracle-material: the material score alone, measured "
              "and perfect; random: chance. Per action: "
              "`results/real_objects/decomposition_actions.csv`; per object, which channel fails it: "
              "`results/real_objects/object_failures.csv`."]
    return "\n".join(lines)


def per_action_markdown(results: Path) -> str:
    """Per source (rows) and action (columns): shape-only Hit@1 on the real objects, mean over
    the extra draws and seeds, each action's highest in bold; the selected variant's source
    marked. Empty before the study ran."""
    path = run_file(results, FOLDER, "decomposition_actions.csv")
    if not path.is_file():
        return ""
    frame = pd.read_csv(path)
    shape = frame[frame["condition"] == "shape"]
    if shape.empty:
        return ""
    wide = shape.pivot(index="method", columns="action", values="hit@1")
    actions = sorted(wide.columns)
    selected = chosen_rows(results)[0]["source"] if available(results) else None
    best = {a: wide[a].max() for a in actions}
    lines = table_head(["source"], actions)
    for source, row in wide.iterrows():
        cells = [(f"**{percent(row[a])}**" if row[a] == best[a] else percent(row[a]))
                 for a in actions]
        name = f"{source} (selected)" if source == selected else source
        lines.append(table_row([name, *cells]))
    lines += ["", "Shape-only Hit@1 on the real objects per action (mean over the extra "
              "draws and seeds); bold: the action's highest. "
              "Measured on the test objects, never used to choose; each action's cell rests on "
              "its few correct objects, so a difference of one object moves it by many points "
              "(the intervals above are over all actions). "
              "`results/real_objects/decomposition_actions.csv`."]
    return "\n".join(lines)


def cue_weights_markdown(frame: pd.DataFrame) -> str:
    """One table per method of :data:`~toolsub.studies.real_objects.cue_weights.WEIGHTED`
    (``frame``: ``cue_weights.csv``): cues (rows) by actions (columns); each action's largest
    weight in bold. Here, not beside the extraction, so that the report's layout stays out of
    the study's code fingerprint."""
    if frame.empty:
        return ""
    out = []
    for method, (names, what) in WEIGHTED.items():
        part = frame[frame["method"] == method]
        if part.empty:
            continue
        wide = part.pivot(index="cue", columns="action", values="weight").reindex(names)
        actions = list(dict.fromkeys(part["action"]))
        best = {a: wide[a].idxmax() for a in actions}
        lines = table_head(["cue"], actions)
        for cue, row in wide.iterrows():
            cells = [(f"**{row[a]:+.2f}**" if best[a] == cue else f"{row[a]:+.2f}")
                     for a in actions]
            lines.append(table_row([f"`{cue}`", *cells]))
        lines += ["", f"Weights of `{method}` (logistic regression on {what} of each training "
                  "object and its views from above, the objects of a label weighing alike and "
                  "the two labels the same): the change of the log-odds of suitability per "
                  "standard deviation of a column; bold: the action's largest. "
                  "`results/real_objects/cue_weights.csv`."]
        out.append("\n".join(lines))
    return "\n\n".join(out)


def cue_markdown(results: Path) -> str:
    """The linear cue models' weights per action (empty before the cues were run)."""
    path = run_file(results, FOLDER, "cue_weights.csv")
    return cue_weights_markdown(pd.read_csv(path)) if path.is_file() else ""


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
    lines = table_head(["material method"], ["suitability accuracy (± SD over seeds)",
                                              *actions, "material accuracy"])
    for _, r in frame.iterrows():
        material = percent(r["material_accuracy"]) if "material_accuracy" in frame.columns \
            else "-"
        spread = f" ± {100 * r['sd']:.1f}" if r["seeds"] > 1 else ""
        lines.append(f"| {methods.label(r['method'])} | {percent(r['suitability_accuracy'])}"
                     f"{spread} ({int(r['seeds'])} seed{'s' if r['seeds'] > 1 else ''}) | " +
                     " | ".join(percent(r[f"suitability_{a}"]) for a in actions) +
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
    lines = table_head(["clouds"], ["n", *columns.values()])
    for _, r in summary.iterrows():
        cells = []
        for c in columns:
            if pd.isna(r[c]):
                cells.append("-")
            elif c == "points":
                cells.append(f"{r[c]:.0f} ({r[c + '_q1']:.0f}-{r[c + '_q3']:.0f})")
            else:
                cells.append(f"{r[c]:.3g} ({r[c + '_q1']:.3g}-{r[c + '_q3']:.3g})")
        lines.append(table_row([r["group"], int(r["clouds"]), *cells]))
    return "\n".join(lines)


def shape_summaries(results: Path) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """``(accuracy on complete clouds, accuracy on simulated views)`` of every shape method:
    the paper's (experiment 1) and the study's."""
    folder = run_file(results, FOLDER, "shape")
    complete = pd.concat([read_table(results, "exp1"),
                          pd.read_csv(folder / SUMMARY)], ignore_index=True)
    views = folder / "views_summary.csv"
    return complete, pd.read_csv(views) if views.is_file() else None


def shape_table(results: Path) -> str:
    """Every shape method's experiment-1 accuracy on the complete test clouds and on their
    simulated views (both banks)."""
    complete, views = shape_summaries(results)
    means = complete[complete["action"] == "mean"]
    lines = ["| method | protocol | complete clouds (SD over seeds) | seeds | on simulated views "
             "| on views from above |", "|---|---|---:|---:|---:|---:|"]
    for method in methods.for_experiment("exp1") + methods.for_experiment("exp1", study=STUDY):
        for _, r in means[means["method"] == method.name].iterrows():
            on = {}
            for kind in ("view", "view-above"):
                v = views[(views["method"] == method.name) & (views["protocol"] == r["protocol"])
                          & (views["action"] == "mean") & (views["input"] == kind)] \
                    if views is not None else []
                on[kind] = float(v["accuracy"].iloc[0]) if len(v) else float("nan")
            lines.append(f"| {method.label} | {r['protocol']} | {percent(r['accuracy'])} "
                         f"({100 * r['sd']:.1f}) | {int(r['seeds'])} | {percent(on['view'])} | "
                         f"{percent(on['view-above'])} |")
    run = read_run(results, FOLDER)
    banks = run.get("banks") or {}
    if banks.get("sphere"):
        sphere, above = banks["sphere"], banks["above"]
        lines += ["", f"Views: the scorers on toolsub's features (ESF: mean of "
                  f"{sphere['step']['draws']} draws) of {sphere['views']['views']}"
                  f"{' spread' if sphere['views'].get('spread') else ''} simulated "
                  f"single views of each of the 30 test objects: cameras anywhere on a sphere "
                  f"(at most {sphere['views']['points']} points, depth noise "
                  f"{sphere['views']['depth_noise']} of the diagonal), and from above a table "
                  f"as the real scans were taken ({above['views']['views']}"
                  f"{' spread' if above['views'].get('spread') else ''} views, elevations "
                  f"{above['views']['elevation']:g}-90 degrees, {above['views']['min_points']}-"
                  f"{above['views']['points']} points, depth noise "
                  f"{above['views']['depth_noise']}); "
                  f"`results/real_objects/shape/views_summary.csv`. The superquadric baseline "
                  f"is not run on them."]
    return "\n".join(lines)


#: The experiment-1 accuracy the robust methods may lose against the retrained Dual NN (their
#: real-object goals are :data:`GOALS`, the study's one goals table).
EXP1_LOSS_GOAL = 0.03


def robust_goals(results: Path) -> str | None:
    """Goal against reached for every source whose shape scorer trains on toolsub's stable ESF
    of the clouds (draw 0 and the mean of the extra draws)."""
    s1, _ = shape_summaries(results)
    s3 = _read(results, "summary.csv")
    stable = [src for src in methods.sources(STUDY)
              if methods.get(src.shape).features.name.startswith("stable-esf")
              and methods.get(src.shape).features.bank == "sphere"]
    if not {src.name for src in stable} & set(s3["method"]):
        return None
    # The paper's first trained method on the authors' ESF rows (the retrained Dual NN).
    baseline = next(m.name for m in methods.for_experiment("exp1")
                    if m.features == AUTHORS_ESF and not m.released)

    def hit(method, condition, metric, features="toolsub-esf-stable"):
        part = s3[(s3["features"] == features) & (s3["method"] == method) &
                  (s3["condition"] == condition)]
        if not len(part):
            return "-"
        r = part.iloc[0]
        return f"{percent(r[metric])} ({percent(r[metric + '_draws_mean'])})"

    def exp1(method):
        part = s1[(s1["protocol"] == "clean") & (s1["action"] == "mean")].set_index("method")
        if method not in part.index or baseline not in part.index:
            return "-"
        return f"{100 * (part.loc[method, 'accuracy'] - part.loc[baseline, 'accuracy']):+.1f} pts"

    lines = [f"| source | combined "
             f"Hit@1 (goal {percent(GOALS['combined', 'hit@1'])}) | combined Hit@5 (goal "
             f"{percent(GOALS['combined', 'hit@5'])}) | shape Hit@5 (goal "
             f"{percent(GOALS['shape', 'hit@5'])}) | exp. 1 clean accuracy vs "
             f"{methods.label(baseline)} (goal no worse than -{100 * EXP1_LOSS_GOAL:.0f} pts) |",
             "|---|---:|---:|---:|---:|"]
    paper = methods.paper_source()
    rows = [(paper.name, paper_pipeline()[0],
             f"{paper.label}, authors' ESF (the paper's pipeline)"),
            (paper.name, "toolsub-esf-stable", f"{paper.label}, toolsub's stable ESF")]
    rows += [(src.name, "toolsub-esf-stable", src.label) for src in stable]
    for name, features, label in rows:
        shape_method = methods.source(name).shape
        lines.append(f"| {label} | {hit(name, 'combined', 'hit@1', features)} | "
                     f"{hit(name, 'combined', 'hit@5', features)} | "
                     f"{hit(name, 'shape', 'hit@5', features)} | "
                     f"{'-' if methods.get(shape_method).released else exp1(shape_method)} |")
    lines += ["", "Hit rates: draw 0 of the real-object sets (the mean over the extra draws in "
              "brackets), real single-view clouds."]
    compared = run_file(results, FOLDER, "sources_posthoc.csv")
    if compared.is_file() and compared.stat().st_size > 1:  # empty: fewer than 2 compared
        set_metrics = run_file(results, FOLDER, "set_metrics.csv")
        lines += ["", *against_paper(pd.read_csv(compared), pd.read_csv(set_metrics)
                                     if set_metrics.is_file() else None)]
    return "\n".join(lines)


def against_paper(table: pd.DataFrame, metrics: pd.DataFrame | None = None) -> list[str]:
    """Each source's difference from the paper's pipeline (released networks, authors' ESF)
    in Hit@1 and Hit@5, with its Holm-corrected p (``sources_posthoc.csv``) and, given the
    set metrics, its bootstrap interval over the real objects (which decides the bold: the
    sets share objects, so the paired test over sets is the more optimistic of the two)."""
    paper_features, paper_method = paper_pipeline()
    paper = f"{paper_features}:{paper_method}"
    columns = [(c, m) for c in ("combined", "shape") for m in ("hit@1", "hit@5")]
    rows, measured = {}, {}
    for r in table[(table["a"] == paper) | (table["b"] == paper)].itertuples():
        if (r.condition, r.metric) not in columns:
            continue
        other, sign = (r.b, 1) if r.a == paper else (r.a, -1)
        rows.setdefault(other, {})[r.condition, r.metric] = \
            f"{100 * sign * r.mean_b_minus_a:+.1f} pts (p {r.p_holm:.2g})"
        measured.setdefault((r.condition, r.metric), []).append(other)
    # One bootstrap per column for all its sources, each against the paper's pipeline under
    # the column's condition.
    for (condition, metric), others in ({} if metrics is None else measured).items():
        found = differences_from(metrics, [(*o.split(":"), condition) for o in others],
                                 (paper_features, paper_method, condition), metric)
        for other, (_, low, high) in zip(others, found):
            mark = "**" if low > 0 or high < 0 else ""
            text = rows[other][condition, metric]
            rows[other][condition, metric] = \
                f"{mark}{text}{mark}, {100 * low:+.1f} to {100 * high:+.1f}"
    intervals = (f"then its {100 * LEVEL:.0f} % interval over the real objects (bootstrap over "
                 f"objects, the extra draws); bold: an interval that excludes 0"
                 if metrics is not None else "no intervals: the set metrics are missing")
    lines = [f"Against the paper's pipeline: each source's mean difference over the "
             f"{int(table['n'].max())} sets of all draws with its Holm-corrected p (a paired "
             f"test over sets, which share objects, so it overstates the evidence), "
             f"{intervals}; `results/real_objects/sources_posthoc.csv`:",
             "", *table_head(["source (shape features)"],
                             [f"{c} {m.replace('hit', 'Hit')}" for c, m in columns])]
    for other, cells in rows.items():
        features, method = other.split(":")
        lines.append(table_row([f"{methods.source_label(method)} ({features})",
                                *(cells.get(c, "-") for c in columns)]))
    return lines


#: The study's figures among the README's key figures (drawn by its notebooks).
FIGURES = ("robust_exp3.png", "real_scans.png", "real_criterion.png", "real_decomposition.png")


def doc_blocks(results: Path) -> list[tuple[str, str, str]]:
    """The block the study fills in docs/authors-data.md: the ground truth's materials."""
    return [("authors-data.md", "ground-truth-materials", ground_truth_markdown(results))]


def machine_note(results: Path) -> str:
    """Under the reproduction page's numbers from two machines: why the study's rows there also
    move by design (its views), or nothing where this run's views are those runs' own."""
    path = run_file(results, FOLDER, RUN_RECORD)
    if not path.is_file():
        return ""
    views = ((json.loads(path.read_text()).get("banks") or {}).get("sphere") or {}).get("views")
    if not views or (int(views["views"]), bool(views.get("spread", False))) == (8, False):
        return ""
    # The two earlier columns' runs (14bb8e5, b1b091e) simulated 8 views drawn one by one.
    return (f"The study's rows also move by design when its features change: in this run its "
            f"banks hold {int(views['views'])} views per cloud"
            f"{', spread evenly round it' if views.get('spread') else ''}, where the two "
            f"earlier columns' runs held 8 drawn one by one (docs/experiments.md), which moves "
            f"the views rows and the real-object row above on any machine.")


def headline_rows(results: Path) -> list[str]:
    """The study's rows of the README's results table: its shape methods' clean accuracy,
    its material methods' accuracy, and on the real objects the selected variant and the best
    in hindsight (each under its own fusion)."""
    folder = run_folder(results, FOLDER)
    lines = []
    for experiment, path in (("exp1", folder / "shape" / SUMMARY),
                             ("exp2", folder / "material" / SUMMARY)):
        if not path.is_file():
            continue
        lines += accuracy_rows(pd.read_csv(path), experiment,
                               methods.for_experiment(experiment, study=STUDY), WHERE)
    summary = _read(results, "summary.csv")
    selected, hindsight = chosen_rows(results)
    for row, what in ((selected, "selected for real objects"), (hindsight, "best in hindsight")):
        fused = FUSION_CONDITIONS[row["fusion"]]
        for condition in dict.fromkeys((fused, "shape")):  # once, where it fuses by shape
            part = summary[(summary["features"] == row["features"]) &
                           (summary["method"] == row["source"]) &
                           (summary["condition"] == condition)]
            if not len(part):
                continue
            r = part.iloc[0]
            shown = "combined" if condition == fused != "shape" else condition
            lines.append(f"| 3{WHERE} | {methods.source_label(row['source'])} [{row['features']}; "
                         f"{what}, fusion {row['fusion']}] | {shown} Hit@1 / Hit@5 (mean of "
                         f"{int(r['draws'])} draws) | {percent(r['hit@1_draws_mean'])} / "
                         f"{percent(r['hit@5_draws_mean'])} | - |")
    return lines


def headline_after(results: Path) -> list[str]:
    """What follows the README's table: the selected variant against the goals."""
    return ["", "The real-object study (`make real-objects`): the variant for real objects "
            "(selected on training-side data only) and the best in hindsight against the "
            "goals:", "", goals_table(results)]


def details(results: Path) -> str:
    """Every table of the study, for docs/experiments.md."""
    parts = [("Shape scorers on complete clouds and on simulated views", shape_table),
             ("Robust shape scorers against their goals", robust_goals),
             ("The variant for real objects against the goals", goals_table),
             ("Every declared variant", variants_markdown),
             ("What decides the ranking", decomposition_markdown),
             ("Which variant finds which action's objects", per_action_markdown),
             ("Which functional cue and part speaks for which action", cue_markdown),
             ("The ground truth's materials", ground_truth_markdown),
             ("Material scorers on the real readings", material_markdown),
             ("Real scans beside the simulated views", scans_markdown)]
    out = []
    for title, make in parts:
        text = make(results)
        if text:
            out += [f"#### {title}", "", text, ""]
    return "\n".join(out)
