"""Experiment 3: combined shape and material reasoning on the 30 real objects (``make exp3``).

    python -m toolsub.runs exp3                 # needs results/exp1 and results/exp2
    python -m toolsub.runs exp3 --write-sets    # (re)write the committed Table I sets
    DRAWS=50 python -m toolsub.runs exp3        # more extra draws for the spread

The paper's score sources (:func:`toolsub.experiments.methods.sources`: the released networks,
the paper's pipeline, and the networks retrained here) each become one
:class:`~toolsub.modelset.ModelSet` per seed: the released networks as ``make data`` writes
them, or the scorers experiments 1 (clean protocol) and 2 fitted, each with the feature step
read back from the model's own manifest (the features it was trained on). The real objects are
:class:`~toolsub.toolmodel.Candidate` s (their clouds, or the authors' ESF rows, and their SCiO
readings) scored by ``ToolModel.score``: the path of ``toolsub rank``, so these numbers
measure what users run. The real-object study (``make real-objects``) scores its own sources
through the same functions.

Writes ``results/exp3/``: ``scores.csv`` (per object: features = the shape features the
objects were scored on, method = source, seed, action, item, label, the shape, material and
combined scores), ``set_metrics.csv`` (rank, hit@1, hit@5 per set and condition, every draw),
``sets.csv``, ``summary.csv`` (Table I: draw 0 and the spread over the extra draws, the paper
beside it), ``anova.csv``, ``posthoc.csv``, ``tukey.csv``, ``significant.csv`` (conditions
compared within each source), ``objects.csv``, ``thumbnails.npz`` and ``run.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from toolsub import datacheck, datasets, published, stats
from toolsub.errors import MissingDataError
from toolsub.experiments import exp3_sets, methods
from toolsub.experiments.fingerprint import ExperimentCode
from toolsub.experiments.material_cells import material_step
from toolsub.experiments.record import run_record, write_run
from toolsub.experiments.runner import read_model_index
from toolsub.io.writers import write_frame
from toolsub.progress import Stopwatch
from toolsub.experiments.settings import Settings
from toolsub.experiments.shape_cells import FEATURES_META
from toolsub.experiments.shape_features import AUTHORS_ESF, features_from_meta
from toolsub.experiments.summary import write_statistics
from toolsub.features.steps import (STABLE_ESF_DRAWS, EsfStep, MemoisedSpectralStep,
                                   MemoisedStep, with_esf_draws)
from toolsub.io.files import staged_files, write_atomically
from toolsub.io.npz_store import load_npz, npz_bytes
from toolsub.metrics import PAPER_SET_PLAN
from toolsub.io.ply import read_points
from toolsub.modelset import ModelSet
from toolsub.models import load_scorer
from toolsub.paper import paper_number
from toolsub.toolmodel import Candidate, ModalityModel, ToolModel
from toolsub.results import RUN_RECORD, SUMMARY, models_folder, run_file, run_folder

#: The code of the cells and the driver; bump ``version`` when a result's meaning changes
#: without its code changing.
CODE = ExperimentCode(cells_module=__name__, driver_module=__name__, version=3)
THUMBNAIL_POINTS = 600
#: The shape features the real objects are scored on (the ``features`` column): the authors'
#: ESF rows, or toolsub's ESF of the clouds with this many draws (None: the stable ESF).
FEATURE_VARIANTS = {"authors-esf": 0, "toolsub-esf": 1, "toolsub-esf-stable": None}
#: The stable ESF's draws (QUICK: one).
STABLE_DRAWS = {False: STABLE_ESF_DRAWS, True: 1}


# --- the sources as model sets ---------------------------------------------------------------

def source_features(source: methods.Source) -> str:
    """The shape features a source is judged at: the authors' ESF rows for a shape scorer
    trained on them, else toolsub's own features of the clouds."""
    return "authors-esf" if methods.get(source.shape).features == AUTHORS_ESF \
        else "toolsub-esf-stable"


def feature_variants(source: methods.Source, real=None) -> dict[str, int | None]:
    """The features a source is scored at: all of :data:`FEATURE_VARIANTS` for a scorer of
    ESF rows (the authors' or the stable ESF of the clouds; the authors' only where ``real``
    has their rows), its own features alone for any other (descriptor blocks)."""
    step = methods.get(source.shape).features.scoring_step()
    if not isinstance(step, EsfStep):
        return {"toolsub-esf-stable": None}
    if real is not None and real.esf is None:   # a data set's own objects: no authors' rows
        return {k: v for k, v in FEATURE_VARIANTS.items() if k != "authors-esf"}
    return FEATURE_VARIANTS


def needs_release(source: methods.Source) -> bool:
    """Whether a source scores through the authors' released networks."""
    return methods.get(source.shape).released or methods.get(source.material).released


def model_sets(sources, settings: Settings, indexes: dict[str, dict]) -> dict[tuple[str, int],
                                                                             ModelSet]:
    """Per (source, seed), the source's model set; sources whose models are not all there
    (a method left out by METHODS) are skipped, and so are those of the released networks
    where the data set has no release for them (:func:`toolsub.datasets.has_release`).
    ``indexes``: the model index of each experiment kind ("exp1", "exp2") per method
    (:func:`model_indexes`)."""
    if not datasets.has_release(readings=True):
        dropped = [s.name for s in sources if needs_release(s)]
        if dropped:
            print(f"left out: the sources of the released networks ({', '.join(dropped)}): "
                  f"they need the authors' data layout with its release")
        sources = [s for s in sources if not needs_release(s)]
    released = published.model_set() if any(needs_release(s) for s in sources) else None
    out = {}
    for source in sources:
        for seed in (settings.seeds if source.seeded else (0,)):
            models = source_model_set(source, seed, released, indexes)
            if models is not None:
                out[source.name, seed] = models
    if not any(methods.source(name).seeded for name, _ in out):
        raise MissingDataError(f"no seed has a complete trained source in {settings.results}: "
                               f"run `make exp1 exp2`")
    return out


def source_model_set(source: methods.Source, seed: int, released: ModelSet, indexes: dict,
                     fusions: dict | None = None) -> ModelSet | None:
    """One source's model set at ``seed`` (None if a model is missing): its shape scorers of
    experiment 1 and material scorers of experiment 2 (``indexes``: their model indexes), each
    with the feature step its manifest records; ``fusions`` per action (the paper's product by
    default)."""
    models = []
    for action in datasets.action_table().actions:
        shape = load_modality(methods.get(source.shape), "shape", action, seed, released,
                              indexes["exp1"])
        material = load_modality(methods.get(source.material), "material", action, seed,
                                 released, indexes["exp2"])
        if shape is None or material is None:
            return None
        models.append(ToolModel(action, shape, material, (fusions or {}).get(action)))
    return ModelSet(models, name=f"{source.name} seed {seed}")


def read_index(folder: Path, experiment: str) -> dict[str, Path]:
    index = read_model_index(folder)
    if not index:
        raise MissingDataError(f"{folder}/index.json is missing: run `make {experiment}` first")
    return index


def model_indexes(results: Path) -> dict[str, dict]:
    """The paper's model indexes of experiments 1 and 2 (refused when either is missing)."""
    return {"exp1": read_index(models_folder(results, "exp1"), "exp1"),
            "exp2": read_index(models_folder(results, "exp2"), "exp2")}


def shape_step(path: Path):
    """The feature step a saved shape model scores clouds with: its features as the manifest
    records them (the features it was trained on), never re-derived."""
    _, meta = load_npz(path)
    if FEATURES_META not in meta:
        raise MissingDataError(f"{path} records no shape features: rerun the experiment that "
                               f"wrote it")
    step = features_from_meta(meta[FEATURES_META]).scoring_step(bool(meta.get("quick")))
    if step is None:
        raise MissingDataError(f"{path}: its features have no step for raw clouds")
    return step


def load_modality(method: methods.Method, modality: str, action: str, seed: int,
                  released: ModelSet, index: dict) -> ModalityModel | None:
    """One fitted model of ``method`` with its feature step (None where it was not saved)."""
    if method.released:
        return getattr(released[action], modality)
    seed = seed if method.seeded else 0  # an unseeded method ran (and saved) once, as seed 0
    stem = f"{method.name}-clean-{action}-seed{seed}" if modality == "shape" else \
        f"{method.name}-{'all' if method.all_actions else action}-seed{seed}"
    path = index.get(stem)
    if path is None or not path.is_file():
        return None
    step = shape_step(path) if modality == "shape" else \
        material_step(method, datasets.material_grid())
    scorer = load_scorer(path)
    return ModalityModel(scorer.for_action(action) if method.all_actions else scorer, step)


# --- scoring the real objects ----------------------------------------------------------------

def candidates(real, variant: str) -> list[Candidate]:
    """The 30 real objects as candidates: the authors' ESF rows or the clouds, and the
    readings."""
    if variant == "authors-esf":
        return [Candidate(n, esf=row, spectrum=s, wavelengths=real.wavelengths)
                for n, row, s in zip(real.names, real.esf, real.spectra)]
    return [Candidate(n, points=read_points(p), spectrum=s, wavelengths=real.wavelengths)
            for n, p, s in zip(real.names, real.cloud_paths, real.spectra)]


def variant_model(model: ToolModel, draws: int | None, quick: bool, memo: dict) -> ToolModel:
    """``model`` with its shape step set for a feature variant (rows remembered in ``memo``
    across the many models that score the same clouds): an ESF scorer's ESF at the variant's
    draws; any other step (descriptor blocks) as the scorer was trained on it. Its material
    step remembers its rows in ``memo`` too (the same readings for every model)."""
    if model.material is not None:
        # The same readings for every model: each material row computed once.
        model = model.with_material_step(MemoisedSpectralStep(model.material.step, memo))
    if draws == 0:
        return model  # the candidates carry the authors' ESF rows: no step runs
    step = with_esf_draws(model.shape.step, draws or STABLE_DRAWS[quick])
    return model.with_shape_step(MemoisedStep(step, memo))


def object_scores(real, sets: dict[tuple[str, int], ModelSet], quick: bool = False,
                  extra=None) -> pd.DataFrame:
    """Shape, material and combined score of every real object, per feature variant, source,
    seed and action, each from ``ToolModel.score``. ``extra(frame, source, seed, action)``
    may add columns (a study's other fusions)."""
    frames, memo, pools = [], {}, {}
    for (name, seed), models in sets.items():
        source = methods.source(name)
        for action in models.actions:
            labels = [int(action in acts) for acts in real.actions]
            for variant, draws in feature_variants(source, real).items():
                if variant not in pools:   # each variant's candidates read once
                    pools[variant] = candidates(real, variant)
                scored = variant_model(models[action], draws, quick, memo).score(
                    pools[variant], n_jobs=-1)
                frame = pd.DataFrame({
                    "features": variant, "method": name, "seed": seed, "action": action,
                    "item": scored.names, "label": labels, "shape": scored.shape,
                    "material": scored.material, "score": scored.combined})
                frames.append(extra(frame, source, seed, action, scored) if extra else frame)
    return pd.concat(frames, ignore_index=True)


# --- tables ---------------------------------------------------------------------------------

def set_metrics_of(real, scores: pd.DataFrame, draws: int,
                   plan: tuple[int, int] = PAPER_SET_PLAN
                   ) -> tuple[list, pd.DataFrame, str]:
    """``(set frames per draw, metrics, where draw 0 came from)`` over draw 0 and ``draws``
    extra draws, each of ``plan`` = (sets per action, objects per set)."""
    first, sets_source = table_sets(real, plan)
    frames = [first] + [exp3_sets.sets_frame(exp3_sets.draw(real.names, real.actions, d,
                                                            *plan), d)
                        for d in range(1, draws + 1)]
    metrics = pd.concat([exp3_sets.evaluate_sets(exp3_sets.sets_from_frame(f),
                                                 int(f["draw"].iloc[0]), scores)
                         for f in frames], ignore_index=True)
    return frames, metrics, sets_source


def table_one(metrics: pd.DataFrame) -> pd.DataFrame:
    """Per features x source x condition: draw 0 (mean over its 36 sets and the seeds) and
    the spread of that mean over the extra draws, with the paper's number beside it."""
    per_draw = metrics.groupby(["features", "method", "condition", "draw"], as_index=False)[
        ["rank", "hit@1", "hit@5"]].mean()
    rows = []
    for (features, method, condition), part in per_draw.groupby(
            ["features", "method", "condition"]):
        first = part[part["draw"] == 0].iloc[0]
        extra = part[part["draw"] > 0]
        row = {"features": features, "method": method, "condition": condition,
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
    table["condition"] = pd.Categorical(table["condition"], categories=exp3_sets.CONDITIONS)
    table = table.sort_values(["features", "method", "condition"]).reset_index(drop=True)
    table["condition"] = table["condition"].astype(str)
    return table


def statistics(metrics: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """Draw 0, for each features x source: the paper's four conditions compared over the 36
    sets."""
    first = metrics[(metrics["draw"] == 0) &
                    metrics["condition"].isin(exp3_sets.PAPER_CONDITIONS)].copy()
    first["subject"] = first["action"] + ":" + first["set"].astype(str)
    out = {"anova": [], "posthoc": [], "tukey": []}
    for (features, method), part in first.groupby(["features", "method"]):
        for metric in ("rank", "hit@1", "hit@5"):
            labels = {"features": features, "method": method, "metric": metric}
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


def exp3_rows(sources=None) -> list[tuple[str, str]]:
    """(shape features, source) rows of experiment 3's table: each source (default: the
    paper's) on the features its shape scorer was trained on, and the paper's pipeline on
    toolsub's ESF too."""
    paper = methods.paper_source().name
    rows = []
    for source in methods.sources() if sources is None else sources:
        rows.append((source_features(source), source.name))
        if source.name == paper:
            rows += [("toolsub-esf", paper), ("toolsub-esf-stable", paper)]
    paper_features = paper_pipeline()[0]
    return sorted(set(rows), key=lambda r: (r[0] != paper_features, r[0], rows.index(r)))


def thumbnails(real, path: Path) -> None:
    """A few hundred points of each real cloud (seeded), for the ranking figure."""
    rng = np.random.default_rng(0)
    arrays = {}
    for name, cloud_path in zip(real.names, real.cloud_paths):
        points = read_points(cloud_path)
        keep = rng.choice(len(points), min(THUMBNAIL_POINTS, len(points)), replace=False)
        arrays[name] = points[np.sort(keep)].astype(np.float32)
    write_atomically(path, npz_bytes(arrays))


def table_sets(real, plan: tuple[int, int] = PAPER_SET_PLAN
               ) -> tuple[pd.DataFrame, str]:
    """Draw 0: the committed file when it fits these objects and the paper's set plan, else
    drawn afresh (a user's own data set, other SETS or SET_SIZE), and which one was used."""
    fresh = exp3_sets.sets_frame(exp3_sets.draw(real.names, real.actions, 0, *plan), 0)
    if plan != PAPER_SET_PLAN:
        return fresh, f"drawn ({plan[0]} sets of {plan[1]} per action)"
    try:
        committed = exp3_sets.committed_sets()
    except FileNotFoundError:
        return fresh, "drawn (no committed sets)"
    if set(committed["object"]) <= set(real.names):
        return committed, "committed file toolsub/resources/exp3_sets.csv"
    return fresh, "drawn (the committed sets name objects this data set lacks)"


def write_sets() -> None:
    """Write draw 0 (the project's Table I sets) into the package's resources."""
    real = datasets.real_objects()
    frame = exp3_sets.sets_frame(exp3_sets.draw(real.names, real.actions, 0), 0)
    target = Path(exp3_sets.__file__).resolve().parent.parent / "resources" / \
        exp3_sets.SETS_FILE
    header = ("# Experiment 3, draw 0 (the project's Table I): 6 sets of 10 real objects per "
              "action, one correct each.\n# Written by `python -m toolsub.runs exp3 "
              "--write-sets` from toolsub.experiments.exp3_sets.draw(..., 0); do not edit.\n")
    write_atomically(target, (header + frame.to_csv(index=False)).encode())
    print(f"wrote {target}: {frame.groupby(['action', 'set']).ngroups} sets")


def inputs_code(results: Path, names=("exp1", "exp2")) -> dict:
    """The code fingerprints of the runs whose models a run reads."""
    out = {}
    for name in names:
        run = run_file(results, name, RUN_RECORD)
        out[name] = json.loads(run.read_text()).get("code") if run.is_file() else None
    return out


def main(settings: Settings | None = None, argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m toolsub.runs exp3",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--write-sets", action="store_true",
                        help="write the committed draw-0 sets and stop")
    if parser.parse_args(argv).write_sets:
        return write_sets()
    settings = settings or Settings.from_env()
    datacheck.require("exp3", set_plan=settings.set_plan())  # every problem of its data, first
    driver_code = CODE.driver()  # the code as it was when the run began
    draws = settings.extra_draws()
    out = run_folder(settings.results, "exp3")
    with staged_files(out, last=(RUN_RECORD,)) as staged:
        watch, summary = _tables(settings, staged, draws, driver_code)
    shown = summary[summary["condition"].isin(exp3_sets.PAPER_CONDITIONS)]
    print(shown[["features", "method", "condition", "hit@1", "hit@5", "rank"]].to_string(
        index=False))
    print(f"wrote {out}/ in {sum(watch.seconds.values()):.0f} s")


def _tables(settings: Settings, out: Path, draws: int, driver_code: str):
    """Experiment 3's files into ``out`` (the staging folder): ``(stopwatch, summary)``."""
    watch = Stopwatch()
    real = datasets.real_objects()
    with watch("features and scores"):
        sources = model_sets(methods.sources(), settings, model_indexes(settings.results))
        scores = object_scores(real, sources, settings.quick)
        write_frame(scores, out / "scores.csv")
    with watch("sets and metrics"):
        frames, metrics, sets_source = set_metrics_of(real, scores, draws, settings.set_plan())
        write_frame(pd.concat(frames, ignore_index=True), out / "sets.csv")
        write_frame(metrics, out / "set_metrics.csv")
        summary = table_one(metrics)
        write_frame(summary, out / SUMMARY)
    with watch("statistics and thumbnails"):
        write_statistics(statistics(metrics), out)
        thumbnails(real, out / "thumbnails.npz")
        write_frame(pd.DataFrame({"item": real.names, "material": real.materials,
                                  "actions": [" ".join(a) for a in real.actions]}),
                    out / "objects.csv")
    write_run(run_record(settings, {}, watch.seconds, {
        "experiment": 3, "draws": draws, "sets": sets_source,
        "set_plan": list(settings.set_plan()),
        "sets_seed": exp3_sets.SETS_SEED, "inputs_code": inputs_code(settings.results),
        "sources": sorted(f"{name} seed {seed}" for name, seed in sources)},
        code=driver_code), out / RUN_RECORD)
    return watch, summary
