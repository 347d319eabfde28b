"""The robot's camera, simulated: a generated object resting on a table, seen as the data set's
scans were taken, in metres and in the camera's frame, the up direction kept.

>>> from toolsub.studies.household.rig import Rig, rig_from_scans, view
>>> rig = rig_from_scans(clouds)                   # the data set's rig, from its scans alone
>>> points = view(mesh, rig, seed=3)               # (n, 3) metres, camera frame; rig.up is up

A rig is what the scans say about the camera, read without their labels
(:func:`rig_from_scans`): the up direction (the table's normal, toward the camera) as the
median of the scans' smallest principal axes, turned toward the camera, unless the data set
declares one; where the objects stand in the camera's frame (the median of the scans' centres);
the angle between neighbouring pixels (the scans' median point spacing over their median
distance from the camera); and the depth noise (the median residual of a local plane through
each point's 10 neighbours, turned into the noise along a ray that gives the same residual on a
flat patch seen through the rig). :func:`view` puts the object in a stable pose drawn by its
probability, turned by a random angle about up, at that place; keeps, for each pixel, the range
of the nearest of dense seeded surface samples, on the ray through the pixel's centre (a depth
buffer); and adds Gaussian noise along each ray. The points a view holds follow from the
object's size and the distance, as a real camera's do.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from toolsub.features.clouds import principal_axes

#: Surface samples per pixel the object's whole surface would cover facing the camera: a face
#: seen head-on then misses a pixel once in thousands (a sample of a hidden face would show
#: through there).
SAMPLES_PER_PIXEL = 12
#: At most this many surface samples a view (a 30 cm tray seen at 1 m).
MAX_SAMPLES = 400_000
#: Neighbours of the local plane that measures a scan's noise.
PATCH = 10


@dataclass(frozen=True)
class Rig:
    """A camera above a table: ``up`` (unit, camera frame, toward the camera), ``centre``
    (where an object's middle stands, camera frame, metres), ``pixel`` (radians between
    neighbouring pixels), ``noise`` (metres, one standard deviation along a ray), and how
    ``up`` was found (``"scans"`` or ``"declared"``)."""

    up: tuple[float, float, float]
    centre: tuple[float, float, float]
    pixel: float
    noise: float
    up_source: str = "scans"

    def to_dict(self) -> dict:
        return asdict(self)


def local_noise(points: np.ndarray, rng: np.random.Generator, sample: int = 400) -> float:
    """The median residual (metres) of a plane through each of ``sample`` points' neighbours."""
    from scipy.spatial import cKDTree

    tree = cKDTree(points)
    chosen = rng.choice(len(points), min(sample, len(points)), replace=False)
    _, patches = tree.query(points[chosen], k=min(PATCH, len(points)))
    patch = points[patches] - points[patches].mean(axis=1, keepdims=True)
    return float(np.median(np.linalg.svd(patch, compute_uv=False)[:, -1]
                           / np.sqrt(patches.shape[1])))


def rig_from_scans(clouds, up=None, seed: int = 0) -> Rig:
    """The rig of a data set's scans ``clouds`` (camera frame, metres), its labels unread;
    ``up`` given (a data set's declared table normal) is kept instead of the estimate."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(seed)
    clouds = [np.asarray(c, dtype=np.float64) for c in clouds]
    centres = np.array([c.mean(axis=0) for c in clouds])
    if up is None:
        smallest = np.array([principal_axes(c - c.mean(axis=0))[1][:, 2] for c in clouds])
        # Each axis turned toward the camera (at the origin): the side a camera sees.
        toward = np.sign(np.einsum("ij,ij->i", smallest, -centres))
        estimate = np.median(smallest * np.where(toward == 0, 1.0, toward)[:, None], axis=0)
        source = "scans"
    else:
        estimate, source = np.asarray(up, dtype=np.float64), "declared"
    estimate = estimate / np.linalg.norm(estimate)
    spacing = np.median([np.median(cKDTree(c).query(c, k=2)[0][:, 1]) for c in clouds])
    distance = float(np.median(np.linalg.norm(centres, axis=1)))
    statistic = float(np.median([local_noise(c, rng) for c in clouds]))
    centre, pixel = np.median(centres, axis=0), float(spacing / distance)
    return Rig(tuple(float(v) for v in estimate), tuple(float(v) for v in centre), pixel,
               noise_for(statistic, centre, pixel, seed), source)


def _turn(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation taking unit vector ``a`` to unit vector ``b``."""
    v, c = np.cross(a, b), float(np.dot(a, b))
    if c < -1 + 1e-12:  # opposite: half a turn about any axis across a
        axis = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1 + c)


def placed(mesh, rig: Rig, rng: np.random.Generator, poses=None):
    """``mesh`` resting on the table in a stable pose drawn by its probability, turned about
    up by a random angle, its middle at the rig's centre: the mesh in the camera frame.
    ``poses``: the mesh's :func:`~toolsub.studies.household.containment.resting_poses`, where
    they were found already."""
    from toolsub.studies.household.containment import resting_poses

    poses = resting_poses(mesh) if poses is None else poses
    probabilities = np.array([p for _, p in poses])
    posed = poses[rng.choice(len(poses), p=probabilities / probabilities.sum())][0]
    angle = rng.uniform(0, 2 * np.pi)
    yaw = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0],
                    [0, 0, 1]])
    world = posed.vertices @ yaw.T
    world -= [*((world[:, :2].max(axis=0) + world[:, :2].min(axis=0)) / 2), 0.0]
    to_camera = _turn(np.array([0, 0, 1.0]), np.asarray(rig.up))
    out = posed.copy()
    # The table's point under the object's middle, so that its middle lands on the centre.
    middle = to_camera @ [0, 0, float(world[:, 2].max()) / 2]
    out.vertices = world @ to_camera.T + (np.asarray(rig.centre) - middle)
    return out


def depth_buffer(points: np.ndarray, pixel: float) -> np.ndarray:
    """What a depth camera returns of ``points`` (camera frame, z forward): for each pixel
    one point, on the ray through the pixel's centre, at the range of the nearest point."""
    depth = np.linalg.norm(points, axis=1)
    cells = np.floor(np.column_stack([points[:, 0] / points[:, 2],
                                      points[:, 1] / points[:, 2]]) / pixel).astype(np.int64)
    order = np.lexsort((depth, cells[:, 1], cells[:, 0]))
    ordered = cells[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    nearest = order[first]
    rays = np.column_stack([(cells[nearest] + 0.5) * pixel, np.ones(len(nearest))])
    return rays / np.linalg.norm(rays, axis=1, keepdims=True) * depth[nearest, None]


def view(mesh, rig: Rig, seed: int = 0, poses=None) -> np.ndarray:
    """One seeded view of ``mesh`` through ``rig``: ``(n, 3)`` points, metres, camera frame
    (``poses``: as :func:`placed` takes them)."""
    import trimesh

    rng = np.random.default_rng(seed)
    scene = placed(mesh, rig, rng, poses)
    distance = float(np.linalg.norm(rig.centre))
    covered = scene.area / (distance * rig.pixel) ** 2   # pixels if all of it faced the camera
    count = int(min(MAX_SAMPLES, max(2_000, SAMPLES_PER_PIXEL * covered)))
    samples, _ = trimesh.sample.sample_surface(scene, count, seed=int(rng.integers(2 ** 31)))
    seen = depth_buffer(samples, rig.pixel)
    rays = seen / np.linalg.norm(seen, axis=1, keepdims=True)
    return seen + rays * rng.normal(0.0, rig.noise, size=(len(seen), 1))


def noise_for(statistic: float, centre, pixel: float, seed: int = 0) -> float:
    """The noise along a ray (metres, one SD) whose :func:`local_noise` on a flat patch seen
    through the rig is ``statistic``: the statistic is linear in the noise, so one simulated
    patch with unit noise gives the factor."""
    rng = np.random.default_rng(seed)
    distance = float(np.linalg.norm(centre))
    side = np.arange(-40, 41) * pixel
    u, v = np.meshgrid(side, side)
    rays = np.column_stack([u.ravel(), v.ravel(), np.ones(u.size)])
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    depth = distance / rays[:, 2]  # a plane facing the camera at the rig's distance
    patch = rays * (depth + rng.normal(0.0, 1.0e-3, size=len(rays)))[:, None]
    return statistic * 1.0e-3 / local_noise(patch, rng)
