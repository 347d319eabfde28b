"""Parts: a cloud as a grasp part and an action part, and how the two relate.

A hammer is a thin handle and a heavy head, a ladle a handle and a bowl, a spatula a handle and
a flat blade set at an angle, a fork a handle and a head of tines. The functional cues of
:mod:`toolsub.features.cues` measure the whole cloud; this block splits it in two, as the
superquadric baseline of experiment 1 does (after Abelha et al.), and describes each part and
their relation: sizes, the angle between their axes, the offset of one from the other's axis.

>>> row = part_row(points)                 # (len(PART_NAMES),) float64, scale-free
>>> dict(zip(PART_NAMES, row))["width_ratio"]
>>> DescriptorStep(parts=("parts",))(clouds) # the parts as a feature step (the "parts" block)

The split is the superquadric baseline's (:func:`toolsub.features.superquadrics.best_split`):
along the main axis, where the cross-section profile is best described by two constant widths.
Each part is then summarised by its moments, not fitted: its own principal axes and robust
extents (2nd to 98th percentile) along them. The moments cost a small fraction of a
superquadric fit of each part (the baseline's
:func:`~toolsub.features.superquadrics.fit_tool`) and give the sizes, angle and offset a fit
would (not the exponents, its "box or ellipsoid" shape, which ``action_fill`` stands in for).

The action part is the wider one (the larger second extent): the head, the bowl, the blade,
the tines' head; the grasp part is the other. Width, not cross-section: a thin blade is wide
and flat, and its handle may be thicker. Lengths and widths are over the whole cloud's long
extent; thicknesses over the part's own width. A split that leaves a side of fewer than
:data:`PART_MIN_POINTS` points (a stray point at one end) leaves the cloud one part: both
parts are the whole cloud (width ratio and alignment 1, offset and split 0). The row
(:data:`PART_NAMES`):

* ``action_length``, ``action_width``: the action part's extents along its first two axes.
* ``action_thickness``: its third extent over its width (a flat blade or lid: near 0).
* ``grasp_length``, ``grasp_width``, ``grasp_thickness``: the same of the grasp part.
* ``width_ratio``: the grasp part's width over the action part's (a handle under a head: low;
  a stick or a bar: near 1).
* ``axis_alignment``: the |cosine| between the two parts' first axes (a bent spatula, a hoe,
  a hook: lower; a round part's first axis is ill-defined, so this says little of a disc or a
  bowl).
* ``offset``: the action part's centroid's distance from the grasp part's axis line, over the
  long extent (a head set to one side).
* ``split``: where the cut lies, as the grasp part's share of the long axis's full range (the
  baseline's split moves in 24ths of it and stays 0.15 from either end).
* ``action_fill``: the action part's convex hull volume over the box of its full extents along
  its axes (a solid head: high; tines, a hollow or a hook: low).

Like the cues, the block works on the normalised cloud (centred, unit RMS radius) in its
principal frame, so a scaled or moved copy gives the same row up to rounding and a rotated one
nearly the same; a cloud of more than :data:`~toolsub.features.clouds.CUE_MAX_POINTS` points is
subsampled (seeded) first. Defined, and fixed, before experiment 3 was run on it
(docs/experiments.md).
"""

from __future__ import annotations

import numpy as np

from toolsub.features.clouds import (CUE_MAX_POINTS, check_cloud, principal_axes,
                                     principal_frame, ratio, robust_extent, subsample)

#: The parts' numbers, in the order of a row.
PART_NAMES = ("action_length", "action_width", "action_thickness", "grasp_length",
              "grasp_width", "grasp_thickness", "width_ratio", "axis_alignment", "offset",
              "split", "action_fill")
#: A part of fewer points than this has no shape of its own (zero sizes, no axis).
PART_MIN_POINTS = 10


def _part(points: np.ndarray) -> dict:
    """One part's centroid, first axis, robust extents (descending) and full spans along its
    axes, from its moments."""
    centre = points.mean(axis=0)
    centred = points - centre
    _, vectors = principal_axes(centred)
    along = centred @ vectors
    extents = np.array([robust_extent(along[:, k]) for k in range(3)])
    return {"centre": centre, "axis": vectors[:, 0], "extents": extents,
            "spans": along.max(axis=0) - along.min(axis=0), "points": points}


def _fill(part: dict) -> float:
    """The part's convex hull volume over the box of its full spans (0 without a volume)."""
    from scipy.spatial import ConvexHull, QhullError

    box = float(np.prod(part["spans"]))
    if box <= 0:
        return 0.0
    try:
        volume = ConvexHull(part["points"]).volume
    except (QhullError, ValueError):
        return 0.0
    return min(ratio(volume, box), 1.0)


def split_parts(frame: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """``(low side's points, high side's points, cut)`` of a cloud in its principal frame:
    the superquadric baseline's split along the long axis (``cut`` as a fraction of the
    long axis's full range from its low end)."""
    from toolsub.features.superquadrics import best_split

    along = frame[:, 0]
    cut = best_split(along, np.linalg.norm(frame[:, 1:], axis=1))
    at = along.min() + cut * (along.max() - along.min())
    return frame[along <= at], frame[along > at], cut


def part_row(points, seed: int = 0, name: str | None = None) -> np.ndarray:
    """The parts of one cloud, in :data:`PART_NAMES`' order (``seed``: the subsample of a
    large cloud)."""
    # The cues' subsample: the same seed gives the same points.
    cloud = subsample(check_cloud(points, name), seed, CUE_MAX_POINTS)
    frame = principal_frame(cloud)
    long_extent = robust_extent(frame[:, 0])
    low, high, cut = split_parts(frame)
    if min(len(low), len(high)) < PART_MIN_POINTS:
        whole = _part(frame)             # a stray point cut off: one part, held and acting
        action = grasp = whole
        grasp_share = 0.0
    else:
        sides = [_part(low), _part(high)]
        # The wider part acts (a blade is wide and thin; its handle may be thicker).
        wider = 0 if sides[0]["extents"][1] > sides[1]["extents"][1] else 1
        action, grasp = sides[wider], sides[1 - wider]
        grasp_share = cut if wider == 1 else 1.0 - cut
    alignment = abs(float(action["axis"] @ grasp["axis"]))
    away = action["centre"] - grasp["centre"]
    offset = float(np.linalg.norm(away - (away @ grasp["axis"]) * grasp["axis"]))
    a, g = action["extents"], grasp["extents"]
    return np.array([
        ratio(a[0], long_extent), ratio(a[1], long_extent), ratio(a[2], a[1]),
        ratio(g[0], long_extent), ratio(g[1], long_extent), ratio(g[2], g[1]),
        ratio(g[1], a[1]), alignment, ratio(offset, long_extent),
        float(grasp_share), _fill(action),
    ])
