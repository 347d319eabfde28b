"""Superquadric (SQ) models of tools, after Abelha et al. (2016): fast, robust fits.

>>> fit = fit_superquadric(points, seed=0)          # one SQ: sizes, exponents, pose, residual
>>> tool = fit_tool(points, seed=0)                 # two SQs (handle + acting part) and a split
>>> tool.features                                   # fixed-length, scale-free parameter vector

An SQ of sizes ``a1, a2, a3`` and shape exponents ``e1`` (profile along z) and ``e2`` (cross
section in x-y) is the surface ``F(x, y, z) = 1`` of

    F = (|x/a1|^(2/e2) + |y/a2|^(2/e2))^(e2/e1) + |z/a3|^(2/e1)

in its own frame. Fitting minimises, with bounded least squares, the *radial* distance of each
point to the surface, ``|p| |1 - F(p)^(-e1/2)|``: a geometric distance that does not reward
shrinking the model and does not stick at the exponent bounds the way the raw ``F - 1`` does.
Clouds are first centred and scaled to unit RMS radius (the released clouds range from 0.1 to
millions in their units), the pose is started from the principal axes (z along the longest), and
the fit restarts from a few exponent pairs, keeping the best. Large clouds are subsampled, with
the seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from toolsub.features.clouds import check_points

EXPONENT_BOUNDS = (0.1, 2.0)
#: Starting exponent pairs (e1, e2): box-like, cylinder-like, ellipsoid-like, pinched.
RESTARTS = ((0.3, 0.3), (0.3, 1.0), (1.0, 1.0), (1.0, 0.3))
MAX_POINTS = 1000
#: The restarts run on this many points; the best is then refined on all (up to MAX_POINTS).
RESTART_POINTS = 400
_TINY = 1e-12


@dataclass(frozen=True)
class Superquadric:
    """One fitted SQ, in the cloud's own units."""

    sizes: np.ndarray       # (3,) a1, a2, a3
    exponents: np.ndarray   # (2,) e1, e2
    rotation: np.ndarray    # (3, 3): columns are the SQ's x, y, z axes in cloud coordinates
    centre: np.ndarray      # (3,)
    residual: float         # RMS radial distance of the fitted points / the largest size

    @property
    def volume(self) -> float:
        """Volume of the SQ (Jaklic et al.: 2 a1 a2 a3 e1 e2 B(e1/2+1, e1) B(e2/2, e2/2))."""
        from scipy.special import beta

        e1, e2 = self.exponents
        return float(2 * np.prod(self.sizes) * e1 * e2 * beta(e1 / 2 + 1, e1) *
                     beta(e2 / 2, e2 / 2))

    def surface(self, n: int = 24) -> np.ndarray:
        """Points on the surface, ``(n, 2n, 3)`` in cloud coordinates, for drawing."""
        eta = np.linspace(-np.pi / 2, np.pi / 2, n)[:, None]
        omega = np.linspace(-np.pi, np.pi, 2 * n)[None, :]
        e1, e2 = self.exponents
        a1, a2, a3 = self.sizes
        local = np.stack([a1 * _signed_power(np.cos(eta), e1) * _signed_power(np.cos(omega), e2),
                          a2 * _signed_power(np.cos(eta), e1) * _signed_power(np.sin(omega), e2),
                          a3 * _signed_power(np.sin(eta), e1) * np.ones_like(omega)], axis=-1)
        return local @ self.rotation.T + self.centre


def _signed_power(x, e):
    return np.sign(x) * np.abs(x) ** e


def radial_distance(points: np.ndarray, sizes, exponents) -> np.ndarray:
    """Radial distance of points (in the SQ frame) to the SQ surface, computed in logs so that
    exponents down to 0.1 (powers of 20) neither overflow nor underflow."""
    e1, e2 = exponents
    logs = np.log(np.abs(points) / np.asarray(sizes) + _TINY)
    xy = np.logaddexp((2 / e2) * logs[:, 0], (2 / e2) * logs[:, 1])
    log_f = np.logaddexp((e2 / e1) * xy, (2 / e1) * logs[:, 2])
    norm = np.linalg.norm(points, axis=1)
    return norm * np.abs(1.0 - np.exp(-0.5 * e1 * log_f))


def fit_superquadric(points, seed: int = 0, max_points: int = MAX_POINTS,
                     restarts=RESTARTS) -> Superquadric:
    """Fit one SQ to an ``(N, 3)`` cloud; see the module docstring for the method."""
    cloud = _checked(points)
    rng = np.random.default_rng(seed)
    if len(cloud) > max_points:
        cloud = cloud[rng.choice(len(cloud), max_points, replace=False)]
    centre = cloud.mean(axis=0)
    scale = np.sqrt(((cloud - centre) ** 2).sum(axis=1).mean())
    unit = (cloud - centre) / scale
    axes, extents = _principal_axes(unit)

    coarse = unit[rng.choice(len(unit), RESTART_POINTS, replace=False)] \
        if len(unit) > RESTART_POINTS else unit
    bounds = _bounds(extents)
    best = None
    for e1, e2 in restarts:
        start = np.concatenate([extents, [e1, e2], Rotation.from_matrix(axes).as_rotvec(),
                                np.zeros(3)])
        result = least_squares(_residuals, start, args=(coarse,), bounds=bounds, method="trf",
                               x_scale="jac", max_nfev=60, ftol=1e-6, xtol=1e-6)
        if best is None or result.cost < best.cost:
            best = result
    best = least_squares(_residuals, best.x, args=(unit,), bounds=bounds, method="trf",
                         x_scale="jac", max_nfev=50, ftol=1e-6, xtol=1e-6)
    sizes, exponents, rotvec, shift = np.split(best.x, [3, 5, 8])
    rotation = Rotation.from_rotvec(rotvec).as_matrix()
    residual = float(np.sqrt(2 * best.cost / len(unit)) / sizes.max())
    return Superquadric(sizes=sizes * scale, exponents=exponents, rotation=rotation,
                        centre=centre + shift * scale, residual=residual)


def _residuals(theta, unit):
    sizes, exponents, rotvec, shift = np.split(theta, [3, 5, 8])
    local = (unit - shift) @ Rotation.from_rotvec(rotvec).as_matrix()
    return radial_distance(local, sizes, exponents)


def _bounds(extents):
    # Along the main (z) axis the cloud shows the whole length even in a partial view, so the
    # size may not run far past it: without this bound a pinched (e1 near 2) SQ can grow a long
    # spike beyond a thin handle at little radial cost. Across it, a partial view may show only
    # part of the width, so those sizes get more room.
    room = np.array([4.0, 4.0, 1.3])
    low = np.concatenate([np.full(3, 1e-3), [EXPONENT_BOUNDS[0]] * 2, np.full(6, -np.inf)])
    high = np.concatenate([np.maximum(room * extents, 1e-2), [EXPONENT_BOUNDS[1]] * 2,
                           np.full(6, np.inf)])
    return low, high


def _principal_axes(unit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation whose columns are the principal axes, z the longest (right-handed), and the
    half-extents of the cloud along them (robust percentiles)."""
    _, vectors = np.linalg.eigh(np.cov(unit.T))
    axes = vectors[:, [1, 0, 2]]          # eigh sorts ascending: x = middle, y = short, z = long
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    projected = unit @ axes
    low, high = np.percentile(projected, [1, 99], axis=0)
    extents = np.maximum((high - low) / 2, 1e-2)
    return axes, extents


#: A superquadric is fitted to at least this many points.
SQ_MIN_POINTS = 10


def _checked(points) -> np.ndarray:
    return check_points(points, "", min_points=SQ_MIN_POINTS, distinct=False,
                        dtype=np.float64, contiguous=False, needs="a superquadric needs")


# --- two-part tools --------------------------------------------------------------------------

@dataclass(frozen=True)
class ToolFit:
    """A tool as two SQs, the larger (by volume) first, split across its main axis."""

    parts: tuple[Superquadric, Superquadric]
    split: float            # where along the main axis, as a fraction from the min end
    axis: np.ndarray        # the main axis (unit vector)

    @property
    def features(self) -> np.ndarray:
        return tool_features(self)

    @property
    def residual(self) -> float:
        return float(np.mean([p.residual for p in self.parts]))


#: Names of the entries of :func:`tool_features`, in order.
FEATURE_NAMES = (
    "big_size_x", "big_size_y", "big_size_z", "big_e1", "big_e2",
    "small_size_x", "small_size_y", "small_size_z", "small_e1", "small_e2",
    "centre_distance", "axis_alignment", "volume_ratio", "split",
)


def fit_tool(points, seed: int = 0, max_points: int = MAX_POINTS) -> ToolFit:
    """Split the cloud where its cross-section changes most along the main axis (handle vs
    acting part) and fit one SQ to each side."""
    cloud = _checked(points)
    rng = np.random.default_rng(seed)
    if len(cloud) > max_points:
        cloud = cloud[rng.choice(len(cloud), max_points, replace=False)]
    centre = cloud.mean(axis=0)
    axes, _ = _principal_axes((cloud - centre) / np.std(cloud))
    axis = axes[:, 2]
    position = (cloud - centre) @ axis
    split = best_split(position, np.linalg.norm((cloud - centre) - np.outer(position, axis),
                                                axis=1))
    cut = position.min() + split * (position.max() - position.min())
    sides = [cloud[position <= cut], cloud[position > cut]]
    parts = [fit_superquadric(side, seed=seed + k, max_points=max_points // 2)
             for k, side in enumerate(sides)]
    parts.sort(key=lambda p: -p.volume)
    return ToolFit(parts=(parts[0], parts[1]), split=split, axis=axis)


def best_split(position: np.ndarray, radius: np.ndarray, bins: int = 24,
               margin: float = 0.15) -> float:
    """Where along the axis (fraction in [margin, 1 - margin]) the cross-section profile is best
    described as two constant widths: the split of a two-segment fit to the binned radius."""
    edges = np.linspace(position.min(), position.max(), bins + 1)
    which = np.clip(np.digitize(position, edges) - 1, 0, bins - 1)
    profile = np.array([np.percentile(radius[which == b], 90) if (which == b).any() else 0.0
                        for b in range(bins)])
    best, best_cost = 0.5, np.inf
    for k in range(int(margin * bins), int((1 - margin) * bins) + 1):
        left, right = profile[:k], profile[k:]
        cost = ((left - left.mean()) ** 2).sum() + ((right - right.mean()) ** 2).sum()
        if cost < best_cost:
            best, best_cost = k / bins, cost
    return best


def tool_features(tool: ToolFit) -> np.ndarray:
    """A scale-free vector of the two-part model (see FEATURE_NAMES): sizes relative to the
    tool's length with the cross-section sizes sorted, exponents, the parts' distance relative
    to the length, how parallel their z axes are, their volume ratio and the split."""
    big, small = tool.parts
    length = max(2 * big.sizes[2] + 2 * small.sizes[2], 1e-12)
    rows = []
    for part in (big, small):
        cross = np.sort(part.sizes[:2])[::-1]
        rows.extend([cross[0] / length, cross[1] / length, part.sizes[2] / length,
                     *part.exponents])
    rows.append(np.linalg.norm(big.centre - small.centre) / length)
    rows.append(abs(float(big.rotation[:, 2] @ small.rotation[:, 2])))
    rows.append(small.volume / max(big.volume, 1e-300))
    rows.append(min(tool.split, 1 - tool.split))
    return np.array(rows)
