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

Every declared source (``toolsub/resources/exp3_sources.csv``) is shown under every fusion
and the variant for real objects is selected on training-side data only
(:mod:`toolsub.experiments.selection`); what decides the ranking is taken apart by
:mod:`toolsub.experiments.decomposition`; the real scans are set beside the simulated views by
:mod:`toolsub.experiments.scans`.

Writes ``results/exp3/``: ``scores.csv`` (per object: protocol = shape features, method =
source, seed, action, item, label, the shape, material and combined scores, the other
fusions' scores and the oracle material), ``criterion.csv`` and ``platt.csv`` (training side),
``variants.csv`` (every source x fusion, selected and best in hindsight marked),
``decomposition.csv``, ``decomposition_actions.csv``, ``ground_truth_materials.csv``,
``material_real.csv``, ``object_failures.csv``, ``scan_statistics.csv``,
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
from toolsub.experiments import combined, decomposition, methods, robust, scans, selection
from toolsub.experiments.fingerprint import ExperimentCode, write_run
from toolsub.experiments.material import material_step
from toolsub.experiments.runner import Stopwatch, read_model_index, run_record, write_frame
from toolsub.experiments.settings import Settings
from toolsub.experiments.summary import write_statistics
from toolsub.features.steps import SCIO_WAVELENGTHS, EsfStep, MemoisedStep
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

def native_shape_step(method: methods.Method, quick: bool):
    """The feature step a shape method's scorer was trained on."""
    if method.shape_input in ("authors-esf", "superquadric"):
        return EsfStep(seed=0, draws=1)
    return robust.shape_step(method, quick)


def source_features(source: methods.Source) -> str:
    """The protocol (shape features) a source is judged at: the authors' ESF rows for a shape
    scorer trained on them, else toolsub's own features of the clouds."""
    return "authors-esf" if methods.get(source.shape).shape_input == "authors-esf" \
        else "toolsub-esf-stable"


def feature_variants(source: methods.Source) -> dict[str, int | None]:
    """The protocols a source is scored at: all of :data:`FEATURE_VARIANTS` for the ESF
    scorers of the paper's layout, its own features alone for the real-object methods."""
    method = methods.get(source.shape)
    if method.views == "above":
        return {"toolsub-esf-stable": None}
    return FEATURE_VARIANTS


def model_sets(settings: Settings) -> dict[tuple[str, int], ModelSet]:
    """Per (source, seed), the source's model set; sources whose models are not all there
    (a method left out by METHODS) are skipped."""
    released = published.model_set()
    index = model_indexes(settings)
    out = {}
    for source in methods.sources():
        for seed in (settings.seeds if source.seeded else (0,)):
            models = source_model_set(source, seed, released, index, settings.quick)
            if models is not None:
                out[source.name, seed] = models
    if not any(methods.source(name).seeded for name, _ in out):
        raise MissingDataError(f"no seed has a complete trained source in {settings.results}: "
                               f"run `make exp1 exp2`")
    return out


def source_model_set(source: methods.Source, seed: int, released: ModelSet, index: dict,
                     quick: bool = False, fusions: dict | None = None) -> ModelSet | None:
    """One source's model set at ``seed`` (None if a model is missing): its shape scorers of
    experiment 1 and material scorers of experiment 2 (``index``: their model indexes), each
    with its feature step; ``fusions`` per action (the paper's product by default)."""
    models = []
    for action in ACTIONS:
        shape = _modality(methods.get(source.shape), "shape", action, seed, released,
                          index["exp1"], quick)
        material = _modality(methods.get(source.material), "material", action, seed,
                             released, index["exp2"], quick)
        if shape is None or material is None:
            return None
        models.append(ToolModel(action, shape, material, (fusions or {}).get(action)))
    return ModelSet(models, name=f"{source.name} seed {seed}")


def model_indexes(settings: Settings) -> dict[str, dict]:
    """The model indexes of experiments 1 and 2 (refused when either is missing)."""
    index = {"exp1": read_model_index(settings.results / "exp1" / "models"),
             "exp2": read_model_index(settings.results / "exp2" / "models")}
    if not index["exp1"] or not index["exp2"]:
        raise MissingDataError(f"{settings.results}/exp1/models/index.json or "
                               f"{settings.results}/exp2/models/index.json is missing: run "
                               f"`make exp1 exp2` first")
    return index


def _modality(method: methods.Method, modality: str, action: str, seed: int,
              released: ModelSet, index: dict, quick: bool) -> ModalityModel | None:
    if method.released:
        return getattr(released[action], modality)
    seed = seed if method.seeded else 0  # an unseeded method ran (and saved) once, as seed 0
    stem = f"{method.name}-clean-{action}-seed{seed}" if modality == "shape" else \
        f"{method.name}-{'all' if method.all_actions else action}-seed{seed}"
    path = index.get(stem)
    if path is None or not path.is_file():
        return None
    step = native_shape_step(method, quick) if modality == "shape" else \
        material_step(method, SCIO_WAVELENGTHS)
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


def _variant_model(model: ToolModel, draws: int | None, quick: bool, memo: dict) -> ToolModel:
    """``model`` with its shape step set for a feature variant (rows remembered in ``memo``
    across the many models that score the same clouds): an ESF scorer's ESF at the variant's
    draws; any other step (descriptor blocks, one protocol) as the scorer was trained on it."""
    if draws == 0:
        return model  # the candidates carry the authors' ESF rows: no step runs
    step = model.shape.step
    if isinstance(step, EsfStep):
        stable = robust.QUICK_STEP if quick else robust.STABLE_STEP
        step = EsfStep(seed=step.seed, draws=draws or stable.draws)
    return ToolModel(model.action, ModalityModel(model.shape.scorer, MemoisedStep(step, memo),
                                                 model.shape.training_data), model.material,
                     model.fusion)


def object_scores(real, sets: dict[tuple[str, int], ModelSet], platt: pd.DataFrame | None,
                  quick: bool = False) -> pd.DataFrame:
    """Shape, material and combined score of every real object, per feature variant, source,
    seed and action, each from ``ToolModel.score``; beside them the other fusions' scores
    (:mod:`toolsub.fusion`) and the oracle material (1 where the true material suits)."""
    frames, memo = [], {}
    pools = {v: candidates(real, v) for v in FEATURE_VARIANTS}
    materials_of = dict(zip(real.names, real.materials))
    for (name, seed), models in sets.items():
        source = methods.source(name)
        shape_method = methods.get(source.shape)
        for action in models.actions:
            labels = [int(action in acts) for acts in real.actions]
            oracle = decomposition.oracle_column(real.names, [action] * len(real.names),
                                                 materials_of)
            for variant, draws in feature_variants(source).items():
                scored = _variant_model(models[action], draws, quick, memo).score(
                    pools[variant], n_jobs=-1)
                frame = pd.DataFrame({
                    "protocol": variant, "method": name, "seed": seed, "action": action,
                    "item": scored.names, "label": labels, "shape": scored.shape,
                    "material": scored.material, "score": scored.combined, "oracle": oracle,
                    "oracle_combined": scored.shape * oracle})
                for kind in ("soft", "calibrated"):
                    fusion = selection.fusion_for(kind, platt, source.shape,
                                                  seed if shape_method.seeded else 0, action)
                    frame[kind] = fusion.combine(scored.shape, scored.material)[0]
                frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def material_scores(real, settings: Settings) -> pd.DataFrame:
    """Every material method's scores of the 30 real readings, per seed and action (its
    models as experiment 2 saved them, the released networks as released), with the
    oracle, and the predicted material of the classifiers."""
    released = published.model_set()
    index = model_indexes(settings)["exp2"]
    materials_of = dict(zip(real.names, real.materials))
    candidates_ = [Candidate(n, spectrum=s, wavelengths=real.wavelengths)
                   for n, s in zip(real.names, real.spectra)]
    frames = []
    for method in methods.for_experiment("exp2"):
        for seed in method.seeds(settings.seeds):
            for action in ACTIONS:
                part = _modality(method, "material", action, seed, released, index,
                                 settings.quick)
                if part is None:
                    break
                scored = ToolModel(action, material=part).score(candidates_)
                predicted = part.scorer.predict_material(
                    part.step(real.spectra, real.wavelengths)) if method.all_actions else None
                frames.append(pd.DataFrame({
                    "method": method.name, "seed": seed, "action": action, "item": real.names,
                    "material": scored.material, "true": real.materials,
                    "predicted": predicted if predicted is not None else [None] * len(real.names),
                    "oracle": decomposition.oracle_column(real.names, [action] * len(real.names),
                                                          materials_of)}))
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
    """Draw 0, for each protocol x method: the paper's four conditions compared over the 36
    sets."""
    first = metrics[(metrics["draw"] == 0) &
                    metrics["condition"].isin(combined.PAPER_CONDITIONS)].copy()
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


def _exp1_views(settings: Settings) -> pd.DataFrame:
    """Experiment 1's scores of its test objects' simulated views (the criterion's data)."""
    path = settings.results / "exp1" / "views_scores.csv"
    if not path.is_file():
        raise MissingDataError(f"{path} is missing: run `make exp1` first")
    return pd.read_csv(path)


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
    with watch("the training-side criterion"):
        # Everything chosen is chosen here, before a real object is read.
        views = _exp1_views(settings)
        crit = selection.criterion(views)
        platt = selection.platt_table(views)
        chosen_source = selection.select(crit)
        write_frame(crit, out / "criterion.csv")
        write_frame(platt, out / "platt.csv")
        write_frame(pd.DataFrame([{"source": chosen_source,
                                   "fusion": selection.SELECTED_FUSION}]),
                    out / "selected.csv")
    with watch("features and scores"):
        sources = model_sets(settings)
        scores = object_scores(real, sources, platt, settings.quick)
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
    with watch("variants and decomposition"):
        features = {s.name: source_features(s) for s in methods.sources()}
        variants = selection.variants_table(metrics, crit, features, chosen_source)
        write_frame(variants, out / "variants.csv")
        overall, per_action = decomposition.decomposition(metrics, features)
        write_frame(overall, out / "decomposition.csv")
        write_frame(per_action, out / "decomposition_actions.csv")
        write_frame(decomposition.ground_truth_materials(real), out / "ground_truth_materials.csv")
        write_frame(decomposition.material_accuracy(material_scores(real, settings)),
                    out / "material_real.csv")
        shown = [(*paper_pipeline(), "combined"),
                 (features[chosen_source], chosen_source,
                  selection.FUSION_CONDITIONS[selection.SELECTED_FUSION])]
        write_frame(decomposition.object_failures(metrics, scores, shown),
                    out / "object_failures.csv")
        write_frame(scans.scan_statistics(real, settings.quick), out / "scan_statistics.csv")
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
    print(variants[["source", "fusion", "criterion_hit@1", "hit@1", "hit@5", "rank",
                    "selected", "hindsight"]].to_string(index=False))
    print(f"wrote {out}/ in {sum(watch.seconds.values()):.0f} s")
