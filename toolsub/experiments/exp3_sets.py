"""Experiment 3 (combined reasoning on the 30 real objects): sets, score sources, metrics.

For each action, a *draw* is 6 sets of 10 real objects, each with exactly one correct
substitute (the 6 correct objects distinct) and 9 objects that are not correct for the action.
Draw 0 is the project's Table I and is kept as a data file (``toolsub/resources/exp3_sets.csv``,
written by ``python -m toolsub.runs exp3 --write-sets``); further draws give the spread.

Each object gets a shape, a material and a combined score per action from a *source* (a model
set: :mod:`toolsub.experiments.exp3` scores the objects through ``ToolModel.score``, the path of
``toolsub rank``). A set is then ranked under the paper's four conditions: combined (the tool
model's shape x material), shape only, material only, and random (seeded uniform scores); and,
beyond the paper, under the other fusions of :mod:`toolsub.fusion` (``soft``: shape x (1/2 +
1/2 material); ``calibrated``: Platt-calibrated shape x material) and with an oracle material
score (1 where the object's true material suits the action by the action table, else 0):
``oracle-combined`` (shape x oracle) and ``oracle-material`` (the oracle alone), which bound
what any material channel that follows the table could do.
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.io.text import read_commented_frame
from toolsub.metrics import PAPER_SET_PLAN, SubstitutionSet, draw_sets, set_metrics_of_sets

#: The paper's conditions (its Table I, its statistics).
PAPER_CONDITIONS = ("combined", "shape", "material", "random")
#: Every condition, and the column of the object scores it ranks by (random: drawn).
CONDITION_COLUMNS = {"combined": "score", "shape": "shape", "material": "material",
                     "random": None, "soft": "soft", "calibrated": "calibrated",
                     "oracle-combined": "oracle_combined", "oracle-material": "oracle"}
CONDITIONS = tuple(CONDITION_COLUMNS)
SETS_SEED = 2020
SETS_FILE = "exp3_sets.csv"
def draw(names, actions_of, index: int, n_sets: int = PAPER_SET_PLAN[0],
         size: int = PAPER_SET_PLAN[1]) -> list[SubstitutionSet]:
    """Draw ``index``: ``n_sets`` sets of ``size`` per action from one generator seeded by
    (SETS_SEED, index)."""
    rng = np.random.default_rng([SETS_SEED, index])
    return [s for action in datasets.action_table().actions
            for s in draw_sets(names, actions_of, action, rng, n_sets=n_sets, size=size)]


def sets_frame(sets: list[SubstitutionSet], index: int) -> pd.DataFrame:
    return pd.DataFrame([{"draw": index, "action": s.action, "set": s.index, "position": i,
                          "object": name, "correct": int(name == s.correct)}
                         for s in sets for i, name in enumerate(s.members)])


def sets_from_frame(frame: pd.DataFrame) -> list[SubstitutionSet]:
    out = []
    for (action, index), part in frame.groupby(["action", "set"], sort=False):
        part = part.sort_values("position")
        correct = part.loc[part["correct"] == 1, "object"]
        if len(correct) != 1:
            raise ValueError(f"set {action}/{index} has {len(correct)} correct objects")
        out.append(SubstitutionSet(action, int(index), str(correct.iloc[0]),
                                   tuple(part["object"].astype(str))))
    order = {a: i for i, a in enumerate(datasets.action_table().actions)}
    return sorted(out, key=lambda s: (order.get(s.action, 99), s.index))


def committed_sets() -> pd.DataFrame:
    """The project's Table I sets (draw 0), as committed."""
    return read_commented_frame(resources.files("toolsub.resources").joinpath(SETS_FILE)
                                .read_text())


def evaluate_sets(sets: list[SubstitutionSet], index: int, object_scores: pd.DataFrame,
                  ) -> pd.DataFrame:
    """Metrics of every set under every condition, for each (features, method, seed) of
    ``object_scores`` (columns features, method, seed, action, item, and the column of each
    condition of :data:`CONDITION_COLUMNS` that is there; ``score`` is the tool model's
    combined score).

    Each metric is :func:`toolsub.metrics.set_metrics` of a set, computed for every set of a
    source at once (the same counts and formulas, so the same numbers), in the order of the
    rows: source, then set, then condition."""
    conditions = [c for c, column in CONDITION_COLUMNS.items()
                  if column is None or column in object_scores.columns]
    actions = datasets.action_table().actions
    correct = np.array([s.correct_position for s in sets])
    size = max((len(s.members) for s in sets), default=0)
    if any(len(s.members) != size for s in sets):
        raise ValueError("the sets of one draw must have one size")
    drawn_of: dict[int, np.ndarray] = {}

    def drawn(seed: int) -> np.ndarray:
        # The random condition's scores: one generator per set, as many as the set's members
        # (the same for every source of a seed).
        if seed not in drawn_of:
            drawn_of[seed] = np.array([
                np.random.default_rng([SETS_SEED, index, actions.index(s.action), s.index,
                                       seed]).uniform(size=size) for s in sets]).reshape(
                len(sets), size)
        return drawn_of[seed]

    frames = []
    for (features, method, seed), part in object_scores.groupby(["features", "method", "seed"]):
        where = {key: i for i, key in enumerate(zip(part["action"], part["item"]))}
        picked = np.array([[where[(s.action, m)] for m in s.members] for s in sets],
                          dtype=np.int64).reshape(len(sets), size)
        columns = {}
        for condition in conditions:
            column = CONDITION_COLUMNS[condition]
            scores = drawn(int(seed)) if column is None else \
                part[column].to_numpy(float)[picked]
            columns[condition] = set_metrics_of_sets(scores, correct)
        n = len(sets)
        frames.append(pd.DataFrame({
            "draw": index, "features": features, "method": method, "seed": int(seed),
            "action": np.repeat([s.action for s in sets], len(conditions)),
            "set": np.repeat([s.index for s in sets], len(conditions)),
            "correct": np.repeat([s.correct for s in sets], len(conditions)),
            "condition": np.tile(conditions, n),
            **{metric: np.stack([columns[c][metric] for c in conditions], axis=1).ravel()
               for metric in ("rank", "hit@1", "hit@5")}}))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
