"""What decides the ranking of the real objects: shape, material, or the ground truth itself.

Tables written into ``results/real_objects/`` by the real-object study:

- ``ground_truth_materials.csv`` (:func:`ground_truth_materials`): per action, how many of the
  real objects marked correct, and of those marked not correct, have a material that the action
  table (the paper's Fig. 4) calls suitable. Where correct objects often have an unsuitable
  material, a material channel that follows the table can only hurt the ranking.
- ``decomposition.csv`` and ``decomposition_actions.csv`` (:func:`decomposition`): per source
  (and per action), Hit@1, Hit@5 and rank of the combined score as measured, with the oracle
  material (shape x 1 where the true material suits), material alone (measured and oracle),
  shape alone, and chance; mean over the extra draws.
- ``material_real.csv`` (:func:`material_accuracy`): every material scorer's suitability
  accuracy on the 30 real readings at 0.5, against the action table and each object's known
  material (and for classifiers, material accuracy).
- ``object_failures.csv`` (:func:`object_failures`): per correct (object, action), how often
  shape alone and the combined score put it first, whether its material suits by the table,
  and which channel fails it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.metrics import THRESHOLD

#: The conditions of the decomposition, in the order shown.
DECOMPOSITION = ("combined", "oracle-combined", "material", "oracle-material", "shape",
                 "random")


def suits(material: str, action: str, table=None) -> bool:
    """Whether ``material`` suits ``action`` by the action table."""
    table = table or datasets.action_table()
    return table.suitable(action, material)


def ground_truth_materials(real, table=None) -> pd.DataFrame:
    """Per action: correct and not-correct real objects, and how many of each have a suitable
    material."""
    rows = []
    for action in datasets.action_table().actions:
        correct = [action in acts for acts in real.actions]
        suitable = [suits(m, action, table) for m in real.materials]
        c = np.array(correct)
        s = np.array(suitable)
        rows.append({"action": action, "correct": int(c.sum()),
                     "correct_suitable": int((c & s).sum()),
                     "incorrect": int((~c).sum()), "incorrect_suitable": int((~c & s).sum()),
                     "correct_unsuitable": ", ".join(n for n, ci, si in
                                                     zip(real.names, c, s) if ci and not si)})
    return pd.DataFrame(rows)


def oracle_column(items, actions, materials_of: dict[str, str], table=None) -> np.ndarray:
    """1.0 where the item's true material suits the action, else 0.0."""
    return np.array([float(suits(materials_of[i], a, table)) for i, a in zip(items, actions)])


def decomposition(metrics: pd.DataFrame, features: dict[str, str]) -> tuple[pd.DataFrame,
                                                                          pd.DataFrame]:
    """``(per source, per source and action)``: the conditions of :data:`DECOMPOSITION`,
    mean over the extra draws (all of them where there are none) and seeds, each source read at
    the shape features ``features`` names."""
    extra = metrics[metrics["draw"] > 0] if (metrics["draw"] > 0).any() else metrics
    keep = extra[extra["condition"].isin(DECOMPOSITION) &
                 (extra["method"].map(features) == extra["features"])]
    values = ["hit@1", "hit@5", "rank"]
    overall = keep.groupby(["method", "condition"], as_index=False)[values].mean()
    per_action = keep.groupby(["method", "action", "condition"], as_index=False)[values].mean()
    order = {c: i for i, c in enumerate(DECOMPOSITION)}
    for frame in (overall, per_action):
        frame["order"] = frame["condition"].map(order)
    overall = overall.sort_values(["method", "order"]).drop(columns="order")
    per_action = per_action.sort_values(["method", "action", "order"]).drop(columns="order")
    return overall.reset_index(drop=True), per_action.reset_index(drop=True)


def material_accuracy(scored: pd.DataFrame) -> pd.DataFrame:
    """Per material method: suitability accuracy at :data:`~toolsub.metrics.THRESHOLD` over
    the (real object, action) pairs (mean and SD over seeds), per action too, and where the
    scorer names materials, its material accuracy. ``scored`` has columns method, seed, action,
    item, material (the score), oracle, and optionally predicted and true (materials)."""
    frame = scored.assign(right=(scored["material"] >= THRESHOLD).astype(float) ==
                          scored["oracle"])
    per_seed = frame.groupby(["method", "seed"], as_index=False)["right"].mean()
    out = per_seed.groupby("method", as_index=False).agg(
        suitability_accuracy=("right", "mean"), sd=("right", "std"), seeds=("seed", "nunique"))
    per_action = frame.groupby(["method", "action"])["right"].mean().unstack("action")
    out = out.merge(per_action.add_prefix("suitability_").reset_index(), on="method")
    if "predicted" in frame.columns:
        named = frame.dropna(subset=["predicted"]).drop_duplicates(["method", "seed", "item"])
        if len(named):
            accuracy = (named["predicted"] == named["true"]).groupby(named["method"]).mean()
            out["material_accuracy"] = out["method"].map(accuracy)
    return out.fillna({"sd": 0.0})


def object_failures(metrics: pd.DataFrame, scores: pd.DataFrame,
                    sources: list[tuple[str, str, str]]) -> pd.DataFrame:
    """Per (features, source, condition of its fusion) of ``sources`` and per correct (object,
    action): shape alone's and the fused score's Hit@1 over every set holding it (every draw
    and seed), its mean material score, whether its material suits by the table, and the
    channel that fails it ("shape": shape alone puts it first in fewer than half its sets;
    "material": shape does, and fusing with material loses at least a tenth of the sets;
    "both"; "none")."""
    rows = []
    for read_at, source, fused in sources:
        part = metrics[(metrics["features"] == read_at) & (metrics["method"] == source)]
        hits = part[part["condition"].isin(["shape", fused])].groupby(
            ["action", "correct", "condition"])["hit@1"].mean().unstack("condition")
        objects = scores[(scores["features"] == read_at) & (scores["method"] == source)]
        material = objects.groupby(["action", "item"])["material"].mean()
        oracle = objects.groupby(["action", "item"])["oracle"].first()
        for (action, item), h in hits.iterrows():
            shape_ok = h["shape"] >= 0.5
            hurt = h[fused] <= h["shape"] - 0.1
            channel = "both" if not shape_ok and hurt else "shape" if not shape_ok else \
                "material" if hurt else "none"
            rows.append({"features": read_at, "source": source, "fusion": fused,
                         "action": action, "object": item, "shape_hit@1": float(h["shape"]),
                         "fused_hit@1": float(h[fused]),
                         "material_score": float(material.get((action, item), np.nan)),
                         "material_suits": bool(oracle.get((action, item), np.nan) == 1.0),
                         "fails": channel})
    return pd.DataFrame(rows)
