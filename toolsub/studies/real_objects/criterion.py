"""Choosing the variant for real objects without looking at them: the training-side criterion,
the calibration, and the table of every declared variant.

The variants are the score sources of ``toolsub/resources/real_object_sources.csv`` (a shape method
trained as experiment 1 does beside a material method trained as experiment 2 does) under
every fusion of
:mod:`toolsub.fusion`. Nothing here reads the 30 real objects. What it reads instead:

- **The criterion** (:func:`simulated_sets`): the study scores, for every shape method (the
  paper's and its own) and seed, the simulated views *from above* of experiment 1's 30 test
  objects (``shape/views_scores.csv``, input
  ``view-above``; cameras as the real scans were taken, objects no method trained on). From
  them, sets like experiment 3's: for each action and each suitable test object, that object
  beside 9 unsuitable ones, each shown as one random view, :data:`CRITERION_DRAWS` times.
  A shape method's Hit@1 over these sets is the criterion.
- **The calibration** (:func:`platt_table`): the calibrated fusion's Platt map of a shape
  scorer is fitted on the same held-out view scores (per method, seed and action). The material
  scores are taken as the probabilities they are trained to be: no held-out training-side
  readings exist for the released networks without refitting them.

- **The criterion on objects made in code**
  (:mod:`~toolsub.studies.real_objects.generated_criterion`): the same sets made of the views
  of the household objects no method trained on, labelled by tests of their function, not by
  a tool's class (``input`` ``view-generated``).

The criterion that chooses (:func:`selection_criterion`) is the mean of the two Hit@1s: the
test tools' labels name tool classes, the generated objects' name function, as the real
objects' ground truth does, and neither set alone is the real objects. The selected variant
(:func:`select`) is the candidate source whose shape method has the highest selection
criterion, with :data:`SELECTED_FUSION`, declared in advance: no training object has
both a cloud and a reading, so no training-side data can rank the fusions; the calibrated
product is the one whose parameters come from held-out training-side data. The study then
reports every variant, the selected one, the best in hindsight and the difference.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from toolsub.errors import MissingDataError
from toolsub.experiments.shape_cells import VIEW_INPUTS
from toolsub.fusion import Fusion, fit_platt
from toolsub.intervals import extra_draws
from toolsub.metrics import set_metrics_of_sets

CRITERION_DRAWS = 20
CRITERION_SEED = 2026
SET_SIZE = 10
SELECTED_FUSION = "calibrated"
SOFT_WEIGHT = Fusion().weight  # the soft product's a: 1/2
#: The fusions every variant is shown under, and the condition of experiment 3 each is.
FUSION_CONDITIONS = {"product": "combined", "shape": "shape", "soft": "soft",
                     "calibrated": "calibrated"}
VIEW_INPUT = VIEW_INPUTS["above"]


def above_view_scores(views: pd.DataFrame, input: str = VIEW_INPUT) -> pd.DataFrame:
    """The clean protocol's scores of the test objects' views from above (or of the views of
    ``input``: the held-out generated objects' are ``"view-generated"``)."""
    return views[(views["input"] == input) & (views["protocol"] == "clean")]


def simulated_sets(views: pd.DataFrame, draws: int = CRITERION_DRAWS,
                   set_size: int = SET_SIZE, input: str = VIEW_INPUT) -> pd.DataFrame:
    """Per shape method, seed, action and draw: rank, Hit@1 and Hit@5 over sets of simulated
    views (see the module text), from the study's ``shape/views_scores.csv`` (the views of
    ``input``); sets of ``set_size`` objects."""
    rows = []
    for (method, seed, action), part in above_view_scores(views, input).groupby(
            ["method", "seed", "action"]):
        by_item = {item: g["score"].to_numpy(float) for item, g in part.groupby("item")}
        labels = part.groupby("item")["label"].first()
        good = sorted(labels.index[labels == 1])
        bad = sorted(labels.index[labels == 0])
        if not good or len(bad) < set_size - 1:
            continue
        for draw in range(draws):
            # The same sets and views for every method and seed: compared on equal terms.
            rng = np.random.default_rng([CRITERION_SEED, draw, sum(map(ord, action))])
            scores = np.empty((len(good), set_size))
            for row, correct in enumerate(good):
                members = [correct] + list(rng.choice(bad, set_size - 1, replace=False))
                scores[row] = [by_item[m][rng.integers(len(by_item[m]))] for m in members]
            # Every set of the draw at once (the correct object first in each).
            metrics = set_metrics_of_sets(scores, np.zeros(len(good), dtype=np.int64))
            rows.append({"method": method, "seed": int(seed), "action": action,
                         "draw": draw, **{k: float(np.mean(v)) for k, v in metrics.items()}})
    return pd.DataFrame(rows)


def criterion(views: pd.DataFrame, input: str = VIEW_INPUT) -> pd.DataFrame:
    """Per shape method: the criterion (simulated-set Hit@1), Hit@5 and rank, mean over
    actions, draws and seeds, and the spread over seeds (of the views of ``input``)."""
    sets = simulated_sets(views, input=input)
    if sets.empty:
        return pd.DataFrame(columns=["method", "hit@1", "hit@5", "rank", "hit@1_sd", "seeds"])
    per_seed = sets.groupby(["method", "seed"], as_index=False)[["hit@1", "hit@5", "rank"]].mean()
    out = per_seed.groupby("method", as_index=False).agg(
        **{"hit@1": ("hit@1", "mean"), "hit@5": ("hit@5", "mean"), "rank": ("rank", "mean"),
           "hit@1_sd": ("hit@1", "std"), "seeds": ("seed", "nunique")})
    return out.fillna({"hit@1_sd": 0.0})


def platt_table(views: pd.DataFrame) -> pd.DataFrame:
    """Per shape method, seed and action: the Platt map ``(a, b)`` of its scores, fitted on
    the held-out views of experiment 1's test objects."""
    rows = []
    for (method, seed, action), part in above_view_scores(views).groupby(
            ["method", "seed", "action"]):
        a, b = fit_platt(part["score"].to_numpy(float), part["label"].to_numpy(int))
        rows.append({"method": method, "seed": int(seed), "action": action, "a": a, "b": b})
    return pd.DataFrame(rows)


def fusion_for(kind: str, platt: pd.DataFrame | None, shape_method: str, seed: int,
               action: str) -> Fusion:
    """The fusion ``kind`` of one model: the calibrated one with its fitted Platt map."""
    if kind == "soft":
        return Fusion("soft", weight=SOFT_WEIGHT)
    if kind != "calibrated":
        return Fusion(kind)
    row = platt[(platt["method"] == shape_method) & (platt["seed"] == seed) &
                (platt["action"] == action)] if platt is not None else []
    if len(row) != 1:
        raise KeyError(f"no Platt map for {shape_method} seed {seed} {action}: run "
                       f"`make exp1` (its views from above)")
    return Fusion("calibrated", shape_platt=(float(row["a"].iloc[0]), float(row["b"].iloc[0])))


def selection_criterion(tools: pd.DataFrame, generated: pd.DataFrame) -> pd.DataFrame:
    """Per shape method: the criterion that chooses, ``hit@1``, the mean of its Hit@1 over the
    sets of the test tools' views from above (``tools``: :func:`criterion`) and over those of
    the held-out generated objects' views (``generated``: :func:`criterion` of
    ``"view-generated"``), beside the two (``tools_hit@1``, ``generated_hit@1``); a method
    with only one of them has that one's."""
    both = pd.merge(tools[["method", "hit@1"]].rename(columns={"hit@1": "tools_hit@1"}),
                    generated[["method", "hit@1"]].rename(columns={"hit@1": "generated_hit@1"}),
                    on="method", how="outer")
    both["hit@1"] = both[["tools_hit@1", "generated_hit@1"]].mean(axis=1)
    return both[["method", "hit@1", "tools_hit@1", "generated_hit@1"]]


def select(crit: pd.DataFrame, sources) -> str:
    """The selected source: of the declared candidate sources, the one whose shape method has
    the highest criterion (``crit``: :func:`selection_criterion`; ties: the first in the
    declared order). Reads the criterion only: it is made before any real object is read."""
    by_method = crit.set_index("method")["hit@1"] if len(crit) else pd.Series(dtype=float)
    scored = [(by_method[s.shape], -i, s.name) for i, s in enumerate(sources)
              if s.candidate and s.shape in by_method.index]
    if not scored:
        raise MissingDataError("no candidate source has a criterion: run `make exp1` (its "
                               "views from above)")
    return max(scored)[2]


def variants_table(metrics: pd.DataFrame, crit: pd.DataFrame, features: dict[str, str],
                   chosen: str, sources, crit_cv: pd.DataFrame | None = None,
                   selection: pd.DataFrame | None = None) -> pd.DataFrame:
    """Every declared source under every fusion: its criterion (training side) beside its
    experiment-3 numbers (mean over the extra draws and seeds; ``*_seed_sd``: the spread of
    the per-seed means over seeds), with the selected variant (``chosen``, by :func:`select`)
    and the best in hindsight marked. ``sources``: the declared sources in order;
    ``metrics`` are their set metrics;
    ``features`` the shape features each source is read at; ``crit_cv``: the
    cross-validated criterion (:mod:`~toolsub.studies.real_objects.cross_validation`), shown
    beside the first where given, never used to choose; ``selection``: the criterion that
    chooses (:func:`selection_criterion`), with the generated objects' criterion in it."""
    per_seed = extra_draws(metrics).groupby(["features", "method", "condition", "seed"],
                                            as_index=False)[["hit@1", "hit@5", "rank"]].mean()
    by_method = crit.set_index("method") if len(crit) else pd.DataFrame()
    by_cv = crit_cv.set_index("method") if crit_cv is not None and len(crit_cv) else \
        pd.DataFrame()
    by_selection = selection.set_index("method") if selection is not None and len(selection) \
        else pd.DataFrame()
    rows = []
    for order, source in enumerate(sources):
        read_at = features.get(source.name)
        c = by_method.loc[source.shape] if source.shape in by_method.index else None
        cv = by_cv.loc[source.shape] if source.shape in by_cv.index else None
        chosen_by = by_selection.loc[source.shape] if source.shape in by_selection.index \
            else None
        for fusion, condition in FUSION_CONDITIONS.items():
            part = per_seed[(per_seed["features"] == read_at) &
                            (per_seed["method"] == source.name) &
                            (per_seed["condition"] == condition)]
            if part.empty:
                continue
            rows.append({
                "order": order, "source": source.name, "shape": source.shape,
                "material": source.material, "features": read_at, "fusion": fusion,
                "candidate": source.candidate,
                "criterion_hit@1": np.nan if c is None else float(c["hit@1"]),
                "criterion_hit@5": np.nan if c is None else float(c["hit@5"]),
                "cv_criterion_hit@1": np.nan if cv is None else float(cv["cv_hit@1"]),
                "cv_criterion_sd": np.nan if cv is None else float(cv["cv_hit@1_sd"]),
                "generated_criterion_hit@1": np.nan if chosen_by is None
                else float(chosen_by["generated_hit@1"]),
                "selection_hit@1": np.nan if chosen_by is None else float(chosen_by["hit@1"]),
                "hit@1": float(part["hit@1"].mean()), "hit@5": float(part["hit@5"].mean()),
                "rank": float(part["rank"].mean()), "seeds": int(len(part)),
                "hit@1_seed_sd": float(part["hit@1"].std(ddof=1)) if len(part) > 1 else 0.0,
                "hit@5_seed_sd": float(part["hit@5"].std(ddof=1)) if len(part) > 1 else 0.0})
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    table["selected"] = (table["source"] == chosen) & (table["fusion"] == SELECTED_FUSION)
    pool = table[table["candidate"]]
    best = pool.loc[pool["hit@1"].idxmax()]
    table["hindsight"] = (table["source"] == best["source"]) & \
        (table["fusion"] == best["fusion"])
    return table.sort_values(["order", "fusion"]).drop(columns="order").reset_index(drop=True)
