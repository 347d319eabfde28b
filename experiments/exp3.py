"""Experiment 3: combined shape and material reasoning on the 30 real objects (``make exp3``).

    python -m experiments.exp3                 # needs results/exp1 and results/exp2
    python -m experiments.exp3 --write-sets    # (re)write the committed Table I sets
    DRAWS=50 python -m experiments.exp3        # more extra draws for the spread (default 20)

Writes ``results/exp3/``: ``scores.csv`` (per object: protocol = shape features, method =
score source, seed, action, item, label, and the shape, material and combined scores),
``set_metrics.csv`` (rank, hit@1, hit@5 per set and condition, every draw), ``sets.csv``,
``summary.csv`` (Table I: draw 0, and the spread over the extra draws, the paper beside it;
``protocol`` names the shape features: ``authors-esf``, ``toolsub-esf`` or
``toolsub-esf-stable``; ``method`` the score source: ``published``, ``retrained``, a robust
shape method of experiment 1 beside the released material networks, or
``dual+views/material-retrained``: that shape scorer beside experiment 2's material networks),
``anova.csv``, ``posthoc.csv``, ``tukey.csv``, ``significant.csv`` (conditions compared within
each source), ``sources_posthoc.csv`` (the paper's pipeline and the robust shape scorers
compared, paired over the sets of every draw), ``objects.csv`` (material
and correct actions of each object), ``thumbnails.npz`` and ``run.json``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import pandas as pd

from toolsub import datasets, published, stats
from toolsub.actions import ACTIONS
from toolsub.errors import MissingDataError, ToolsubError
from toolsub.experiments import combined, robust
from toolsub.experiments.runner import (Settings, Stopwatch, read_model_index, run_record,
                                        write_frame, write_json)
from toolsub.experiments.summary import write_statistics
from toolsub.features.esf import esf_many
from toolsub.features.spectra import first_derivative
from toolsub.features.steps import Features
from toolsub.io.files import write_atomically
from toolsub.io.ply import read_points
from toolsub.models import load_scorer

THUMBNAIL_POINTS = 600


def shape_variants(real, quick: bool = False) -> dict[str, Features]:
    """The real objects' shape features: the authors' ESF rows, toolsub's ESF (seed 0), and
    toolsub's stable ESF (the mean of several seeded draws, as the robust methods use)."""
    clouds = [read_points(p) for p in real.cloud_paths]
    stable = robust.QUICK_STEP if quick else robust.STABLE_STEP
    return {"authors-esf": Features("esf", real.esf),
            "toolsub-esf": Features("esf", esf_many(clouds, seed=0, n_jobs=-1)),
            "toolsub-esf-stable": stable(clouds, n_jobs=-1)}


def sources(settings: Settings) -> dict[tuple[str, int], dict[str, tuple]]:
    """Per (method, seed), per action, the (shape scorer, material scorer) pair."""
    out = {("published", 0): {a: (published.load("shape", a), published.load("material", a))
                              for a in ACTIONS}}
    models1 = settings.results / "exp1" / "models"
    models2 = settings.results / "exp2" / "models"
    index1, index2 = read_model_index(models1), read_model_index(models2)
    if not index1 or not index2:
        raise MissingDataError(f"{models1}/index.json or {models2}/index.json is missing: run "
                               f"`make exp1 exp2` first")
    for seed in settings.seeds:
        paths = {a: (index1.get(f"dual-clean-{a}-seed{seed}"),
                     index2.get(f"dual-{a}-seed{seed}")) for a in ACTIONS}
        if all(s and m and s.is_file() and m.is_file() for s, m in paths.values()):
            out["retrained", seed] = {a: (load_scorer(s), load_scorer(m))
                                      for a, (s, m) in paths.items()}
        # The robust shape methods beside the released material networks, so that what
        # changes against the released row is the shape scorer alone.
        for method in robust.METHODS:
            shapes = {a: index1.get(f"{method}-clean-{a}-seed{seed}") for a in ACTIONS}
            if all(s and s.is_file() for s in shapes.values()):
                out[method, seed] = {a: (load_scorer(s), out["published", 0][a][1])
                                     for a, s in shapes.items()}
                # And beside the retrained material networks (how much the material
                # scorer limits the combined ranking).
                if method == robust.BEST_METHOD and ("retrained", seed) in out:
                    out[robust.WITH_RETRAINED_MATERIAL, seed] = {
                        a: (out[method, seed][a][0], out["retrained", seed][a][1])
                        for a in ACTIONS}
    if len(out) == 1:
        raise MissingDataError(f"no seed has both a clean-protocol shape network in {models1} "
                               f"and a material network in {models2}: run `make exp1 exp2`")
    return out


def object_scores(real, variants, score_sources) -> pd.DataFrame:
    material_input = Features("spectrum-derivative",
                              first_derivative(real.spectra, real.wavelengths))
    frames = []
    for (method, seed), per_action in score_sources.items():
        for action, (shape_scorer, material_scorer) in per_action.items():
            material = material_scorer.score(material_input)
            labels = [int(action in acts) for acts in real.actions]
            for protocol, features in variants.items():
                shape = shape_scorer.score(features)
                frames.append(pd.DataFrame({
                    "protocol": protocol, "method": method, "seed": seed, "action": action,
                    "item": real.names, "label": labels, "shape": shape, "material": material,
                    "score": shape * material}))
    return pd.concat(frames, ignore_index=True)


def table_one(metrics: pd.DataFrame) -> pd.DataFrame:
    """Per protocol x method x condition: draw 0 (mean over its 36 sets and the seeds) and
    the spread of that mean over the extra draws, with the paper's number beside it."""
    per_draw = metrics.groupby(["protocol", "method", "condition", "draw"], as_index=False)[
        ["rank", "hit@1", "hit@5"]].mean()
    rows = []
    for (protocol, method, condition), part in per_draw.groupby(
            ["protocol", "method", "condition"]):
        first = part[part["draw"] == 0].iloc[0]
        extra = part[part["draw"] > 0]
        row = {"protocol": protocol, "method": method, "condition": condition,
               "draws": int(len(extra))}
        for metric in ("rank", "hit@1", "hit@5"):
            row[metric] = float(first[metric])
            row[f"{metric}_draws_mean"] = float(extra[metric].mean()) if len(extra) else np.nan
            row[f"{metric}_draws_sd"] = float(extra[metric].std(ddof=1)) \
                if len(extra) > 1 else np.nan
            row[f"paper_{metric}"] = combined.PAPER.get(condition, {}).get(metric, np.nan)
        rows.append(row)
    table = pd.DataFrame(rows)
    table["condition"] = pd.Categorical(table["condition"], categories=combined.CONDITIONS)
    table = table.sort_values(["protocol", "method", "condition"]).reset_index(drop=True)
    table["condition"] = table["condition"].astype(str)
    return table


def statistics(metrics: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """Draw 0, for each protocol x method: the four conditions compared over the 36 sets."""
    first = metrics[metrics["draw"] == 0].copy()
    first["subject"] = first["action"] + ":" + first["set"].astype(str)
    out = {"anova": [], "posthoc": [], "tukey": []}
    for (protocol, method), part in first.groupby(["protocol", "method"]):
        for metric in ("rank", "hit@1", "hit@5"):
            labels = {"protocol": protocol, "method": method, "metric": metric}
            out["anova"].append(stats.rm_anova(part, metric, "subject", "condition")
                                .assign(**labels))
            out["posthoc"].append(stats.paired_posthoc(part, metric, "subject", "condition")
                                  .assign(**labels))
            sets = part.groupby(["subject", "condition"], as_index=False)[metric].mean()
            out["tukey"].append(stats.tukey_hsd(sets, metric, "condition").assign(**labels))
    return {k: pd.concat(v, ignore_index=True) for k, v in out.items()}


#: Sources compared with one another (paired over sets): the paper's pipeline, the released
#: networks on toolsub's stable ESF, and the robust shape scorers.
COMPARED_SOURCES = (("authors-esf", "published"), ("toolsub-esf-stable", "published"),
                    *(("toolsub-esf-stable", m) for m in robust.METHODS))


def source_comparison(metrics: pd.DataFrame) -> pd.DataFrame:
    """The compared sources against each other, per condition (combined, shape) and metric:
    paired t-tests with Holm's correction over every set of every draw (a source's seeds
    averaged per set)."""
    frame = metrics.assign(source=metrics["protocol"] + ":" + metrics["method"])
    keep = {f"{p}:{m}" for p, m in COMPARED_SOURCES}
    frame = frame[frame["source"].isin(keep)]
    frame = frame.assign(subject=frame["draw"].astype(str) + ":" + frame["action"] + ":" +
                         frame["set"].astype(str))
    out = []
    for condition in ("combined", "shape"):
        part = frame[frame["condition"] == condition]
        if part["source"].nunique() < 2:
            continue
        for metric in ("rank", "hit@1", "hit@5"):
            cells = part.groupby(["subject", "source"], as_index=False)[metric].mean()
            out.append(stats.paired_posthoc(cells, metric, "subject", "source")
                       .assign(condition=condition, metric=metric))
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame()


def thumbnails(real, path: Path) -> None:
    """A few hundred points of each real cloud (seeded), for the ranking figure."""
    import io

    rng = np.random.default_rng(0)
    arrays = {}
    for name, cloud_path in zip(real.names, real.cloud_paths):
        points = read_points(cloud_path)
        keep = rng.choice(len(points), min(THUMBNAIL_POINTS, len(points)), replace=False)
        arrays[name] = points[np.sort(keep)].astype(np.float32)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    write_atomically(path, buffer.getvalue())


def table_sets(real) -> tuple[pd.DataFrame, str]:
    """Draw 0: the committed file when it fits these objects, else drawn afresh (a user's own
    data set), and which one was used."""
    fresh = combined.sets_frame(combined.draw(real.names, real.actions, 0), 0)
    try:
        committed = combined.committed_sets()
    except FileNotFoundError:
        return fresh, "drawn (no committed sets)"
    names = set(real.names)
    if set(committed["object"]) <= names:
        return committed, "committed file toolsub/resources/exp3_sets.csv"
    return fresh, "drawn (the committed sets name objects this data set lacks)"


def write_sets() -> None:
    real = datasets.real_objects()
    frame = combined.sets_frame(combined.draw(real.names, real.actions, 0), 0)
    target = Path(__file__).resolve().parent.parent / "toolsub" / "resources" / \
        combined.SETS_FILE
    header = ("# Experiment 3, draw 0 (the project's Table I): 6 sets of 10 real objects per "
              "action, one correct each.\n# Written by `python -m experiments.exp3 "
              "--write-sets` from toolsub.experiments.combined.draw(..., 0); do not edit.\n")
    write_atomically(target, (header + frame.to_csv(index=False)).encode())
    print(f"wrote {target}: {frame.groupby(['action', 'set']).ngroups} sets")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--write-sets", action="store_true",
                        help="write the committed draw-0 sets and stop")
    args = parser.parse_args()
    if args.write_sets:
        return write_sets()
    settings = Settings.from_env()
    try:
        draws = int(os.environ.get("DRAWS", "2" if settings.quick else "20"))
    except ValueError:
        raise ToolsubError("DRAWS must be a whole number") from None
    out = settings.results / "exp3"
    watch = Stopwatch()
    real = datasets.real_objects()
    with watch("features and scores"):
        variants = shape_variants(real, settings.quick)
        scores = object_scores(real, variants, sources(settings))
        write_frame(scores, out / "scores.csv")
    with watch("sets and metrics"):
        first, sets_source = table_sets(real)
        frames = [first] + [combined.sets_frame(combined.draw(real.names, real.actions, d), d)
                            for d in range(1, draws + 1)]
        write_frame(pd.concat(frames, ignore_index=True), out / "sets.csv")
        metrics = pd.concat([combined.evaluate_sets(combined.sets_from_frame(f),
                                                    int(f["draw"].iloc[0]), scores)
                             for f in frames], ignore_index=True)
        write_frame(metrics, out / "set_metrics.csv")
        summary = table_one(metrics)
        write_frame(summary, out / "summary.csv")
    with watch("statistics and thumbnails"):
        write_statistics(statistics(metrics), out)
        write_frame(source_comparison(metrics), out / "sources_posthoc.csv")
        thumbnails(real, out / "thumbnails.npz")
        write_frame(pd.DataFrame({"item": real.names, "material": real.materials,
                                  "actions": [" ".join(a) for a in real.actions]}),
                    out / "objects.csv")
    write_json(run_record(settings, {}, watch.seconds, {
        "experiment": 3, "draws": draws, "sets": sets_source, "sets_seed": combined.SETS_SEED,
        "sources": sorted({f"{m} seed {s}" for m, s in
                           scores[["method", "seed"]].drop_duplicates().itertuples(
                               index=False)})}), out / "run.json")
    shown = summary[(summary["protocol"] == "authors-esf")]
    print(shown[["method", "condition", "rank", "hit@1", "hit@5", "hit@1_draws_mean",
                 "paper_hit@1"]].to_string(index=False))
    print(f"wrote {out}/ in {sum(watch.seconds.values()):.0f} s")


if __name__ == "__main__":
    main()
