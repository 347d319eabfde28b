"""Cloud checks and frames shared by ESF, descriptors, cues and parts.

>>> cloud = validate_cloud(points, "mug.ply")   # (n, 3) float32, C order: what ESF takes
>>> cloud = check_cloud(points, "mug.ply")      # (n, 3) float64: what every descriptor takes
>>> frame = principal_frame(cloud)              # normalised, in its principal axes

One rule decides whether a cloud can be described (:func:`check_points`): real, finite
coordinates, enough points, and not all on one line. ESF and the descriptors apply it with
their own minimum, conversion and error class. This module imports no other module of
:mod:`toolsub.features`, so every one of them can import it.
"""

from __future__ import annotations

import numpy as np

from toolsub.errors import CloudError

#: Below this ratio of the second to the first principal spread a cloud is a line: no
#: triangles for ESF, no normals or surface for the descriptors.
COLLINEAR_RATIO = 1e-6
#: ESF draws point triples: it needs 3 points (counted as given; fewer than 3 distinct ones
#: lie on a line, which the collinear test refuses).
ESF_MIN_POINTS = 3
#: Fewer distinct points than this carry no shape worth describing (and leave FPFH without
#: neighbours); the smallest training clouds hold 52, the smallest real scans about 100.
DESCRIPTOR_MIN_POINTS = 10

#: Robust extents: the range between two percentiles of a cloud's projections, so that a stray
#: point of a scan does not stretch it. The two blocks that use one were defined separately,
#: each with its own trim, and each is frozen with what it defines, so the values differ:
#: the descriptors' ``extent`` block (its rows are descriptor step version 1, which saved
#: models were trained on) trims 1 % at either end;
DESCRIPTOR_EXTENT_PERCENTILES = (1.0, 99.0)
#: the cues and parts (defined, with these percentiles, in docs/experiments.md before the
#: experiments were run on them) trim 2 %.
CUE_EXTENT_PERCENTILES = (2.0, 98.0)
#: Cues and parts subsample larger clouds (seeded) to this many points first: they are shares
#: and ratios, which a few thousand points give as well as ten thousand, in a fifth of the
#: time. The same seed gives both the same points.
CUE_MAX_POINTS = 2000


class DescriptorCloudError(CloudError):
    """A cloud that no shape descriptor can be computed from (too few points, NaN, a line)."""


# --- the check ---------------------------------------------------------------------------------

def check_points(points, prefix: str, *, min_points: int, distinct: bool, dtype,
                 contiguous: bool, needs: str, error: type[CloudError] = CloudError
                 ) -> np.ndarray:
    """``points`` converted to ``dtype``, or ``error`` naming the first rule they break: real
    numbers, an ``(n, 3)`` array, at least ``min_points`` points (``distinct``: distinct
    points, counted after the conversion), finite, not all in one spot, not on a line.

    ``prefix`` starts every message (the file, as ``"mug.ply: "``); ``needs`` says who needs
    it (``"ESF needs"``). ``contiguous``: a C-ordered array, not copied when it already is one
    (for native code); otherwise a copy in the input's memory order."""
    array = np.asarray(points)
    if array.dtype.kind not in "fiu":
        raise error(f"{prefix}coordinates must be real numbers, not {array.dtype}")
    if array.ndim != 2 or array.shape[1] != 3:
        raise error(f"{prefix}expected an (n, 3) array of points, got shape {array.shape}")
    if not distinct and len(array) < min_points:
        raise error(f"{prefix}{len(array)} points; {needs} at least {min_points} points")
    with np.errstate(over="ignore", invalid="ignore"):
        cloud = np.ascontiguousarray(array, dtype=dtype) if contiguous else array.astype(dtype)
    finite = np.isfinite(cloud).all(axis=1)
    if not finite.all():
        raise error(f"{prefix}{int((~finite).sum())} points have NaN or infinite coordinates "
                    f"(the first is point {int(np.flatnonzero(~finite)[0])})")
    if len(cloud) and (cloud == cloud[0]).all():
        raise error(f"{prefix}all {len(cloud)} points coincide: {needs} a surface")
    if distinct:
        count = _distinct_count(cloud, min_points)
        if count < min_points:
            raise error(f"{prefix}{count} distinct points; {needs} at least {min_points} "
                        f"distinct points")
    spreads = np.sqrt(np.clip(np.linalg.eigvalsh(_moments(normalise(cloud))), 0, None))
    if spreads[1] <= COLLINEAR_RATIO * spreads[2]:
        raise error(f"{prefix}the points lie on a line (collinear, or fewer than 3 distinct "
                    f"points): {needs} a surface")
    return cloud


#: Distinct points are first counted among this many leading points (see _distinct_count).
DISTINCT_PREFIX = 64


def _distinct_count(cloud: np.ndarray, enough: int) -> int:
    """The number of distinct points of ``cloud``, or, when its first
    :data:`DISTINCT_PREFIX` points already hold ``enough`` distinct ones, theirs (at least
    ``enough``, which is all a check needs to know). Sorting every row of a large cloud to
    count them exactly took milliseconds per cloud, three times per cloud described (the
    descriptor step, the cues and the parts each check the cloud they are given)."""
    if len(cloud) > DISTINCT_PREFIX:
        count = len(np.unique(cloud[:DISTINCT_PREFIX], axis=0))
        if count >= enough:
            return count
    return len(np.unique(cloud, axis=0)) if len(cloud) else 0


def validate_cloud(points, name: str | None = None) -> np.ndarray:
    """``points`` as a C-contiguous ``(N, 3)`` float32 array fit for ESF, or a CloudError
    (its message starts with ``name``, or ``"cloud"``)."""
    return check_points(points, f"{name or 'cloud'}: ", min_points=ESF_MIN_POINTS,
                        distinct=False, dtype=np.float32, contiguous=True, needs="ESF needs")


def check_cloud(points, name: str | None = None) -> np.ndarray:
    """``points`` as an ``(n, 3)`` float64 array fit for every descriptor block, or a
    :class:`DescriptorCloudError` saying what is wrong (prefixed by ``name`` when given)."""
    return check_points(points, f"{name}: " if name else "", min_points=DESCRIPTOR_MIN_POINTS,
                        distinct=True, dtype=np.float64, contiguous=False,
                        needs="shape descriptors need", error=DescriptorCloudError)


# --- frames ------------------------------------------------------------------------------------

def normalise(points: np.ndarray) -> np.ndarray:
    """The cloud centred on its centroid and scaled to unit RMS radius (float64).

    It is divided by its largest coordinate first, so that huge coordinates cannot overflow
    and a cloud scaled by a power of ten or two normalises to the very same numbers (the
    division is the first rounding)."""
    cloud = np.asarray(points, dtype=np.float64)
    cloud = cloud / np.abs(cloud).max()
    cloud = cloud - cloud.mean(axis=0)
    return cloud / np.sqrt((cloud ** 2).sum(axis=1).mean())


def _moments(cloud: np.ndarray) -> np.ndarray:
    """The second-moment matrix of a centred cloud."""
    return cloud.T @ cloud / len(cloud)


def principal_axes(cloud: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(variances, axes)`` of a centred cloud: the eigenvalues of its second moments in
    descending order, and the matching unit axes as columns (each of arbitrary sign)."""
    values, vectors = np.linalg.eigh(_moments(cloud))
    order = np.argsort(values)[::-1]
    return values[order], vectors[:, order]


def principal_frame(points: np.ndarray) -> np.ndarray:
    """The normalised cloud in its principal frame: columns long, mid, up (descending
    spreads; each axis's sign fixed so that its third moment is positive, which makes the
    frame a function of the cloud, not of the eigen-solver)."""
    cloud = normalise(points)
    frame = cloud @ principal_axes(cloud)[1]
    signs = np.where(np.mean(frame ** 3, axis=0) < 0, -1.0, 1.0)
    return frame * signs


def subsample(cloud: np.ndarray, seed: int, limit: int = CUE_MAX_POINTS) -> np.ndarray:
    """At most ``limit`` of the cloud's points, chosen with ``seed``; sorted, so that the
    subset keeps the cloud's order (and its sums' rounding)."""
    if len(cloud) <= limit:
        return cloud
    return cloud[np.sort(np.random.default_rng(seed).choice(len(cloud), limit, replace=False))]


def robust_extent(values: np.ndarray, percentiles=CUE_EXTENT_PERCENTILES) -> float:
    """The range between ``percentiles`` of ``values`` (by default the cues' and parts')."""
    low, high = np.percentile(values, percentiles)
    return float(high - low)


def ratio(a: float, b: float) -> float:
    """``a / b``, or 0 where ``b`` is not positive (an empty or flat part has no ratio)."""
    return float(a / b) if b > 0 else 0.0
