"""Shape descriptors beyond ESF, for shape scorers trained on complete models and simulated
views but used on real single-view scans, as one feature step.

>>> step = DescriptorStep(parts=("d2", "fpfh", "extent"), seed=0)
>>> step.kind                                  # "descriptors:d2+fpfh+extent"
>>> features = step(clouds, names=files)       # Features(step.kind, (n, step.width()))
>>> DescriptorStep.from_meta(step.to_meta()) == step

Each block is a function ``block(points, seed) -> (width,) float64`` listed in :data:`BLOCKS`:

* ``esf``: toolsub's seeded ESF (:class:`~toolsub.features.steps.EsfStep`), averaged over
  ``draws`` draws; 640 values.
* ``d2``: Osada et al.'s D2 shape distribution: the histogram of distances between seeded
  random point pairs, over the range up to a robust diameter (a high quantile of those
  distances); :data:`D2_BINS` values summing to 1.
* ``fpfh``: Open3D's FPFH (Rusu et al. 2009) pooled over the cloud: the mean and the standard
  deviation, over the points, of each of the 33 bins; 66 values.
* ``extent``: eight global numbers from the principal axes (ratios of extents and of spreads,
  the skewness along the main axis, and a width profile along it).
* ``cues``: the functional cues of :mod:`toolsub.features.cues` (what holds, what is flat,
  thin, long, pointed, edged, compact, tined; :data:`~toolsub.features.cues.CUE_NAMES`).
* ``parts``: the cloud as a grasp part and an action part (:mod:`toolsub.features.parts`:
  their sizes, the angle between them, the offset of the head;
  :data:`~toolsub.features.parts.PART_NAMES`).
* ``gravity``: the gravity-aware cues along the rig's up direction, in metres
  (:func:`toolsub.features.cues.gravity_cue_row`: what the cloud holds along up, its height,
  length, width and size); the one block that is neither scale- nor rotation-free, so the step
  carries the rig's ``up`` (a model trained on it scores clouds of that rig only).

Training clouds come in arbitrary units (extents from 0.2 to 17000) and real scans in metres,
so every block first normalises the cloud (:func:`normalise`: centred on its centroid, divided
by its RMS radius). A cloud scaled by a power of two, or a float32 cloud (as read from a PLY)
scaled by 1000, gives the same row bit for bit; other scales and moves change it by rounding
only. A rotated cloud gives the same ``d2`` and ``extent`` up to rounding, and nearly the same
``fpfh`` (its voxel grid does not turn with the cloud); ESF's voxel grid is axis-aligned too.
``benchmarks/descriptors.py`` measures all of this and the time per cloud.

A cloud that no descriptor can be computed from (fewer than
:data:`~toolsub.features.clouds.DESCRIPTOR_MIN_POINTS` distinct
points, NaN, a line) raises :class:`DescriptorCloudError` naming the problem
(:func:`check_cloud`; both live in :mod:`toolsub.features.clouds` and are importable from here).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from toolsub.features.clouds import (DESCRIPTOR_EXTENT_PERCENTILES, DescriptorCloudError,
                                     check_cloud, normalise, principal_axes, ratio)
from toolsub.features.cues import CUE_NAMES, GRAVITY_CUE_NAMES, cue_row, gravity_cue_row
from toolsub.features.parts import PART_NAMES, part_row
from toolsub.features.steps import EsfStep, Features
from toolsub.io.esf_csv import ESF_LENGTH
from toolsub.io.limits import check_draws, check_seed

FAMILY = "descriptors"
#: Version of the blocks' definitions and constants, saved with a step: a model trained on
#: other definitions is refused instead of being fed features it never saw.
VERSION = 1

# --- D2 -------------------------------------------------------------------------------------
#: Bins of the D2 histogram: 32 keeps each bin's sampling noise at a few per cent of its mass.
D2_BINS = 32
#: Random point pairs per cloud: enough that a bin's share varies by ~1 % between seeds, for
#: a few milliseconds.
D2_PAIRS = 50_000
#: Distances are divided by this quantile of the sampled distances (a diameter that one stray
#: point of a real scan cannot move); the few longer ones go to the last bin.
D2_QUANTILE = 0.99

# --- FPFH -----------------------------------------------------------------------------------
# All lengths are in units of the normalised cloud's RMS radius (1 after normalise), so they
# mean the same on a 0.2-unit model and a 17000-unit one.
#: Voxel edge of the down-sampling before FPFH. Complete models (8192 points) and dense scans
#: (up to 11000) come down to 100-2000 points (median about 600), and sparse scans (100) stay
#: as they are, so a neighbourhood holds a similar share of the surface whatever the density.
#: Measured on 20 training clouds and the 30 real scans, as a share of the median distance
#: between two clouds' rows, with the radii scaled alike: a random half of a cloud moves its
#: row by 0.10 (models) and 0.20 (scans) here, 0.10 and 0.23 at 0.05, 0.10 and 0.17 at 0.1;
#: a rotation by 0.16 and 0.14 here, 0.11 and 0.09 at 0.05, 0.21 and 0.16 at 0.1 (the voxel
#: grid does not turn). 0.08 trades the two, at half the time of 0.05.
FPFH_VOXEL = 0.08
#: Normals from the neighbours within this radius (a plane fit over about 5 voxels across: the
#: local surface, not its noise), at most FPFH_NORMAL_NN of them.
FPFH_NORMAL_RADIUS = 0.2
FPFH_NORMAL_NN = 30
#: A point with fewer neighbours than this within the normal radius (sparse scans: a pen seen
#: as 109 points) takes its normal from this many nearest points instead.
FPFH_NORMAL_MIN_NN = 6
#: FPFH radius: twice the normal radius (Rusu's rule: the feature must see beyond the patch
#: the normals came from); at most FPFH_NN neighbours, which bounds the time per point.
FPFH_RADIUS = 0.4
FPFH_NN = 100
#: Down-sampled clouds larger than this are subsampled (seeded): the pooled mean and SD over
#: 3000 points are as stable as over more, and the time stays bounded.
FPFH_MAX_POINTS = 3000
FPFH_BINS = 33
#: Normals point away from the centroid moved this far (in RMS radii) along the smallest
#: principal axis (see _orient): well off the plane of a flat scan, whose noise is a few
#: hundredths, and still inside a closed model thicker than half an RMS radius.
FPFH_ORIENT_OFFSET = 0.25

# --- extent ---------------------------------------------------------------------------------
#: Slices along the main axis for the width profile (about 10 points a slice on a 100-point
#: scan).
PROFILE_SLICES = 10
EXTENT_NAMES = ("mid_over_long", "short_over_long", "spread_mid_over_long",
                "spread_short_over_long", "main_axis_abs_skewness", "median_over_widest_slice",
                "wide_slice_fraction", "width_offset")


# --- the blocks ------------------------------------------------------------------------------

def esf_block(points: np.ndarray, seed: int = 0, draws: int = 8) -> np.ndarray:
    """toolsub's ESF of the normalised cloud, averaged over ``draws`` seeded draws (640)."""
    return EsfStep(seed=seed, draws=draws)([normalise(points)]).values[0]


def d2_block(points: np.ndarray, seed: int = 0) -> np.ndarray:
    """Osada's D2: the distribution of distances between random point pairs (D2_BINS values
    summing to 1), distances over the D2_QUANTILE-th quantile of themselves.

    It depends only on distances, so it is invariant to position, rotation and scale."""
    cloud = normalise(points)
    rng = np.random.default_rng(seed)
    n = len(cloud)
    first = rng.integers(0, n, D2_PAIRS)
    # Never a point with itself: the second index skips the first.
    second = (first + rng.integers(1, n, D2_PAIRS)) % n
    distances = np.linalg.norm(cloud[first] - cloud[second], axis=1)
    diameter = np.quantile(distances, D2_QUANTILE)
    scaled = np.minimum(distances / diameter, 1.0) if diameter > 0 else distances
    counts = np.bincount(np.minimum((scaled * D2_BINS).astype(np.int64), D2_BINS - 1),
                         minlength=D2_BINS)
    return counts / counts.sum()


def fpfh_block(points: np.ndarray, seed: int = 0) -> np.ndarray:
    """FPFH pooled over the cloud: the mean of each of the 33 bins over the points, then their
    standard deviations (66 values), on the voxel-down-sampled normalised cloud.

    Each of FPFH's three 11-bin histograms is scaled to sum to 1 per point; points without a
    neighbour within FPFH_RADIUS (an empty histogram) are left out of the pooling."""
    import open3d as o3d

    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(normalise(points)))
    cloud = cloud.voxel_down_sample(FPFH_VOXEL)
    kept = np.asarray(cloud.points)
    if len(kept) > FPFH_MAX_POINTS:
        # Sorted, so that the subset's order (and the pooled sums' rounding) is the cloud's.
        pick = np.sort(np.random.default_rng(seed).choice(len(kept), FPFH_MAX_POINTS,
                                                          replace=False))
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(kept[pick]))
        kept = kept[pick]
    _estimate_normals(cloud, kept)
    cloud.normals = o3d.utility.Vector3dVector(_orient(kept, np.asarray(cloud.normals)))
    histograms = np.asarray(o3d.pipelines.registration.compute_fpfh_feature(
        cloud, o3d.geometry.KDTreeSearchParamHybrid(radius=FPFH_RADIUS, max_nn=FPFH_NN)).data).T
    groups = histograms.reshape(len(histograms), 3, FPFH_BINS // 3)
    sums = groups.sum(axis=2, keepdims=True)
    found = (sums > 0).all(axis=(1, 2))
    if not found.any():
        raise DescriptorCloudError(f"no point has a neighbour within the FPFH radius "
                                   f"({FPFH_RADIUS} RMS radii): the cloud is too sparse")
    shares = (groups[found] / sums[found]).reshape(-1, FPFH_BINS)
    return np.concatenate([shares.mean(axis=0), shares.std(axis=0)])


def _orient(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """The normals' signs chosen to point away from a reference point inside or just beside the
    cloud: the centroid moved by FPFH_ORIENT_OFFSET along the smallest principal axis, towards
    the side where the bulk of the points lies (against the sign of their third moment along
    it, so that the choice does not depend on the axis's arbitrary sign).

    Open3D's signs are arbitrary. Pointing away from the centroid itself fails on flat clouds
    (a plate's centroid lies in its plane, so the signs flip from point to point), and
    propagating signs along the surface (Open3D's consistent tangent planes) flips whole faces
    at a box's edges. The moved centroid gives every point of a flat cloud the same side, and
    still lies inside a thick closed model (where it gives outward normals); it turns with the
    cloud and hardly moves with its density."""
    centred = points - points.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    axis = vectors[:, 0]
    along = centred @ axis
    if np.mean(along ** 3) > 0:
        axis = -axis
    reference = FPFH_ORIENT_OFFSET * axis
    flip = (normals * (centred - reference)).sum(axis=1) < 0
    normals = normals.copy()
    normals[flip] *= -1
    return normals


def _estimate_normals(cloud, points: np.ndarray) -> None:
    """Normals of an Open3D cloud from its neighbours within FPFH_NORMAL_RADIUS; a point with
    fewer than FPFH_NORMAL_MIN_NN there takes them from its FPFH_NORMAL_MIN_NN nearest instead
    (Open3D would give it the fixed normal (0, 0, 1), which does not turn with the cloud)."""
    import open3d as o3d
    from scipy.spatial import cKDTree

    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=FPFH_NORMAL_RADIUS,
                                                                max_nn=FPFH_NORMAL_NN))
    counts = cKDTree(points).query_ball_point(points, FPFH_NORMAL_RADIUS, return_length=True)
    sparse = counts < FPFH_NORMAL_MIN_NN
    if sparse.any():
        nearest = o3d.geometry.PointCloud(cloud.points)
        nearest.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(FPFH_NORMAL_MIN_NN))
        normals = np.asarray(cloud.normals)
        normals[sparse] = np.asarray(nearest.normals)[sparse]
        cloud.normals = o3d.utility.Vector3dVector(normals)


def extent_block(points: np.ndarray, seed: int = 0) -> np.ndarray:
    """Eight scale-free numbers from the principal axes (see EXTENT_NAMES):

    0-1: robust extents along the middle and shortest axes over the longest one's;
    2-3: the same for the spreads (square roots of the covariance's eigenvalues);
    4: |skewness| of the points along the main axis (a heavy end, as a hammer's head);
    5-7: a width profile over PROFILE_SLICES slices along the main axis (width: the RMS
    distance of a slice's points from their own centre across the axis): the median slice's
    width over the widest's (a handle against a head), the fraction of slices at least half as
    wide as the widest (how much of the length the wide part takes), and where the width lies
    along the axis: the width-weighted mean distance of the slices from the middle (0)
    towards an end (1); about 0.5 for an even width, more for a head at one end (a
    continuous number, where the widest slice's own position jumps between slices).

    Every number is a ratio or folded by an absolute value, so an axis's arbitrary sign and
    the cloud's rotation and scale do not matter. ``seed`` is unused (nothing is random)."""
    cloud = normalise(points)
    values, vectors = principal_axes(cloud)
    spreads = np.sqrt(np.clip(values, 0, None))
    projected = cloud @ vectors
    low, high = np.percentile(projected, DESCRIPTOR_EXTENT_PERCENTILES, axis=0)
    extents = np.sort(high - low)[::-1]
    main = projected[:, 0]
    skew = abs(float(np.mean(main ** 3))) / spreads[0] ** 3
    edges = np.linspace(low[0], high[0], PROFILE_SLICES + 1)
    slices = np.clip(np.searchsorted(edges, main, side="right") - 1, 0, PROFILE_SLICES - 1)
    widths = np.zeros(PROFILE_SLICES)
    for k in range(PROFILE_SLICES):
        across = projected[slices == k, 1:]
        if len(across) >= 2:
            widths[k] = np.sqrt(across.var(axis=0).sum())
    widest = int(np.argmax(widths))
    # Each slice's distance from the middle of the axis, 0 (middle) to 1 (an end): the sign of
    # the axis is arbitrary, the distance is not.
    offsets = np.abs((np.arange(PROFILE_SLICES) + 0.5) / PROFILE_SLICES - 0.5) * 2
    return np.array([ratio(extents[1], extents[0]), ratio(extents[2], extents[0]),
                     spreads[1] / spreads[0], spreads[2] / spreads[0], skew,
                     ratio(np.median(widths), widths[widest]),
                     float(np.mean(widths >= 0.5 * widths[widest])),
                     ratio(float(widths @ offsets), float(widths.sum()))])


def cues_block(points: np.ndarray, seed: int = 0) -> np.ndarray:
    """The functional cues (:func:`toolsub.features.cues.cue_row`), len(CUE_NAMES) values."""
    return cue_row(points, seed)


@dataclass(frozen=True)
class Block:
    """A descriptor block: its function ``(points, seed) -> row`` and its width."""

    function: Callable[..., np.ndarray]
    width: int


#: The blocks, in the canonical order of a step's parts and columns.
BLOCKS = {"esf": Block(esf_block, ESF_LENGTH), "d2": Block(d2_block, D2_BINS),
          "fpfh": Block(fpfh_block, 2 * FPFH_BINS),
          "extent": Block(extent_block, len(EXTENT_NAMES)),
          "cues": Block(cues_block, len(CUE_NAMES)),
          "parts": Block(part_row, len(PART_NAMES)),
          # Computed with the step's ``up`` (DescriptorStep.row), not from the cloud alone.
          "gravity": Block(gravity_cue_row, len(GRAVITY_CUE_NAMES))}
#: The blocks that need the rig's up direction.
UP_BLOCKS = ("gravity",)


# --- the step ---------------------------------------------------------------------------------

def check_up(up) -> tuple[float, float, float] | None:
    """``up`` as three floats (None stays None; not rescaled: the gravity cues divide by its
    length); ValueError on anything else."""
    if up is None:
        return None
    try:
        vector = np.asarray(up, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"up must be three numbers, not {up!r}") from None
    if vector.shape != (3,) or not np.isfinite(vector).all() or np.linalg.norm(vector) < 1e-9:
        raise ValueError(f"up must be three finite numbers, not all 0, not {up!r}")
    return tuple(float(v) for v in vector)


@dataclass(frozen=True)
class DescriptorStep:
    """The chosen blocks of each cloud, side by side in :data:`BLOCKS`' order.

    ``parts``: block names (any order; kept in the canonical one, no duplicates); ``seed``:
    seeds every random block (0 to 2**32 - 1); ``draws``: ESF draws averaged (1 to 64);
    ``up``: the rig's up direction (the table's normal toward the camera, in the clouds'
    frame), which the ``gravity`` block needs and no other block reads. The same clouds and
    step give the same rows, whatever ``n_jobs``.

    >>> DescriptorStep(("cues", "gravity"), up=(0.0, 0.19, 0.98))
    """

    parts: tuple[str, ...] = ("esf", "d2", "fpfh", "extent")
    seed: int = 0
    draws: int = 8
    up: tuple[float, float, float] | None = None
    modality = "shape"

    def __post_init__(self):
        parts = self.parts
        if isinstance(parts, str) or not isinstance(parts, (tuple, list)):
            raise ValueError(f"parts must be a list of block names ({', '.join(BLOCKS)}), not "
                             f"{parts!r}")
        if not parts:
            raise ValueError(f"a descriptor step needs at least one part of {', '.join(BLOCKS)}")
        for part in parts:
            if not isinstance(part, str) or part not in BLOCKS:
                raise ValueError(f"unknown descriptor part {part!r}; the parts are "
                                 f"{', '.join(BLOCKS)}")
        if len(set(parts)) != len(parts):
            raise ValueError(f"descriptor parts repeat: {list(parts)}")
        object.__setattr__(self, "parts", tuple(p for p in BLOCKS if p in parts))
        object.__setattr__(self, "seed", check_seed(self.seed))
        object.__setattr__(self, "draws", check_draws(self.draws))
        object.__setattr__(self, "up", check_up(self.up))

    @property
    def kind(self) -> str:
        """``"descriptors:" + "+".join(parts)``: what a scorer trained on this step takes."""
        return f"{FAMILY}:{'+'.join(self.parts)}"

    def blocks(self) -> list[DescriptorStep]:
        """A step of each block alone, in column order: their rows side by side are this
        step's row (each block is computed from the cloud, independently of the others)."""
        return [replace(self, parts=(part,)) for part in self.parts]

    def width(self) -> int:
        """Features per cloud: the sum of the parts' widths."""
        return sum(BLOCKS[p].width for p in self.parts)

    def columns(self) -> list[str]:
        """A name for each feature (``"d2_0"``, ..., ``"extent_mid_over_long"``), in column
        order."""
        names = []
        for part in self.parts:
            labels = {"extent": EXTENT_NAMES, "cues": CUE_NAMES, "parts": PART_NAMES,
                      "gravity": GRAVITY_CUE_NAMES}.get(part, range(BLOCKS[part].width))
            names += [f"{part}_{label}" for label in labels]
        return names

    def block_columns(self, parts) -> np.ndarray:
        """The indices, in this step's row, of the columns of its blocks ``parts`` (in column
        order): a row of this step cut down to a step of ``parts`` alone."""
        unknown = [p for p in parts if p not in self.parts]
        if unknown:
            raise ValueError(f"blocks {unknown} are not in the step's {list(self.parts)}")
        starts = np.cumsum([0] + [BLOCKS[p].width for p in self.parts])
        return np.concatenate([np.arange(starts[i], starts[i + 1], dtype=np.int64)
                               for i, p in enumerate(self.parts) if p in parts])

    def row(self, points, name: str | None = None) -> np.ndarray:
        """One cloud's features, ``(width(),)``."""
        cloud = check_cloud(points, name)
        out = []
        for part in self.parts:
            try:
                if part == "esf":
                    out.append(esf_block(cloud, self.seed, self.draws))
                elif part in UP_BLOCKS:
                    if self.up is None:
                        raise DescriptorCloudError(f"the {part} block needs the rig's up "
                                                   f"direction: give the step an up")
                    out.append(BLOCKS[part].function(cloud, self.up, self.seed))
                else:
                    out.append(BLOCKS[part].function(cloud, self.seed))
            except DescriptorCloudError as exc:
                raise DescriptorCloudError(f"{name}: {exc}" if name else str(exc)) from None
        return np.concatenate(out)

    def __call__(self, clouds: Sequence[np.ndarray], names: Sequence[str] | None = None,
                 n_jobs: int = 1) -> Features:
        """Features of every cloud, one row each, computed on ``n_jobs`` threads (-1: all
        cores). ``names`` label the clouds in error messages."""
        from toolsub.features.esf import resolve_jobs

        clouds = list(clouds)
        labels = list(names) if names is not None else [f"cloud {i}" for i in
                                                        range(len(clouds))]
        if len(labels) != len(clouds):
            raise ValueError(f"{len(labels)} names for {len(clouds)} clouds")
        jobs = min(resolve_jobs(n_jobs), len(clouds))
        if jobs <= 1:
            rows = [self.row(c, n) for c, n in zip(clouds, labels)]
        else:
            # Threads, not processes: ESF releases the GIL and Open3D runs its own OpenMP
            # threads, while each process pays its start-up and Open3D's import
            # (benchmarks/descriptors.py compares the two).
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(max_workers=jobs) as pool:
                rows = list(pool.map(self.row, clouds, labels))
        return Features(self.kind, np.stack(rows) if rows else np.empty((0, self.width())))

    def to_meta(self) -> dict:
        up = {} if self.up is None else {"up": list(self.up)}
        return {"kind": self.kind, "parts": list(self.parts), "seed": self.seed,
                "draws": self.draws, "version": VERSION, **up}

    @classmethod
    def from_meta(cls, meta: dict) -> DescriptorStep:
        """The step a manifest entry describes; ValueError on anything else (an unknown or
        repeated part, a kind that does not match the parts, draws outside 1..64, a seed
        that is not a whole number, another version, unknown keys)."""
        if not isinstance(meta, dict):
            raise ValueError(f"a descriptor step is described by an object, not "
                             f"{type(meta).__name__}")
        expected = {"kind", "parts", "seed", "draws", "version"}
        if set(meta) - {"up"} != expected:
            extra = sorted(set(meta) - expected - {"up"})
            missing = sorted(expected - set(meta))
            raise ValueError("descriptor step: " + "; ".join(
                ([f"unknown keys {extra}"] if extra else []) +
                ([f"missing keys {missing}"] if missing else [])))
        if meta["version"] != VERSION or isinstance(meta["version"], bool):
            raise ValueError(f"descriptor step version {meta['version']!r}; this toolsub "
                             f"computes version {VERSION}")
        parts = meta["parts"]
        if not isinstance(parts, list):
            raise ValueError(f"descriptor parts must be a list, not {type(parts).__name__}")
        step = cls(parts=tuple(parts), seed=meta["seed"], draws=meta["draws"],
                   up=meta.get("up"))
        if list(step.parts) != parts or meta["kind"] != step.kind:
            raise ValueError(f"descriptor step kind {meta['kind']!r} does not match its parts "
                             f"{parts!r} (expected {step.kind!r})")
        return step
