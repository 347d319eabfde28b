"""Partial views of a complete point cloud, as one depth camera would see it.

The paper's shape networks learn from complete 3-D models but judge single views taken by an
RGB-D camera above a table. :func:`simulate_views` makes such views from a complete cloud:

>>> views = simulate_views(points, ViewSettings(views=8), seed=0)   # list of (m, 3) arrays
>>> views[0].camera, views[0].points

Each view puts a camera on a random direction at ``distance`` times the cloud's bounding-box
diagonal from its centre: with ``camera="sphere"``, uniform over the sphere (the training
models share no "up" axis, so every pose of a tool lying on a table is one of these
directions); with ``camera="above"``, as the real scans were taken, from above a table on
which the object rests on its flattest side (its smallest principal axis vertical, either way
up), at an elevation drawn uniformly between ``elevation`` degrees and straight down, any
azimuth. The camera keeps the points it sees (hidden-point removal, Katz, Tal and Basri,
SIGGRAPH 2007), optionally moves each point along its viewing ray by Gaussian depth noise (a
fraction of the diagonal), and keeps at most ``points`` of them (a uniform, seeded subset: real single-view
clouds hold a few thousand points); with ``min_points`` set, each view's count is drawn
log-uniformly between ``min_points`` and ``points`` instead. With ``spread=True`` the
directions of a cloud's views are spread evenly instead of drawn one by one (a few views then
see every side). The same cloud, settings and seed give the same views.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from toolsub.errors import ToolsubError

CAMERAS = ("sphere", "above")


@dataclass(frozen=True)
class ViewSettings:
    """How views are simulated (saved with the features they produce).

    ``views``: per cloud; ``points``: at most this many per view (``0``: all visible);
    ``depth_noise``: SD of the noise along the ray, as a fraction of the bounding-box
    diagonal; ``distance``: camera distance in diagonals; ``radius_factor``: the
    hidden-point-removal sphere's radius over the farthest point's distance (larger keeps
    fewer points at grazing angles).
    """

    views: int = 8
    points: int = 2500
    depth_noise: float = 0.002
    distance: float = 3.0
    radius_factor: float = 100.0
    #: "sphere" or "above" (see the module text).
    camera: str = "sphere"
    #: With ``camera="above"``: the lowest camera elevation over the table, in degrees.
    elevation: float = 30.0
    #: 0: every view keeps ``points``; else each view's count is drawn log-uniformly between
    #: ``min_points`` and ``points``.
    min_points: int = 0
    #: False: each camera direction drawn independently; True: the ``views`` directions spread
    #: evenly, at a seeded random orientation (see :func:`spread_directions` and
    #: :func:`spread_directions_above`), so that a few views see every side of the cloud.
    spread: bool = False

    def __post_init__(self):
        if not 1 <= self.views <= 1000:
            raise ValueError(f"views must be from 1 to 1000, not {self.views}")
        if self.points < 0 or self.depth_noise < 0 or self.distance <= 0.5 or \
                self.radius_factor <= 1 or self.camera not in CAMERAS or \
                not 0 <= self.elevation <= 90 or \
                not (self.min_points == 0 or 10 <= self.min_points <= self.points) or \
                not isinstance(self.spread, bool):
            raise ValueError(f"invalid view settings {self}")

    def to_meta(self) -> dict:
        """The settings as saved; ``spread`` only when set, so that the meta of settings made
        before it existed (and the cells keyed by it) is unchanged."""
        meta = asdict(self)
        if not self.spread:
            del meta["spread"]
        return meta


@dataclass(frozen=True)
class View:
    """One simulated view: the camera position and the points it sees (cloud coordinates)."""

    camera: np.ndarray
    points: np.ndarray


class ViewError(ToolsubError, ValueError):
    """A cloud from which no view can be made (too few points, or all on a line or plane)."""


def visible_points(points: np.ndarray, camera: np.ndarray, radius_factor: float = 100.0
                   ) -> np.ndarray:
    """Indices of the points seen from ``camera`` (hidden-point removal by spherical flipping:
    the visible points are those whose flipped image lies on the convex hull of the flipped
    cloud and the camera)."""
    from scipy.spatial import ConvexHull, QhullError

    rel = np.asarray(points, dtype=np.float64) - camera
    norms = np.linalg.norm(rel, axis=1)
    norms = np.where(norms == 0, 1e-12, norms)
    radius = norms.max() * radius_factor
    flipped = rel + 2.0 * (radius - norms)[:, None] * rel / norms[:, None]
    try:
        hull = ConvexHull(np.vstack([flipped, np.zeros(3)]))
    except (QhullError, ValueError) as exc:
        raise ViewError(f"hidden-point removal failed ({str(exc).splitlines()[0]})") from None
    vertices = hull.vertices
    return np.sort(vertices[vertices < len(rel)])


def table_axes(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(long, mid, up)``: the principal axes of a cloud resting on a table by its flattest
    side (up: the smallest axis, the table's normal)."""
    centred = points - points.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    return vectors[:, 2], vectors[:, 1], vectors[:, 0]


def random_directions(count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` unit vectors, uniform over the sphere."""
    v = rng.normal(size=(count, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def directions_above(points: np.ndarray, count: int, elevation: float,
                     rng: np.random.Generator) -> np.ndarray:
    """``count`` camera directions from above a table the cloud rests on by its flattest side:
    the table's normal is the cloud's smallest principal axis (its sign drawn per view: a tool
    may lie either way up), elevations uniform in ``[elevation, 90]`` degrees, any azimuth."""
    long_axis, mid_axis, up = table_axes(points)
    out = np.empty((count, 3))
    for i in range(count):
        sign = 1.0 if rng.random() < 0.5 else -1.0
        height = np.radians(rng.uniform(elevation, 90.0))
        azimuth = rng.uniform(0.0, 2 * np.pi)
        flat = np.cos(azimuth) * long_axis + np.sin(azimuth) * mid_axis
        out[i] = np.cos(height) * flat + np.sin(height) * sign * up
    return out


def spread_directions(count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` unit vectors spread nearly evenly over the sphere (a Fibonacci lattice: about
    equal areas around each, for any count), turned by a uniformly random rotation: every
    direction is still uniform over the sphere, and no two crowd each other as independent
    draws may."""
    from scipy.spatial.transform import Rotation

    k = np.arange(count) + 0.5
    height = 1.0 - 2.0 * k / count
    ring = np.sqrt(1.0 - height ** 2)
    angle = np.pi * (1.0 + np.sqrt(5.0)) * k
    lattice = np.column_stack([ring * np.cos(angle), ring * np.sin(angle), height])
    return Rotation.random(random_state=rng).apply(lattice)


def spread_directions_above(points: np.ndarray, count: int, elevation: float,
                            rng: np.random.Generator) -> np.ndarray:
    """Like :func:`directions_above`, with the ``count`` views spread: azimuths evenly around
    the object from a random start, elevations stratified (one uniform draw in each of
    ``count`` equal bands between ``elevation`` and 90 degrees, in a random order), and the two
    ways up alternating from a random first."""
    long_axis, mid_axis, up = table_axes(points)
    first = 0 if rng.random() < 0.5 else 1
    start = rng.uniform(0.0, 2 * np.pi)
    bands = rng.permutation(count)
    out = np.empty((count, 3))
    for i in range(count):
        sign = 1.0 if (i + first) % 2 == 0 else -1.0
        lower = elevation + (90.0 - elevation) * bands[i] / count
        height = np.radians(rng.uniform(lower, lower + (90.0 - elevation) / count))
        azimuth = start + 2 * np.pi * i / count
        flat = np.cos(azimuth) * long_axis + np.sin(azimuth) * mid_axis
        out[i] = np.cos(height) * flat + np.sin(height) * sign * up
    return out


def simulate_views(points: np.ndarray, settings: ViewSettings = ViewSettings(), seed: int = 0
                   ) -> list[View]:
    """``settings.views`` simulated single views of a complete cloud (see the module text)."""
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 10 or \
            not np.isfinite(points).all():
        raise ViewError(f"a view needs a finite (n, 3) cloud of at least 10 points, got "
                        f"shape {points.shape}")
    rng = np.random.default_rng(seed)
    centre = (points.min(axis=0) + points.max(axis=0)) / 2
    diagonal = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    if diagonal == 0:
        raise ViewError("every point of the cloud is the same point")
    views = []
    if settings.camera == "sphere":
        directions = (spread_directions if settings.spread else random_directions)(
            settings.views, rng)
    else:
        directions = (spread_directions_above if settings.spread else directions_above)(
            points, settings.views, settings.elevation, rng)
    for direction in directions:
        camera = centre + direction * settings.distance * diagonal
        seen = points[visible_points(points, camera, settings.radius_factor)]
        if settings.depth_noise:
            rays = seen - camera
            rays /= np.linalg.norm(rays, axis=1, keepdims=True)
            seen = seen + rays * rng.normal(0.0, settings.depth_noise * diagonal,
                                            size=(len(seen), 1))
        keep = settings.points
        if settings.min_points:
            keep = int(round(np.exp(rng.uniform(np.log(settings.min_points),
                                                np.log(settings.points)))))
        if keep and len(seen) > keep:
            seen = seen[np.sort(rng.choice(len(seen), keep, replace=False))]
        views.append(View(camera=camera, points=seen))
    return views
