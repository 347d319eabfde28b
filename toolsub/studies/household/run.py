"""The household study (``make household``): objects made in code, labelled by tests of their
function, seen through the data set's rig, and shape learners trained on those views alone,
measured on the real objects' sets.

    python -m toolsub.runs household                 # 100 objects a family, 2 views each
    OBJECTS=50 VIEWS=1 python -m toolsub.runs household
    QUICK=1 python -m toolsub.runs household          # 10 objects a family: code paths only

Steps, each declared before it met a real object:

1. the rig (:func:`~toolsub.studies.household.rig.rig_from_scans`) from the real scans'
   clouds, their labels unread;
2. ``OBJECTS`` objects per family (:mod:`~toolsub.studies.household.generate`, seeded by the
   first seed), each labelled by :func:`~toolsub.studies.household.labels.label_object` and
   seen ``VIEWS`` times through the rig; each view's features: the extents, the functional
   cues and the parts (:class:`toolsub.features.descriptors.DescriptorStep`) and the
   gravity-aware cues along the rig's up (:func:`toolsub.features.cues.gravity_cue_row`);
3. the learners of :data:`LEARNERS`, per action, on every view (an object's views one group;
   those marked so also on :data:`AUTHORS_VIEWS` views from above of each of the authors'
   labelled training tools), and the point network
   (:mod:`~toolsub.studies.household.pointnet`, one for the six actions);
   the criterion: their Hit@1 over sets drawn like experiment 3's from generated objects held
   out by :data:`FOLDS` folds by object (one suitable and nine others, each shown as one of its
   views), never the real objects;
4. each learner refitted on every generated view scores the real objects' clouds (in metres,
   in the camera's frame, the same features), ranked shape-only over experiment 3's sets
   (draw 0 and the extra draws).

Writes ``results/household/``: ``objects.csv`` (name, family, drawn parameters, the six labels
and what each test measured), ``label_shares.csv`` (per family and action, the share labelled
suitable), ``views.csv`` (per view its points and the real scans' statistics beside them),
``criterion.csv``, ``scores.csv`` (real objects' shape scores), ``set_metrics.csv``,
``summary.csv`` (per learner: the criterion, Hit@1, Hit@5 and rank on the real objects) and
``run.json`` (the rig, the counts, the seconds).
"""

from __future__ import annotations

import os

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.environment import whole_number
from toolsub.errors import ToolsubError
from toolsub.experiments import exp3
from toolsub.experiments.fingerprint import ExperimentCode
from toolsub.experiments.record import run_record, write_run
from toolsub.experiments.settings import Settings
from toolsub.features.steps import Features
from toolsub.intervals import extra_draws, hit_intervals
from toolsub.io.files import staged_files
from toolsub.io.ply import read_points
from toolsub.io.writers import write_frame
from toolsub.metrics import set_metrics_of_sets
from toolsub.progress import Stopwatch, progress_bar
from toolsub.results import RUN_RECORD, SUMMARY, run_folder
from toolsub.studies.household import FOLDER
from toolsub.studies.household.families import FAMILIES
from toolsub.studies.household.labels import ACTIONS
from toolsub.studies.household.pointnet import EPOCHS, PointNetScorer, view_points
from toolsub.studies.household.records import (LEARNERS, STEP, columns, object_record,
                                              real_clouds, view_row)
from toolsub.studies.household.rig import Rig, rig_from_scans
from toolsub.workers import in_workers, usable_cores

CODE = ExperimentCode(cells_module="toolsub.studies.household.labels", driver_module=__name__,
                      version=1)
OBJECTS, QUICK_OBJECTS = 100, 10
VIEWS, QUICK_VIEWS = 2, 1
FOLDS = 3
#: The features column of the study's scores (one kind: the views' rows).
FEATURES = "household views"
#: Sets per action and fold of the criterion (each one suitable object and nine others).
CRITERION_SETS = 20
#: Views from above of each of the authors' training tools (the shipped method's views,
#: :data:`toolsub.shape_methods.ABOVE_VIEW_SETTINGS`, the first of them).
AUTHORS_VIEWS = 2
#: The point network (:mod:`toolsub.studies.household.pointnet`): one network for the six
#: actions on each view's points in its gravity frame; QUICK trains it for a few epochs only.
POINTNET = "pointnet"
QUICK_EPOCHS = 3
#: Every learner, in the tables' order.
LEARNER_NAMES = (*LEARNERS, POINTNET)


def check_actions(actions) -> None:
    """The study's tests of function are the six actions' (:data:`ACTIONS`): a data set whose
    action table names others is refused before any work, saying which."""
    if set(actions) != set(ACTIONS):
        raise ToolsubError(f"the household study tests objects for {', '.join(ACTIONS)}; this "
                           f"data set's actions are {', '.join(actions)}: the study runs on a "
                           f"data set with those six actions (tests of function for another "
                           f"action are code in toolsub/studies/household/labels.py)")


def generated(settings: Settings, rig: Rig, objects: int, views: int) -> list[dict]:
    seed = settings.seeds[0]
    tasks = [(family, k, seed, rig, views) for k in range(objects) for family in FAMILIES]
    workers = min(settings.jobs, usable_cores())
    bar = progress_bar(len(tasks), show=os.isatty(2), unit="object", desc="household objects")
    records = in_workers(object_record, tasks, workers, done=lambda _: bar.update())
    bar.close()
    return records


def learner(name: str, seed: int):
    """Learner ``name``'s scorer, unfitted, seeded."""
    entry = LEARNERS[name]
    return entry.scorer(**entry.params, random_state=seed, feature_kind=f"household:{name}")


def feature_columns(name: str, width: int) -> np.ndarray:
    """The columns of the feature groups learner ``name`` reads, of a row of ``width``."""
    groups = LEARNERS[name].groups
    descriptors = STEP.width()
    keep = []
    if "descriptors" in groups:
        keep += list(range(descriptors))
    if "gravity" in groups:
        keep += list(range(descriptors, width))
    return np.array(keep)


def training_table(records: list[dict]):
    """``(X, clouds, objects, labels per action)``: one row per view, its features and the
    points the point network takes."""
    views = [len(r["rows"]) for r in records]
    objects = np.repeat([r["name"] for r in records], views)
    labels = {a: np.repeat([r[a] for r in records], views) for a in ACTIONS}
    return (np.concatenate([r["rows"] for r in records]),
            np.concatenate([r["clouds"] for r in records]), objects, labels)


def authors_record(task) -> np.ndarray:
    """The descriptor rows of :data:`AUTHORS_VIEWS` views from above of one of the authors'
    training tools (``task``: its file name, and whether the run is QUICK)."""
    from toolsub.shape_methods import cloud_and_views, view_settings

    name, quick = task
    points = read_points(datasets.cloud_path(name)).astype(np.float64)
    views = cloud_and_views(points, view_settings("above", quick), name)[1:1 + AUTHORS_VIEWS]
    return np.array([STEP.row(v, name) for v in views])


def authors_table(settings: Settings, quick: bool = False):
    """``(rows, objects, labels per action)`` of the authors' training tools' views: labels 1
    or 0 where the action's clean training table labels the tool, -1 where it does not."""
    tables = {a: datasets.shape_train(a, clean=True) for a in ACTIONS}
    names = sorted({n for t in tables.values() for n in t.objects})
    if quick:
        names = names[::25]
    workers = min(settings.jobs, usable_cores())
    rows = in_workers(authors_record, [(n, quick) for n in names], workers)
    objects = np.repeat(names, [len(r) for r in rows])
    labels = {}
    for action, table in tables.items():
        of = {n: int(v) for n, v in zip(table.objects, table.labels, strict=True)}
        labels[action] = np.array([of.get(o, -1) for o in objects])
    return np.concatenate(rows), objects, labels


def _with_authors(name, X, objects, y, authors, action):
    """The training rows of learner ``name`` for ``action``: the generated views' rows, and
    where the learner takes them, the authors' labelled tools' views (their columns)."""
    cols = feature_columns(name, X.shape[1])
    if not LEARNERS[name].with_authors or authors is None:
        return X[:, cols], objects, y
    A, names, labels = authors
    keep = labels[action] >= 0
    return (np.vstack([X[:, cols], A[keep][:, cols]]),
            np.concatenate([objects, names[keep]]), np.concatenate([y, labels[action][keep]]))


def criterion(records: list[dict], seed: int, epochs: int = EPOCHS, authors=None
              ) -> pd.DataFrame:
    """Per learner, action and fold: Hit@1 over sets of held-out generated objects (one
    suitable, nine others, each shown as one random view); a learner that takes the authors'
    tools trains on all of them beside the training folds."""
    X, clouds, objects, labels = training_table(records)
    names = np.array([r["name"] for r in records])
    fold_of = dict(zip(names, np.random.default_rng([seed, 2026]).permutation(len(names))
                       % FOLDS, strict=True))
    fold = np.array([fold_of[o] for o in objects])
    rows = []
    Y = np.column_stack([labels[a] for a in ACTIONS])
    for k in range(FOLDS):
        train, held = fold != k, fold == k
        scores = PointNetScorer(ACTIONS, seed, epochs).fit(clouds[train], Y[train]).score(
            clouds[held])
        for a, action in enumerate(ACTIONS):
            hit = _held_out_hit(objects[held], labels[action][held], scores[:, a],
                                _sets_rng(seed, action, k))
            if hit is not None:
                rows.append({"learner": POINTNET, "action": action, "fold": k, "hit@1": hit})
    for name in LEARNERS:
        cols = feature_columns(name, X.shape[1])
        for action in ACTIONS:
            for k in range(FOLDS):
                train, held = fold != k, fold == k
                y = labels[action][train]
                if len(set(y)) < 2:
                    continue
                fit_rows, groups, y = _with_authors(name, X[train], objects[train], y, authors,
                                                    action)
                fitted = learner(name, seed).fit(Features(f"household:{name}", fit_rows), y,
                                                 groups)
                scores = fitted.score(Features(f"household:{name}", X[held][:, cols]))
                hit = _held_out_hit(objects[held], labels[action][held], scores,
                                    _sets_rng(seed, action, k))
                if hit is not None:
                    rows.append({"learner": name, "action": action, "fold": k, "hit@1": hit})
    return pd.DataFrame(rows)


def _sets_rng(seed: int, action: str, fold: int) -> np.random.Generator:
    """The criterion's sets of one action and fold: the same objects and views for every
    learner, whichever learners run."""
    return np.random.default_rng([seed, 2026, ACTIONS.index(action), fold])


def _held_out_hit(objects, labels, scores, rng) -> float | None:
    """Hit@1 over :data:`CRITERION_SETS` sets of held-out objects, each shown by one view."""
    names = list(dict.fromkeys(objects))
    suits = {o: bool(labels[objects == o][0]) for o in names}
    good = [o for o in names if suits[o]]
    bad = [o for o in names if not suits[o]]
    if len(good) < 1 or len(bad) < 9:
        return None
    table, correct = [], []
    for _ in range(CRITERION_SETS):
        members = [good[rng.integers(len(good))]] + list(rng.choice(bad, 9, replace=False))
        order = rng.permutation(10)
        row = []
        for o in np.array(members)[order]:
            picks = np.flatnonzero(objects == o)
            row.append(scores[picks[rng.integers(len(picks))]])
        table.append(row)
        correct.append(int(np.flatnonzero(order == 0)[0]))
    return float(set_metrics_of_sets(np.array(table), np.array(correct))["hit@1"].mean())


def real_scores(records, real, clouds, rig: Rig, seed: int, epochs: int = EPOCHS,
                authors=None) -> pd.DataFrame:
    """Each learner, fitted on every generated view, scores the real objects per action."""
    X, points, objects, labels = training_table(records)
    R = np.vstack([view_row(c, rig.up) for c in clouds])

    def scored(method, action, shape):
        return pd.DataFrame({"features": FEATURES, "method": method, "seed": seed,
                             "action": action, "item": real.names,
                             "label": [int(action in acts) for acts in real.actions],
                             "shape": shape})

    network = PointNetScorer(ACTIONS, seed, epochs).fit(
        points, np.column_stack([labels[a] for a in ACTIONS]))
    real_points = np.array([view_points(c, rig.up, seed=seed) for c in clouds])
    frames = [scored(POINTNET, a, shape)
              for a, shape in zip(ACTIONS, network.score(real_points).T, strict=True)]
    for name in LEARNERS:
        cols = feature_columns(name, X.shape[1])
        for action in ACTIONS:
            rows, groups, y = _with_authors(name, X, objects, labels[action], authors, action)
            fitted = learner(name, seed).fit(Features(f"household:{name}", rows), y, groups)
            frames.append(scored(name, action,
                                 fitted.score(Features(f"household:{name}", R[:, cols]))))
    return pd.concat(frames, ignore_index=True)


def view_statistics(records, clouds, rig: Rig) -> pd.DataFrame:
    """Points a view holds against the real scans' (metres, the same rig)."""
    simulated = [p for r in records for p in r["points"]]
    rows = [{"clouds": "real scans", "n": len(clouds),
             **_quartiles([len(c) for c in clouds])},
            {"clouds": "generated views", "n": len(simulated), **_quartiles(simulated)}]
    return pd.DataFrame(rows)


def _quartiles(values) -> dict:
    q = np.percentile(values, [25, 50, 75])
    return {"points_q1": float(q[0]), "points_median": float(q[1]), "points_q3": float(q[2])}


def label_shares(objects: pd.DataFrame) -> pd.DataFrame:
    shares = objects.groupby("family")[list(ACTIONS)].mean().reset_index()
    every = objects[list(ACTIONS)].mean().to_frame().T.assign(family="all")
    return pd.concat([shares, every], ignore_index=True)[["family", *ACTIONS]]


def summary(criterion_frame: pd.DataFrame, metrics: pd.DataFrame) -> pd.DataFrame:
    """Per learner: its criterion, and on the real objects shape alone the Hit@1 and Hit@5
    over the extra draws with their bootstrap intervals over the correct objects
    (:mod:`toolsub.intervals`, as the real-object study's), the rank, and draw 0's Hit@1."""
    variants = [(FEATURES, name, "shape") for name in LEARNER_NAMES]
    hit1 = hit_intervals(metrics, variants, "hit@1")
    hit5 = hit_intervals(metrics, variants, "hit@5")
    shape = extra_draws(metrics[metrics["condition"] == "shape"])
    first = metrics[(metrics["condition"] == "shape") & (metrics["draw"] == 0)]
    rows = []
    for k, name in enumerate(LEARNER_NAMES):
        rows.append({"learner": name,
                     "criterion_hit@1": float(criterion_frame.loc[
                         criterion_frame["learner"] == name, "hit@1"].mean()),
                     **hit1.iloc[k][["hit@1", "hit@1_low", "hit@1_high"]].to_dict(),
                     **hit5.iloc[k][["hit@5", "hit@5_low", "hit@5_high"]].to_dict(),
                     "rank": float(shape.loc[shape["method"] == name, "rank"].mean()),
                     "hit@1_draw0": float(first.loc[first["method"] == name, "hit@1"].mean())})
    return pd.DataFrame(rows)


def main(settings: Settings | None = None) -> None:
    settings = settings or Settings.from_env()
    driver_code = CODE.driver()
    out = run_folder(settings.results, FOLDER)
    objects = whole_number(os.environ, "OBJECTS", QUICK_OBJECTS if settings.quick else OBJECTS)
    views = whole_number(os.environ, "VIEWS", QUICK_VIEWS if settings.quick else VIEWS)
    if objects < 10 or views < 1:
        raise ToolsubError(f"OBJECTS={objects}, VIEWS={views}: the study needs at least 10 "
                           f"objects a family and one view of each")
    with staged_files(out, last=(RUN_RECORD,)) as staged:
        table, result = _run(settings, staged, objects, views, driver_code)
    print(label_shares(table).to_string(index=False))
    print(result.to_string(index=False))
    print(f"wrote {out}/")


def _run(settings: Settings, out, objects: int, views: int, driver_code: str):
    """The study's files into ``out`` (its staging folder): ``(objects table, summary)``."""
    check_actions(datasets.action_table().actions)
    seed = settings.seeds[0]
    watch = Stopwatch()
    real = datasets.real_objects()
    with watch("rig"):
        clouds = real_clouds(real)
        rig = rig_from_scans(clouds, seed=seed)
    with watch("objects, labels and views"):
        records = generated(settings, rig, objects, views)
    table = pd.DataFrame([{k: v for k, v in r.items() if k not in ("rows", "clouds", "points")}
                          for r in records])
    write_frame(table, out / "objects.csv")
    write_frame(label_shares(table), out / "label_shares.csv")
    write_frame(view_statistics(records, clouds, rig), out / "views.csv")
    epochs = QUICK_EPOCHS if settings.quick else EPOCHS
    with watch("the authors' training tools"):
        authors = authors_table(settings, settings.quick)
    with watch("criterion"):
        chosen = criterion(records, seed, epochs, authors)
    write_frame(chosen, out / "criterion.csv")
    with watch("real objects"):
        scores = real_scores(records, real, clouds, rig, seed, epochs, authors)
        _, metrics, sets_source = exp3.set_metrics_of(real, scores, settings.extra_draws(),
                                                      settings.set_plan())
    write_frame(scores, out / "scores.csv")
    write_frame(metrics, out / "set_metrics.csv")
    result = summary(chosen, metrics)
    write_frame(result, out / SUMMARY)
    write_run(run_record(settings, {}, watch.seconds, {
        "experiment": "household", "objects_per_family": objects, "views": views,
        "rig": rig.to_dict(), "learners": list(LEARNER_NAMES), "columns": columns(),
        "pointnet_epochs": epochs, "authors_tools": int(len(set(authors[1]))),
        "authors_views": AUTHORS_VIEWS,
        "folds": FOLDS, "sets": sets_source, "draws": settings.extra_draws(),
        "families": list(FAMILIES)}, code=driver_code), out / RUN_RECORD)
    print(f"{sum(watch.seconds.values()):.0f} s")
    return table, result
