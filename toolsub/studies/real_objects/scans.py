"""The real single-view scans beside the clouds the shape scorers train on.

>>> frame = scan_statistics(datasets.real_objects())   # one row per cloud, grouped
>>> scan_summary(frame)                                # median and quartiles per group

Groups: the 30 real scans, a fixed sample of complete training clouds, and the simulated views
of that sample that the shape methods train on (cameras on a sphere, and from above a table as
the real scans were taken; :mod:`toolsub.shape_methods`, the same seeds). Per cloud, all
free of the cloud's units (the training models have none in common): the point count; the
principal extents as ratios (middle / longest, shortest / longest); the median spacing of
neighbouring points and the noise (the smallest singular value of each point's 10-neighbour
patch, a local plane's residual), both over the bounding-box diagonal; and for a simulated
view, the share of its complete cloud it holds (complete points within two median spacings of
a view point; unknown for a real scan). Labels are never read.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub import shape_methods
from toolsub.features.views import simulate_views
from toolsub.io.ply import read_points

#: Complete training clouds in the sample (every k-th of the sorted names).
SAMPLE = 40
QUICK_SAMPLE = 4
PATCH = 10
#: Points per cloud at which the noise is measured (a seeded subset: cost, not meaning).
NOISE_POINTS = 400
GROUPS = ("real scans", "complete training clouds", "views, cameras on a sphere",
          "views from above")


def cloud_statistics(points: np.ndarray, rng: np.random.Generator) -> dict[str, float]:
    """The statistics of one cloud (see the module text)."""
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=np.float64)
    centred = points - points.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    projected = centred @ vectors[:, ::-1]
    extent = projected.max(axis=0) - projected.min(axis=0)
    diagonal = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    tree = cKDTree(points)
    spacing, _ = tree.query(points, k=2)
    sample = rng.choice(len(points), min(NOISE_POINTS, len(points)), replace=False)
    _, patches = tree.query(points[sample], k=min(PATCH, len(points)))
    # Every patch at once (the same per-patch means and singular values as one call each).
    patch_points = points[patches]
    centred_patches = patch_points - patch_points.mean(axis=1, keepdims=True)
    residual = np.linalg.svd(centred_patches, compute_uv=False)[:, -1] / np.sqrt(patches.shape[1])
    return {"points": len(points), "middle_over_longest": extent[1] / extent[0],
            "shortest_over_longest": extent[2] / extent[0],
            "spacing_over_diagonal": float(np.median(spacing[:, 1])) / diagonal,
            "noise_over_diagonal": float(np.median(residual)) / diagonal}


def held_share(complete: np.ndarray, view: np.ndarray) -> float:
    """Share of a complete cloud's points within two median spacings of a view's points."""
    from scipy.spatial import cKDTree

    spacing = float(np.median(cKDTree(complete).query(complete, k=2)[0][:, 1]))
    near, _ = cKDTree(view).query(complete, k=1)
    return float((near <= 2 * spacing).mean())


def sample_names(quick: bool = False) -> list[str]:
    """The fixed sample of training clouds."""
    names = sorted({n for action in datasets.action_table().actions for n in datasets.shape_train(action).objects})
    count = QUICK_SAMPLE if quick else SAMPLE
    return names[::max(1, len(names) // count)][:count]


def scan_statistics(real, quick: bool = False) -> pd.DataFrame:
    """One row per cloud of every group (see the module text)."""
    rng = np.random.default_rng(0)
    rows = [{"group": GROUPS[0], "cloud": name, **cloud_statistics(read_points(path), rng),
             "held_share": np.nan} for name, path in zip(real.names, real.cloud_paths)]
    sphere = shape_methods.view_settings("sphere", quick)
    above = shape_methods.view_settings("above", quick)
    for name in sample_names(quick):
        points = read_points(datasets.cloud_path(name))
        rows.append({"group": GROUPS[1], "cloud": name, **cloud_statistics(points, rng),
                     "held_share": 1.0})
        for group, settings in ((GROUPS[2], sphere), (GROUPS[3], above)):
            views = simulate_views(points, settings, shape_methods.view_seed(name))
            for k, view in enumerate(views):
                rows.append({"group": group, "cloud": f"{name} view {k}",
                             **cloud_statistics(view.points, rng),
                             "held_share": held_share(points, view.points)})
    return pd.DataFrame(rows)


def scan_summary(frame: pd.DataFrame) -> pd.DataFrame:
    """Per group: clouds, and the median (first and third quartile) of every statistic."""
    columns = [c for c in frame.columns if c not in ("group", "cloud")]
    rows = []
    for group in GROUPS:
        part = frame[frame["group"] == group]
        if part.empty:
            continue
        row = {"group": group, "clouds": len(part)}
        for c in columns:
            values = part[c].dropna()
            row[c] = float(values.median()) if len(values) else np.nan
            row[f"{c}_q1"] = float(values.quantile(0.25)) if len(values) else np.nan
            row[f"{c}_q3"] = float(values.quantile(0.75)) if len(values) else np.nan
        rows.append(row)
    return pd.DataFrame(rows)
