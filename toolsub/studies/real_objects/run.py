"""The real-object study (``make real-objects``): shape scorers for partial clouds, the declared
variants for the 30 real objects, chosen on training-side data only, and what decides them.

    python -m toolsub.runs real-objects        # needs results/exp1 and results/exp2
    QUICK=1 python -m toolsub.runs real-objects

Beyond the paper, so not in ``make exp1 exp2 exp3``; it reads the paper runs' models where it
needs them (the released and retrained networks beside its own scorers). In order:

1. **Shape**: the study's shape methods (:mod:`toolsub.studies.real_objects.methods`) trained
   and scored as experiment 1 does (:func:`toolsub.experiments.exp1.run_shape_methods`), into
   ``results/real_objects/shape/``; each scores the test objects' simulated views too, and so
   do the paper's shape methods, from experiment 1's saved models (``paper_views``).
2. **Material**: the study's material methods as experiment 2 does, into
   ``results/real_objects/material/``.
3. **The training-side criterion** (:mod:`~toolsub.studies.real_objects.criterion`): every
   shape method's Hit@1 over sets of simulated views from above of experiment 1's test
   objects and over sets of views of the held-out household objects made in code
   (:mod:`~toolsub.studies.real_objects.generated_criterion`), their mean the criterion that
   chooses, the Platt maps, and the selected variant, written before any real object is
   read; then the second criterion, grouped cross-validation over every labelled training
   tool (reported, not used to choose).
4. **The real objects**: every source (the paper's and the study's) scored through
   ``ToolModel.score`` as experiment 3 does, under every fusion, with the oracle material;
   Table I per source, the variants table (selected, best in hindsight), the decomposition,
   the material channel on real readings, the scans beside the simulated views, statistics.

Writes ``results/real_objects/``: ``criterion.csv``, ``criterion_generated.csv`` (the views
of the held-out household objects: :mod:`~toolsub.studies.real_objects.generated_criterion`),
``selection.csv`` (the criterion that chooses), ``criterion_cv.csv`` (the second,
cross-validated criterion: :mod:`~toolsub.studies.real_objects.cross_validation`),
``platt.csv``, ``selected.csv``,
``scores.csv``, ``sets.csv``, ``set_metrics.csv``, ``summary.csv``, ``variants.csv``,
``decomposition.csv``, ``decomposition_actions.csv``, ``ground_truth_materials.csv``,
``material_real.csv``, ``object_failures.csv``, ``scan_statistics.csv``, ``anova.csv``,
``posthoc.csv``, ``tukey.csv``, ``significant.csv``, ``sources_posthoc.csv``, ``run.json``.
"""

from __future__ import annotations

import pandas as pd

from toolsub import datasets, published, stats
from toolsub.experiments import exp1, exp2, exp3, methods
from toolsub.experiments.fingerprint import ExperimentCode
from toolsub.experiments.record import run_record, write_run
from toolsub.experiments.runner import cell_totals, read_model_index
from toolsub.io.files import staged_files
from toolsub.io.writers import write_frame
from toolsub.progress import Stopwatch
from toolsub.experiments.settings import Settings
from toolsub.experiments.summary import write_statistics
from toolsub.studies.real_objects import (banks, criterion, cross_validation, decomposition,
                                          generated, generated_criterion, paper_views, scans)
from toolsub.studies.real_objects import material_cells as study_material_cells
from toolsub.studies.real_objects import shape_cells as study_shape_cells
from toolsub.studies.real_objects.cue_weights import cue_weights
from toolsub.studies.real_objects import FOLDER
from toolsub.studies.real_objects.methods import STUDY
from toolsub.toolmodel import Candidate, ToolModel
from toolsub.results import RUN_RECORD, SUMMARY, MODELS, run_folder

#: The code of the study's cells (the paper's cell functions and the study's features) and of
#: its driver.
SHAPE_CODE = ExperimentCode(cells_module=study_shape_cells.__name__, driver_module=__name__,
                            version=1)
MATERIAL_CODE = ExperimentCode(cells_module=study_material_cells.__name__,
                               driver_module=__name__, version=1)
CODE = ExperimentCode(cells_module=__name__, driver_module=__name__, version=1)
CV_CODE = ExperimentCode(cells_module=cross_validation.__name__, driver_module=__name__,
                         version=1)
GENERATED_CODE = ExperimentCode(cells_module=generated_criterion.__name__,
                                driver_module=__name__, version=1)


def study_indexes(settings: Settings) -> dict[str, dict]:
    """The model indexes of the paper's runs and the study's, merged per experiment kind."""
    paper = exp3.model_indexes(settings.results)
    folder = run_folder(settings.results, FOLDER)
    return {"exp1": {**paper["exp1"], **read_model_index(folder / "shape" / MODELS)},
            "exp2": {**paper["exp2"], **read_model_index(folder / "material" / MODELS)}}


def study_sources() -> tuple[methods.Source, ...]:
    """The paper's sources, then the study's declared ones."""
    return methods.sources() + methods.sources(STUDY)


def fusion_columns(platt: pd.DataFrame, materials_of: dict[str, str]):
    """The ``extra`` hook of :func:`toolsub.experiments.exp3.object_scores`: the other
    fusions' scores and the oracle material (1 where the true material suits the action)."""
    def extra(frame, source, seed, action, scored):
        shape_method = methods.get(source.shape)
        oracle = decomposition.oracle_column(scored.names, [action] * len(scored.names),
                                             materials_of)
        frame["oracle"] = oracle
        frame["oracle_combined"] = scored.shape * oracle
        for kind in ("soft", "calibrated"):
            fusion = criterion.fusion_for(kind, platt, source.shape,
                                          seed if shape_method.seeded else 0, action)
            frame[kind] = fusion.combine(scored.shape, scored.material)[0]
        return frame
    return extra


def material_scores(real, settings: Settings, indexes: dict) -> pd.DataFrame:
    """Every material method's scores of the 30 real readings (the paper's and the study's),
    per seed and action, with the oracle, and the predicted material of the classifiers."""
    released = published.model_set()
    materials_of = dict(zip(real.names, real.materials))
    candidates = [Candidate(n, spectrum=s, wavelengths=real.wavelengths)
                  for n, s in zip(real.names, real.spectra)]
    frames = []
    for method in methods.for_experiment("exp2") + methods.for_experiment("exp2", study=STUDY):
        for seed in method.seeds(settings.seeds):
            for action in datasets.action_table().actions:
                part = exp3.load_modality(method, "material", action, seed, released,
                                          indexes["exp2"])
                if part is None:
                    break
                scored = ToolModel(action, material=part).score(candidates)
                predicted = part.scorer.predict_material(
                    part.step(real.spectra, real.wavelengths)) if method.all_actions else None
                frames.append(pd.DataFrame({
                    "method": method.name, "seed": seed, "action": action, "item": real.names,
                    "material": scored.material, "true": real.materials,
                    "predicted": predicted if predicted is not None else [None] * len(real.names),
                    "oracle": decomposition.oracle_column(real.names, [action] * len(real.names),
                                                          materials_of)}))
    return pd.concat(frames, ignore_index=True)


def compared_sources() -> list[tuple[str, str]]:
    """(features, source) pairs compared with one another: the paper's pipeline, and every
    compared source of the study on toolsub's stable ESF."""
    return [exp3.paper_pipeline()] + [("toolsub-esf-stable", s.name)
                                      for s in methods.sources(STUDY) if s.compared]


def source_comparison(metrics: pd.DataFrame) -> pd.DataFrame:
    """The compared sources against each other, per condition (combined, shape) and metric:
    paired t-tests with Holm's correction over every set of every draw (a source's seeds
    averaged per set)."""
    frame = metrics.assign(source=metrics["features"] + ":" + metrics["method"])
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


def run_scorers(settings: Settings, out) -> dict:
    """Steps 1 and 2: the study's shape and material methods, and the paper's shape methods
    on the simulated views. Returns the run.json fields of each."""
    shape_methods = methods.for_experiment("exp1", settings.methods, study=STUDY)
    actions = datasets.action_table().actions
    made = generated.labelled_for(actions)
    shape_methods, left = generated.runnable(shape_methods, actions)
    if left:
        print(f"left out: {', '.join(left)} (the household objects are labelled for "
              f"{', '.join(generated.ACTIONS)} only; this data set's actions are "
              f"{', '.join(actions)})")
    features_watch = Stopwatch()
    feature_cells: dict = {}
    prepared = exp1.prepare_features(settings, shape_methods,
                                     str(datasets.data_root().resolve()), out / "shape",
                                     SHAPE_CODE.cells(), features_watch, "real-objects",
                                     tally=feature_cells)
    # Each sub-run's tables are moved into its folder whole when it ends (its caches stay).
    with staged_files(out / "shape") as shape_tables:
        _, shape_fields, shape_watch = exp1.run_shape_methods(
            settings, shape_methods, out / "shape", SHAPE_CODE.cells(), "real objects: shape",
            experiment="real-objects", prepared=prepared, work=study_shape_cells.work,
            tables=shape_tables)
        views = paper_views.run(settings, out / "shape", SHAPE_CODE.cells(),
                                tally=feature_cells, tables=shape_tables)
        if made:
            generated_rows, held_out = generated_criterion.run(
                settings, out / "shape", SHAPE_CODE.cells(), GENERATED_CODE.cells(),
                tally=feature_cells)
            paper_views.add_view_rows(generated_rows, shape_tables)
        else:
            held_out = {"cells": None, "held_out_views": 0}
    with staged_files(out / "material") as material_tables:
        _, material_fields, material_watch = exp2.run_material_methods(
            settings, methods.for_experiment("exp2", study=STUDY), out / "material",
            MATERIAL_CODE.cells(), "real objects: material", experiment="real-objects",
            work=study_material_cells.work, tables=material_tables)
    return {"shape": shape_fields, "paper_views": views, "generated_criterion": held_out,
            "material": material_fields,
            "features": prepared[0], "feature_cells": feature_cells,
            "seconds": {**{f"shape: {k}": v for k, v in features_watch.seconds.items()},
                        **{f"shape: {k}": v for k, v in shape_watch.seconds.items()},
                        **{f"material: {k}": v for k, v in material_watch.seconds.items()}}}


def main(settings: Settings | None = None, argv=None) -> None:
    settings = settings or Settings.from_env()
    driver_code = CODE.driver()  # the code as it was when the run began
    draws = settings.extra_draws()
    out = run_folder(settings.results, FOLDER)
    scorers = run_scorers(settings, out)
    with staged_files(out, last=(RUN_RECORD,)) as staged:
        variants = _study_tables(settings, out, staged, scorers, draws, driver_code)
    print(variants[["source", "fusion", "criterion_hit@1", "generated_criterion_hit@1",
                    "hit@1", "hit@5", "rank", "selected", "hindsight"]].to_string(index=False))
    print(f"wrote {out}/")


def _study_tables(settings: Settings, folder, out, scorers: dict, draws: int,
                  driver_code: str) -> pd.DataFrame:
    """Steps 3 and 4 into ``out`` (the staging folder of ``folder``, where the sub-runs and
    the caches are): the criterion, the selection, the real objects' tables, run.json."""
    features_of = scorers.pop("features")
    watch = Stopwatch()
    real = datasets.real_objects()
    with watch("the training-side criterion"):
        # Everything chosen is chosen here, before a real object is read.
        views = pd.read_csv(folder / "shape" / "views_scores.csv")
        crit = criterion.criterion(views)
        crit_generated = criterion.criterion(views, input=generated_criterion.INPUT)
        selection = criterion.selection_criterion(crit, crit_generated)
        platt = criterion.platt_table(views)
        chosen_source = criterion.select(selection, methods.sources(STUDY))
        write_frame(crit, out / "criterion.csv")
        write_frame(crit_generated, out / "criterion_generated.csv")
        write_frame(selection, out / "selection.csv")
        write_frame(platt, out / "platt.csv")
        write_frame(pd.DataFrame([{"source": chosen_source,
                                   "fusion": criterion.SELECTED_FUSION}]),
                    out / "selected.csv")
    with watch("the cross-validated criterion"):
        # Training objects only, like the first; reported beside it, never used to choose.
        cv_scores = cross_validation.run(settings, methods.sources(STUDY), folder, features_of,
                                         CV_CODE.cells())
        crit_cv = cross_validation.criterion_cv(cv_scores)
        write_frame(crit_cv, out / "criterion_cv.csv")
    with watch("features and scores"):
        indexes = study_indexes(settings)
        sets = exp3.model_sets(study_sources(), settings, indexes)
        materials_of = dict(zip(real.names, real.materials))
        scores = exp3.object_scores(real, sets, settings.quick,
                                    extra=fusion_columns(platt, materials_of))
        write_frame(scores, out / "scores.csv")
    with watch("sets and metrics"):
        frames, metrics, sets_source = exp3.set_metrics_of(real, scores, draws,
                                                            settings.set_plan())
        write_frame(pd.concat(frames, ignore_index=True), out / "sets.csv")
        write_frame(metrics, out / "set_metrics.csv")
        write_frame(exp3.table_one(metrics), out / SUMMARY)
    with watch("variants and decomposition"):
        features = {s.name: exp3.source_features(s) for s in study_sources()}
        variants = criterion.variants_table(metrics, crit, features, chosen_source,
                                            study_sources(), crit_cv, selection)
        write_frame(variants, out / "variants.csv")
        write_frame(cue_weights(read_model_index(folder / "shape" / MODELS),
                                datasets.action_table().actions), out / "cue_weights.csv")
        overall, per_action = decomposition.decomposition(metrics, features)
        write_frame(overall, out / "decomposition.csv")
        write_frame(per_action, out / "decomposition_actions.csv")
        write_frame(decomposition.ground_truth_materials(real), out / "ground_truth_materials.csv")
        write_frame(decomposition.material_accuracy(material_scores(real, settings, indexes)),
                    out / "material_real.csv")
        shown = [(*exp3.paper_pipeline(), "combined"),
                 (features[chosen_source], chosen_source,
                  criterion.FUSION_CONDITIONS[criterion.SELECTED_FUSION])]
        write_frame(decomposition.object_failures(metrics, scores, shown),
                    out / "object_failures.csv")
        write_frame(scans.scan_statistics(real, settings.quick), out / "scan_statistics.csv")
    with watch("statistics"):
        write_statistics(exp3.statistics(metrics), out)
        write_frame(source_comparison(metrics), out / "sources_posthoc.csv")
    # Every grid of the study counted together, so that a rerun served from the cache keeps
    # the seconds of the run that computed it (write_run's computed_by).
    grids = [scorers["shape"]["cells"], scorers["material"]["cells"],
             scorers["paper_views"]["cells"], scorers["generated_criterion"]["cells"],
             cv_scores.attrs.get("cells"),
             *scorers["feature_cells"].values()]
    write_run(run_record(settings, {}, {**scorers.pop("seconds"), **watch.seconds}, {
        "study": STUDY, "draws": draws, "sets": sets_source, "cells": cell_totals(*grids),
        "cell_code": "+".join(c.cells() for c in (SHAPE_CODE, MATERIAL_CODE, CV_CODE,
                                                  GENERATED_CODE)),
        "cv_cells": cv_scores.attrs.get("cells"),
        "inputs_code": exp3.inputs_code(settings.results), "banks": banks.settings_meta(
            settings.quick), "sources": sorted(f"{name} seed {seed}" for name, seed in sets),
        **scorers}, code=driver_code), out / RUN_RECORD, previous=folder / RUN_RECORD)
    return variants

