"""What the household study and the learners trained on its objects share: one generated
object's labels, views and feature rows (:func:`object_record`), the step of a view's row
(:func:`view_step`), and the declared feature learners (:data:`LEARNERS`).

>>> record = object_record(("open_container", 0, 0, rig, 2))   # family, k, seed, rig, views
>>> record["scoop"], record["rows"].shape                       # its label, (2, 37)

A leaf of the study (the generator, the tests, the rig, the point network's input): the
real-object study's cells import it without the study's driver.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from toolsub.features.descriptors import DescriptorStep
from toolsub.io.ply import read_points
from toolsub.models.boosted import BoostedScorer
from toolsub.models.linear import LinearScorer
from toolsub.studies.household.containment import resting_poses
from toolsub.studies.household.generate import make_object
from toolsub.studies.household.labels import ACTIONS, label_object
from toolsub.studies.household.pointnet import view_points
from toolsub.studies.household.rig import view

#: The descriptor blocks of every view, beside the gravity-aware cues.
STEP = DescriptorStep(parts=("extent", "cues", "parts"))


def view_step(up) -> DescriptorStep:
    """The step of a view's whole row: :data:`STEP`'s blocks and the gravity-aware cues along
    ``up`` (the ``gravity`` block)."""
    return DescriptorStep(parts=(*STEP.parts, "gravity"), up=up)


@dataclass(frozen=True)
class Learner:
    """A feature learner of the study: its scorer and parameters, the feature groups it reads
    ("descriptors": :data:`STEP`'s columns; "gravity": the gravity-aware cues) and whether it
    also trains on the authors' training tools (CAD models without a common scale or up, so
    such a learner reads the scale-free descriptors alone)."""

    scorer: type
    params: dict
    groups: tuple[str, ...]
    with_authors: bool = False


#: The feature learners, declared before the study's runs on the real objects.
LEARNERS = {
    "linear+cues+gravity": Learner(LinearScorer, {"C": 1.0}, ("descriptors", "gravity")),
    "boosted+cues+gravity": Learner(BoostedScorer, {}, ("descriptors", "gravity")),
    "linear+gravity": Learner(LinearScorer, {"C": 1.0}, ("gravity",)),
    "linear+cues+authors": Learner(LinearScorer, {"C": 1.0}, ("descriptors",), True),
    "boosted+cues+authors": Learner(BoostedScorer, {}, ("descriptors",), True),
}


def view_row(points: np.ndarray, up) -> np.ndarray:
    """A view's features: :data:`STEP`'s row and the gravity-aware cues along ``up``."""
    return view_step(up).row(points)


def columns() -> list[str]:
    return view_step(None).columns()


def object_record(task, keep_points: bool = False) -> dict:
    """One generated object: its labels, what the tests measured, its views' rows (and with
    ``keep_points`` each view's points, float32 as a scan's, in ``"view_points"``)."""
    family, k, seed, rig, views = task
    made = make_object(family, k, seed)
    poses = resting_poses(made.mesh)    # found once: the tests and every view rest on them
    labels = label_object(made.mesh, poses)
    rows, points, clouds, kept = [], [], [], []
    for v in range(views):
        view_seed = int(np.random.default_rng([seed, k, v, 7]).integers(2 ** 31))
        cloud = view(made.mesh, rig, seed=view_seed, poses=poses)
        rows.append(view_row(cloud, rig.up))
        if keep_points:
            kept.append(cloud.astype(np.float32))
        clouds.append(view_points(cloud, rig.up, seed=view_seed))
        points.append(len(cloud))
    measured = {f"{a}_{m}": v for a, values in labels["measured"].items()
                for m, v in values.items() if m != "suits"}
    return {"name": made.name, "family": family, "params": json.dumps(made.params, sort_keys=True),
            **{a: int(labels[a]) for a in ACTIONS}, **measured, "rows": np.array(rows),
            "clouds": np.array(clouds), "points": points,
            **({"view_points": kept} if keep_points else {})}


def real_clouds(real) -> list[np.ndarray]:
    return [read_points(p).astype(np.float64) for p in real.cloud_paths]
