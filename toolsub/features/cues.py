"""Functional cues: what an action physically needs, measured on a cloud as a robot sees it.

The learners of the paper and of the real-object study recognise tool *shapes*: a bowl looks
like no scoop of the training set, yet holds what a scoop holds. The cues here describe
*function* instead, each defined from the physics of an action before any experiment was run
on it, and fixed in code (and in docs/experiments.md): none is fitted to, tuned on or chosen by
the real objects.

>>> row = cue_row(points)                 # (len(CUE_NAMES),) float64, scale-free
>>> dict(zip(CUE_NAMES, row))["containment"]
>>> DescriptorStep(parts=("cues",))(clouds) # the cues as a feature step (the "cues" block)

Every cue works on the normalised cloud (centred, unit RMS radius) in its principal frame:
``long`` and ``mid`` the two largest axes, ``up`` the smallest (the normal of the table an
object lies on, and the depth of a bowl seen from above; either sign: an object may lie either
way up, and the larger cue of the two signs counts where the sign matters). Extents are
robust (the 2nd to 98th percentile of the projections), so a stray point of a scan moves
nothing. The same cloud gives the same row; a scaled or moved copy the same up to rounding,
a rotated one nearly the same (the height map's grid turns with the principal axes, which
are ill-defined where two spreads are nearly equal).

The cues (:data:`CUE_NAMES`):

* ``containment``: the water a height map of the cloud, seen from above, holds below its rim,
  as a share of the footprint's area times the mid extent (a priority flood from the
  footprint's outside: every cell fills to the lowest rim over which water would spill). A
  bowl, a pan or a cup holds a large share; a plate, a bar or a fork holds almost none.
* ``cavity_depth``: the deepest fill of that map over the long extent.
* ``flat_share``: the share of the points within 2 % of the long extent of one plane (the best
  of :data:`PLANE_TRIALS` seeded three-point planes): a lid, a card, a spatula's blade.
* ``flat_area``: that plane's patch (its robust extents in the plane) over long x mid.
* ``thinness``: 1 - up extent / mid extent (a sheet: about 1; a ball: about 0).
* ``elongation``: 1 - mid extent / long extent (a pen, a knife, a rake: towards 1).
* ``tip_taper``: 1 - the narrower end's width over the widest slice's (:data:`SLICES` slices
  along the long axis; width the robust extent along ``mid``; a slice of fewer than two
  points is left out): a pointed tip: towards 1.
* ``edge_thinness``: 1 - the thinner long side's thickness (along ``up``, of the outer fifth
  of the points across ``mid``) over the middle's thickness: a blade thins to its edge.
* ``hull_fill``: the convex hull's volume over the box of the robust extents (a compact, solid
  body: near 1; a hook or a fork: low).
* ``head_ratio``: 1 - the median slice's width over the widest's (a head on a handle: a
  hammer, a pan, a spoon).
* ``tines``: the most runs of occupied bins, separated by empty ones, across ``mid`` in an
  outer slab of either end of the long axis, or of the up axis within such an end
  (:data:`TINE_DEPTHS`; :data:`TINE_BINS`
  bins, a bin occupied when it holds :data:`TINE_MIN_SHARE` of the slab's points and
  :data:`TINE_PEAK_SHARE` of its fullest bin's; gaps of one bin closed), capped at
  6: a fork, a rake, a comb.
* ``tine_gaps``: the share of empty bins between the first and last occupied ones at that end.

A cloud no cue can be computed from (fewer than 10 distinct points, NaN, a line) raises
:class:`~toolsub.features.clouds.DescriptorCloudError` naming the problem
(:func:`~toolsub.features.clouds.check_cloud`).
"""

from __future__ import annotations

import heapq

import numpy as np

from toolsub.features.clouds import (CUE_EXTENT_PERCENTILES, CUE_MAX_POINTS, check_cloud,
                                     principal_axes, principal_frame, ratio, robust_extent,
                                     subsample)

#: The cues, in the order of a row.
CUE_NAMES = ("containment", "cavity_depth", "flat_share", "flat_area", "thinness",
             "elongation", "tip_taper", "edge_thinness", "hull_fill", "head_ratio", "tines",
             "tine_gaps")
#: Height map cells along the long axis (the mid axis gets as many as keep cells square): at
#: most HEIGHT_CELLS, fewer for a sparse cloud (about POINTS_PER_CELL points a cell of a square
#: grid), at least MIN_HEIGHT_CELLS.
HEIGHT_CELLS = 24
MIN_HEIGHT_CELLS = 8
POINTS_PER_CELL = 4
#: A height map cell with fewer points than this is read from its neighbourhood's top.
SPARSE_CELL = 3
#: Seeded three-point planes tried for the flat patch, and the inlier distance (of the long
#: extent).
PLANE_TRIALS = 200
PLANE_TOLERANCE = 0.02
#: Slices along the long axis for widths (taper, head).
SLICES = 10
#: Tines: the outer shares of the long (and up) extent looked at, bins across mid, a bin's
#: share of the slab's points to count as occupied.
TINE_DEPTHS = (0.05, 0.1, 0.2, 0.3)
TINE_BINS = 20
TINE_MIN_SHARE = 0.01
TINE_PEAK_SHARE = 0.25
#: A slab of fewer points says nothing of tines (ten a bin).
TINE_MIN_POINTS = 10 * TINE_BINS
MAX_TINES = 6


# --- containment -------------------------------------------------------------------------------

def height_map(frame: np.ndarray, sign: float) -> tuple[np.ndarray, np.ndarray, float]:
    """``(heights, footprint, cell area)``: the highest point (along ``sign * up``) in each
    cell of a grid over long x mid, the cells the object covers (occupied cells with their
    enclosed holes closed), and a cell's area. Cells of the footprint without a point (a
    scan's holes) take the height of the nearest occupied cell. A cell of fewer than
    SPARSE_CELL points takes the highest of its 3 x 3 neighbourhood: where such a cell of a
    complete cloud caught no point of the top surface, only one of the bottom, it would read
    as a pit a cell wide; a cavity's cells hold their own points and stay."""
    from scipy import ndimage

    long_, mid = frame[:, 0], frame[:, 1]
    up = sign * frame[:, 2]
    lo = np.percentile(frame[:, :2], CUE_EXTENT_PERCENTILES[0], axis=0)
    hi = np.percentile(frame[:, :2], CUE_EXTENT_PERCENTILES[1], axis=0)
    cells = int(np.clip(round(np.sqrt(len(frame) / POINTS_PER_CELL)), MIN_HEIGHT_CELLS,
                        HEIGHT_CELLS))
    size = max(float(hi[0] - lo[0]), 1e-12) / cells
    shape = (cells, max(1, int(np.ceil((hi[1] - lo[1]) / size))))
    i = np.clip(((long_ - lo[0]) / size).astype(int), 0, shape[0] - 1)
    j = np.clip(((mid - lo[1]) / size).astype(int), 0, shape[1] - 1)
    heights = np.full(shape, -np.inf)
    np.maximum.at(heights, (i, j), up)
    occupied = np.isfinite(heights)
    footprint = ndimage.binary_fill_holes(ndimage.binary_closing(occupied, iterations=1,
                                                                 border_value=0) | occupied)
    _, nearest = ndimage.distance_transform_edt(~occupied, return_indices=True)
    counts = np.zeros(shape, dtype=int)
    np.add.at(counts, (i, j), 1)
    filled = heights[nearest[0], nearest[1]]
    filled = np.where(counts < SPARSE_CELL,
                      ndimage.grey_dilation(filled, size=3, mode="nearest"), filled)
    return np.where(footprint, filled, -np.inf), footprint, size * size


def flood_fill_levels(heights: np.ndarray, footprint: np.ndarray) -> np.ndarray:
    """The water level of every footprint cell: the lowest height over which water from it
    would have to rise to spill off the footprint (a priority flood from its outside, which
    drains freely; 4-connected)."""
    rows, cols = heights.shape
    padded = np.full((rows + 2, cols + 2), -np.inf)
    padded[1:-1, 1:-1] = np.where(footprint, heights, -np.inf)
    inside = np.zeros_like(padded, dtype=bool)
    inside[1:-1, 1:-1] = footprint
    level = np.where(inside, np.inf, -np.inf)
    heap = []
    done = ~inside
    for r, c in zip(*np.nonzero(~inside)):
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < rows + 2 and 0 <= cc < cols + 2 and inside[rr, cc] and \
                    not done[rr, cc]:
                done[rr, cc] = True
                level[rr, cc] = padded[rr, cc]      # a rim cell drains to the outside
                heapq.heappush(heap, (level[rr, cc], rr, cc))
    while heap:
        height, r, c = heapq.heappop(heap)
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            rr, cc = r + dr, c + dc
            if inside[rr, cc] and not done[rr, cc]:
                done[rr, cc] = True
                level[rr, cc] = max(padded[rr, cc], height)
                heapq.heappush(heap, (level[rr, cc], rr, cc))
    return level[1:-1, 1:-1]


def containment(frame: np.ndarray) -> tuple[float, float]:
    """``(containment, cavity depth)``, the larger of the two ways up (see the module text)."""
    best = (0.0, 0.0)
    long_extent = robust_extent(frame[:, 0])
    mid_extent = robust_extent(frame[:, 1])
    for sign in (1.0, -1.0):
        heights, footprint, cell = height_map(frame, sign)
        if footprint.sum() < 4:
            continue
        fill = np.zeros(heights.shape)
        fill[footprint] = flood_fill_levels(heights, footprint)[footprint] - heights[footprint]
        # Over the footprint's area times the mid extent, not the height range: a flat
        # object's height range is its noise, which would make its puddles look deep.
        share = ratio(float(fill.sum()) * cell, float(footprint.sum()) * cell * mid_extent)
        depth = ratio(float(fill.max()), long_extent)
        if share > best[0]:
            best = (min(share, 1.0), depth)
    return best


# --- flat patch -------------------------------------------------------------------------------

def flat_patch(frame: np.ndarray, seed: int = 0) -> tuple[float, float]:
    """``(flat share, flat area)``: the best of PLANE_TRIALS seeded three-point planes."""
    rng = np.random.default_rng(seed)
    n = len(frame)
    long_extent = robust_extent(frame[:, 0])
    mid_extent = robust_extent(frame[:, 1])
    tolerance = PLANE_TOLERANCE * long_extent
    triples = rng.integers(0, n, size=(PLANE_TRIALS, 3))
    a, b, c = frame[triples[:, 0]], frame[triples[:, 1]], frame[triples[:, 2]]
    normals = np.cross(b - a, c - a)
    lengths = np.linalg.norm(normals, axis=1)
    usable = lengths > 1e-9
    if not usable.any():
        return 0.0, 0.0
    normals = normals[usable] / lengths[usable, None]
    offsets = np.sum(normals * a[usable], axis=1)
    counts = (np.abs(frame @ normals.T - offsets) <= tolerance).sum(axis=0)
    best = int(np.argmax(counts))
    inliers = frame[np.abs(frame @ normals[best] - offsets[best]) <= tolerance]
    share = len(inliers) / n
    if len(inliers) < 3:
        return share, 0.0
    centred = inliers - inliers.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    in_plane = centred @ vectors[:, 1:]
    area = robust_extent(in_plane[:, 0]) * robust_extent(in_plane[:, 1])
    return share, min(ratio(area, long_extent * mid_extent), 1.0)


# --- profile along the long axis --------------------------------------------------------------

def slice_widths(frame: np.ndarray) -> np.ndarray:
    """The robust extent along ``mid`` of each of SLICES slices along ``long`` (NaN where a
    slice holds fewer than two points: a gap in the cloud is no narrow part of it)."""
    along = frame[:, 0]
    lo, hi = np.percentile(along, CUE_EXTENT_PERCENTILES)
    edges = np.linspace(lo, hi, SLICES + 1)
    which = np.clip(np.searchsorted(edges, along, side="right") - 1, 0, SLICES - 1)
    widths = np.full(SLICES, np.nan)
    for k in range(SLICES):
        across = frame[which == k, 1]
        if len(across) >= 2:
            widths[k] = robust_extent(across)
    return widths


def edge_thinness(frame: np.ndarray) -> float:
    """1 - the thinner long side's thickness over the middle's (see the module text)."""
    mid = frame[:, 1]
    lo, hi = np.percentile(mid, CUE_EXTENT_PERCENTILES)
    span = hi - lo
    if span <= 0:
        return 0.0
    position = (mid - lo) / span
    middle = frame[(position > 0.4) & (position < 0.6), 2]
    sides = [frame[position <= 0.2, 2], frame[position >= 0.8, 2]]
    if len(middle) < 3 or min(len(s) for s in sides) < 3:
        return 0.0
    thickness = robust_extent(middle)
    if thickness <= 1e-9:
        return 0.0          # a flat cloud: no side is thinner than its middle
    return float(np.clip(1.0 - ratio(min(robust_extent(s) for s in sides), thickness),
                         0.0, 1.0))


def hull_fill(frame: np.ndarray) -> float:
    """The convex hull's volume over the box of the robust extents (capped at 1)."""
    from scipy.spatial import ConvexHull, QhullError

    box = np.prod([robust_extent(frame[:, k]) for k in range(3)])
    try:
        volume = ConvexHull(frame).volume
    except (QhullError, ValueError):
        return 0.0
    return min(ratio(volume, box), 1.0)


def _outer(values: np.ndarray, depth: float) -> tuple[np.ndarray, np.ndarray]:
    """The masks of the outer ``depth`` of the robust range of ``values``, at either end."""
    lo, hi = np.percentile(values, CUE_EXTENT_PERCENTILES)
    span = hi - lo
    return values >= hi - depth * span, values <= lo + depth * span


def _ends(frame: np.ndarray):
    """The point masks of the slabs looked at for tines: the outer slabs of either end of the
    long axis at each depth of TINE_DEPTHS, and within the deepest of them the outer slabs of
    either side of the up axis (a rake's tines point down from its head, not along its
    handle)."""
    for depth in TINE_DEPTHS:
        yield from _outer(frame[:, 0], depth)
    for end in _outer(frame[:, 0], TINE_DEPTHS[-1]):
        for side in _outer(frame[end, 2], TINE_DEPTHS[-1]):
            mask = np.zeros(len(frame), dtype=bool)
            mask[np.flatnonzero(end)[side]] = True
            yield mask


def tines(frame: np.ndarray) -> tuple[float, float]:
    """``(tines, tine gaps)`` of the end slab with the most runs (see the module text)."""
    best = (0.0, 0.0)
    for end in _ends(frame):
        across = frame[end, 1]
        if len(across) < TINE_MIN_POINTS:
            continue            # too few points: their gaps would be sampling, not tines
        counts, _ = np.histogram(across, bins=TINE_BINS,
                                 range=tuple(np.percentile(across, CUE_EXTENT_PERCENTILES)))
        # A bin counts when it holds a share of the slab's points and of its fullest bin's:
        # a cross bar's sparse points between two prongs do not make a tine of their own.
        occupied = counts >= max(TINE_MIN_SHARE * len(across), TINE_PEAK_SHARE * counts.max())
        # A gap of one bin is sampling (a bin of a sparse slab that caught few points): a gap
        # between tines is wider.
        occupied[1:-1] |= occupied[:-2] & occupied[2:]
        if not occupied.any():
            continue
        runs = int(occupied[0]) + int(np.sum(occupied[1:] & ~occupied[:-1]))
        first, last = np.flatnonzero(occupied)[[0, -1]]
        gaps = ratio(float(np.sum(~occupied[first:last + 1])), float(last - first + 1))
        candidate = (float(min(runs, MAX_TINES)), gaps)
        if candidate > best:
            best = candidate
    return best


def cue_row(points, seed: int = 0, name: str | None = None) -> np.ndarray:
    """The cues of one cloud, in :data:`CUE_NAMES`' order (``seed``: the subsample of a large
    cloud and the flat patch's planes)."""
    cloud = subsample(check_cloud(points, name), seed, CUE_MAX_POINTS)
    frame = principal_frame(cloud)
    long_extent, mid_extent, up_extent = (robust_extent(frame[:, k]) for k in range(3))
    held, depth = containment(frame)
    share, area = flat_patch(frame, seed)
    widths = slice_widths(frame)
    measured = widths[np.isfinite(widths)]
    widest = float(measured.max()) if len(measured) else 0.0
    ends = min(measured[0], measured[-1]) if len(measured) else 0.0     # the outermost slices
    count, gaps = tines(frame)
    return np.array([
        held, depth, share, area,
        float(np.clip(1.0 - ratio(up_extent, mid_extent), 0.0, 1.0)),
        float(np.clip(1.0 - ratio(mid_extent, long_extent), 0.0, 1.0)),
        float(np.clip(1.0 - ratio(ends, widest), 0.0, 1.0)),
        edge_thinness(frame),
        hull_fill(frame),
        float(np.clip(1.0 - ratio(float(np.median(measured)) if len(measured) else 0.0,
                                  widest), 0.0, 1.0)),
        count, gaps,
    ])



# --- gravity-aware cues -----------------------------------------------------------------------

#: The gravity-aware cues: measured with the table's normal known (a rig's ``up``), in metres
#: where named so, beside the scale-free cues above (which take up as the smallest axis).
GRAVITY_CUE_NAMES = ("held_along_up", "depth_along_up_m", "height_m", "length_m", "width_m",
                     "size_m")


def gravity_frame(points: np.ndarray, up) -> np.ndarray:
    """The cloud in a frame whose third axis is ``up`` (its height above the lowest point,
    metres) and whose first two are the principal axes of its footprint on the table."""
    up = np.asarray(up, dtype=np.float64)
    up = up / np.linalg.norm(up)
    height = points @ up
    flat = points - np.outer(height, up)
    centred = flat - flat.mean(axis=0)
    axes = principal_axes(centred)[1]
    return np.column_stack([centred @ axes[:, 0], centred @ axes[:, 1], height - height.min()])


def gravity_cue_row(points, up, seed: int = 0, name: str | None = None) -> np.ndarray:
    """The gravity-aware cues of one cloud (:data:`GRAVITY_CUE_NAMES`' order), its points in
    metres and ``up`` the table's normal toward the camera: the water the height map along up
    holds, as a share of the footprint's area times its width (the ``containment`` cue, the
    sign of up known), the deepest fill (metres), and the robust extents along up, the
    footprint's long and mid axes, and their diagonal (metres)."""
    cloud = subsample(check_cloud(points, name), seed, CUE_MAX_POINTS)
    frame = gravity_frame(cloud, up)
    height, length, width = (robust_extent(frame[:, k]) for k in (2, 0, 1))
    heights, footprint, cell = height_map(frame, 1.0)
    held, deepest = 0.0, 0.0
    if footprint.sum() >= 4:
        fill = flood_fill_levels(heights, footprint)[footprint] - heights[footprint]
        held = min(ratio(float(fill.sum()) * cell, float(footprint.sum()) * cell * width), 1.0)
        deepest = float(fill.max())
    return np.array([held, deepest, height, length, width,
                     float(np.sqrt(height ** 2 + length ** 2 + width ** 2))])
