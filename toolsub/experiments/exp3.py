"""Experiment 3: combined shape and material reasoning on the 30 real objects (``make exp3``).

    python -m toolsub.experiments exp3                 # needs results/exp1 and results/exp2
    python -m toolsub.experiments exp3 --write-sets    # (re)write the committed Table I sets
    DRAWS=50 python -m toolsub.experiments exp3        # more extra draws for the spread

Every score source of the registry (:func:`toolsub.experiments.methods.sources`) becomes one
:class:`~toolsub.modelset.ModelSet` per seed: the released networks as ``make data`` writes
them, or the scorers experiments 1 (clean protocol) and 2 fitted, each with the feature step it
was trained on. The real objects are :class:`~toolsub.toolmodel.Candidate` s (their clouds, or
the authors' ESF rows, and their SCiO readings) scored by ``ToolModel.score``: the path of
``toolsub rank``, so these numbers measure what users run.

Writes ``results/exp3/``: ``scores.csv`` (per object: protocol = shape features, method =
source, seed, action, item, label, and the shape, material and combined scores),
``set_metrics.csv`` (rank, hit@1, hit@5 per set and condition, every draw), ``sets.csv``,
``summary.csv`` (Table I: draw 0 and the spread over the extra draws, the paper beside it),
``anova.csv``, ``posthoc.csv``, ``tukey.csv``, ``significant.csv`` (conditions compared within
each source), ``sources_posthoc.csv`` (the compared sources against one another, paired over
the sets of every draw), ``objects.csv``, ``thumbnails.npz`` and ``run.json``.
"""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path

import numpy as np
import pandas as pd

from toolsub import datasets, published, stats
from toolsub.actions import ACTIONS
from toolsub.errors import MissingDataError
from toolsub.experiments import combined, methods, robust
from toolsub.experiments.fingerprint import ExperimentCode, write_run
from toolsub.experiments.runner import Stopwatch, read_model_index, run_record, write_frame
from toolsub.experiments.settings import Settings
from toolsub.experiments.summary import write_statistics
from toolsub.features.steps import SCIO_WAVELENGTHS, DerivativeStep, EsfStep, MemoisedEsfStep
from toolsub.io.files import write_atomically
from toolsub.io.ply import read_points
from toolsub.modelset import ModelSet
from toolsub.models import load_scorer
from toolsub.paper import paper_number
from toolsub.toolmodel import Candidate, ModalityModel, ToolModel

#: The code of the cells and the driver; bump ``version`` when a result's meaning changes
#: without its code changing.
CODE = ExperimentCode(cells_module=__name__, driver_module=__name__, version=2)
THUMBNAIL_POINTS = 600
#: The shape features the real objects are scored on (the ``protocol`` column): the authors'
#: ESF rows, or toolsub's ESF of the clouds with this many draws (None: the stable ESF).
FEATURE_VARIANTS = {"authors-esf": 0, "toolsub-esf": 1, "toolsub-esf-stable": None}


# --- the sources as model sets ---------------------------------------------------------------

def native_shape_step(method: methods.Method, quick: bool) -> EsfStep:
    """The ESF step a shape method's scorer was trained on."""
    if method.uses_stable_esf:
        return robust.QUICK_STEP if quick else robust.STABLE_STEP
    return EsfStep(seed=0, draws=1)


def model_sets(settings: Settings) -> dict[tuple[str, int], ModelSet]:
    """Per (source, seed), the source's model set; sources whose models are not all there
    (a method left out by METHODS) are skipped."""
    released = published.model_set()
    index = {"exp1": read_model_index(settings.results / "exp1" / "models"),
             "exp2": read_model_index(settings.results / "exp2" / "models")}
    if not index["exp1"] or not index["exp2"]:
        raise MissingDataError(f"{settings.results}/exp1/models/index.json or "
                               f"{settings.results}/exp2/models/index.json is missing: run "
                               f"`make exp1 exp2` first")
    out = {}
    for source in methods.sources():
        for seed in (settings.seeds if source.seeded else (0,)):
            models = []
            for action in ACTIONS:
                shape = _modality(methods.get(source.shape), "shape", action, seed, released,
                                  index["exp1"], settings.quick)
                material = _modality(methods.get(source.material), "material", action, seed,
                                     released, index["exp2"], settings.quick)
                if shape is None or material is None:
                    break
                models.append(ToolModel(action, shape, material))
            else:
                out[source.name, seed] = ModelSet(models, name=f"{source.name} seed {seed}")
    if not any(methods.source(name).seeded for name, _ in out):
        raise MissingDataError(f"no seed has a complete trained source in {settings.results}: "
                               f"run `make exp1 exp2`")
    return out


def _modality(method: methods.Method, modality: str, action: str, seed: int,
              released: ModelSet, index: dict, quick: bool) -> ModalityModel | None:
    if method.released:
        return getattr(released[action], modality)
    stem = f"{method.name}-clean-{action}-seed{seed}" if modality == "shape" else \
        f"{method.name}-{action}-seed{seed}"
    path = index.get(stem)
    if path is None or not path.is_file():
        return None
    step = native_shape_step(method, quick) if modality == "shape" else \
        DerivativeStep(SCIO_WAVELENGTHS)
    return ModalityModel(load_scorer(path), step)


# --- scoring the real objects ----------------------------------------------------------------

def candidates(real, variant: str) -> list[Candidate]:
    """The 30 real objects as candidates: the authors' ESF rows or the clouds, and the
    readings."""
    if variant == "authors-esf":
        return [Candidate(n, esf=row, spectrum=s, wavelengths=real.wavelengths)
                for n, row, s in zip(real.names, real.esf, real.spectra)]
    return [Candidate(n, points=read_points(p), spectrum=s, wavelengths=real.wavelengths)
            for n, p, s in zip(real.names, real.cloud_paths, real.spectra)]


def _variant_model(model: ToolModel, draws: int | None, quick: bool, memo: dict) -> ToolModel:
    """``model`` with its shape step set for a feature variant (rows remembered in ``memo``
    across the many models that score the same clouds)."""
    if draws == 0:
        return model  # the candidates carry the authors' ESF rows: no step runs
    stable = robust.QUICK_STEP if quick else robust.STABLE_STEP
    step = MemoisedEsfStep(seed=model.shape.step.seed, draws=draws or stable.draws, memo=memo)
    return ToolModel(model.action, ModalityModel(model.shape.scorer, step,
                                                 model.shape.training_data), model.material)


def object_scores(real, sets: dict[tuple[str, int], ModelSet], quick: bool = False
                  ) -> pd.DataFrame:
    """Shape, material and combined score of every real object, per feature variant, source,
    seed and action, each from ``ToolModel.score``."""
    frames, memo = [], {}
    pools = {v: candidates(real, v) for v in FEATURE_VARIANTS}
    for (source, seed), models in sets.items():
        for action in models.actions:
            labels = [int(action in acts) for acts in real.actions]
            for variant, draws in FEATURE_VARIANTS.items():
                scored = _variant_model(models[action], draws, quick, memo).score(
                    pools[variant], n_jobs=-1)
                frames.append(pd.DataFrame({
                    "protocol": variant, "method": source, "seed": seed, "action": action,
                    "item": scored.names, "label": labels, "shape": scored.shape,
                    "material": scored.material, "score": scored.combined}))
    return pd.concat(frames, ignore_index=True)


# --- tables ---------------------------------------------------------------------------------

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
            paper = paper_number("exp3", condition, metric)
            row[f"paper_{metric}"] = np.nan if paper is None else paper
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


def paper_pipeline() -> tuple[str, str]:
    """(features, source) of the paper's pipeline: its source on the authors' ESF rows."""
    return "authors-esf", methods.paper_source().name


def compared_sources() -> list[tuple[str, str]]:
    """(features, source) pairs compared with one another: the paper's pipeline, and every
    compared source of the registry on toolsub's stable ESF."""
    return [paper_pipeline()] + [("toolsub-esf-stable", s.name) for s in methods.sources()
                               if s.compared]


def source_comparison(metrics: pd.DataFrame) -> pd.DataFrame:
    """The compared sources against each other, per condition (combined, shape) and metric:
    paired t-tests with Holm's correction over every set of every draw (a source's seeds
    averaged per set)."""
    frame = metrics.assign(source=metrics["protocol"] + ":" + metrics["method"])
    frame = frame[frame["source"].isin({f"{p}:{m}" for p, m in compared_sources()})]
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
    if set(committed["object"]) <= set(real.names):
        return committed, "committed file toolsub/resources/exp3_sets.csv"
    return fresh, "drawn (the committed sets name objects this data set lacks)"


def write_sets() -> None:
    """Write draw 0 (the project's Table I sets) into the package's resources."""
    real = datasets.real_objects()
    frame = combined.sets_frame(combined.draw(real.names, real.actions, 0), 0)
    target = Path(combined.__file__).resolve().parent.parent / "resources" / combined.SETS_FILE
    header = ("# Experiment 3, draw 0 (the project's Table I): 6 sets of 10 real objects per "
              "action, one correct each.\n# Written by `python -m toolsub.experiments exp3 "
              "--write-sets` from toolsub.experiments.combined.draw(..., 0); do not edit.\n")
    write_atomically(target, (header + frame.to_csv(index=False)).encode())
    print(f"wrote {target}: {frame.groupby(['action', 'set']).ngroups} sets")


def _inputs_code(settings: Settings) -> dict:
    """The code fingerprints of the experiment-1 and -2 runs whose models this run reads."""
    out = {}
    for name in ("exp1", "exp2"):
        run = settings.results / name / "run.json"
        out[name] = json.loads(run.read_text()).get("code") if run.is_file() else None
    return out


def main(settings: Settings | None = None, argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m toolsub.experiments exp3",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--write-sets", action="store_true",
                        help="write the committed draw-0 sets and stop")
    if parser.parse_args(argv).write_sets:
        return write_sets()
    settings = settings or Settings.from_env()
    driver_code = CODE.driver()  # the code as it was when the run began
    draws = settings.extra_draws()
    out = settings.results / "exp3"
    watch = Stopwatch()
    real = datasets.real_objects()
    with watch("features and scores"):
        sources = model_sets(settings)
        scores = object_scores(real, sources, settings.quick)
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
    write_run(run_record(settings, {}, watch.seconds, {
        "experiment": 3, "draws": draws, "sets": sets_source, "sets_seed": combined.SETS_SEED,
        "inputs_code": _inputs_code(settings),
        "sources": sorted(f"{name} seed {seed}" for name, seed in sources)},
        code=driver_code), out / "run.json")
    shown = summary[summary["protocol"] == paper_pipeline()[0]]
    print(shown[["method", "condition", "rank", "hit@1", "hit@5", "hit@1_draws_mean",
                 "paper_hit@1"]].to_string(index=False))
    print(f"wrote {out}/ in {sum(watch.seconds.values()):.0f} s")
