"""How much an object holds resting on a table: the scoop test's measurement, by geometry alone.

>>> from toolsub.studies.household.containment import held_volume, resting_poses
>>> held_volume(mesh)                  # m^3 of water the mesh holds as it stands (z up)
>>> [(p, held_volume(m)) for m, p in resting_poses(mesh)]   # in each stable pose

After Wu and Chirikjian's containability (RA-L 2021), without their particles: water poured
from above settles in every basin of the object's top surface as seen from above. The top
surface is a height map (the highest surface point over each cell of a grid on the table), and
the water level over each cell is the lowest level at which water there could run off: over the
grid's edge, or down a cell with no surface, where the table is no floor (liquid runs out under
an object's edge). That level is the priority flood of the height map (Barnes et al., 2014),
the one the ``containment`` cue of a cloud uses
(:func:`toolsub.features.cues.flood_fill_levels`), here on the mesh's own surface. The height
over a cell is the higher of two looks at the surface: each triangle's height at the cell's
centre (exact for faces, blind to a wall thinner than a cell) and seeded samples of the whole
surface (which find every wall, a few per cell). Held water is the level above the surface,
summed over the cells. A closed body and a flat plate hold nothing; a cup holds about its inner
volume (less a cell's width of wall); what a cavity holds that is roofed over (a bottle's
inside) is not counted, as a scoop could not fill it either.
"""

from __future__ import annotations

import numpy as np

#: Cells across the larger side of the object's footprint (its resolution: a 30 cm tray is
#: measured on cells of about 3 mm, a 5 cm cup on cells of half a millimetre).
GRID_CELLS = 96
#: Surface samples per cell's area of surface (at most MAX_SAMPLES): a thin wall's cells get a
#: few each, as deep as the wall is tall.
SAMPLES_PER_CELL = 2
MAX_SAMPLES = 200_000


def height_map(triangles: np.ndarray, points: np.ndarray, cells: int = GRID_CELLS):
    """``(heights, pitch)``: the highest surface over each cell of a grid on the x-y plane,
    from ``triangles`` (n, 3, 3) at the cells' centres and from surface ``points``, with one
    empty cell of margin around the footprint; NaN where there is no surface."""
    corners = triangles.reshape(-1, 3)
    low, high = corners[:, :2].min(axis=0), corners[:, :2].max(axis=0)
    pitch = float(max(high - low)) / cells or 1.0
    shape = tuple(np.floor((high - low) / pitch).astype(int) + 3)
    heights = np.full(shape, -np.inf)
    index = np.floor((points[:, :2] - low) / pitch).astype(int) + 1
    np.maximum.at(heights, (index[:, 0], index[:, 1]), points[:, 2])
    for triangle in triangles:
        _raise_to_triangle(heights, triangle, low, pitch)
    heights[np.isneginf(heights)] = np.nan
    return heights, pitch


def _raise_to_triangle(heights, triangle, low, pitch):
    """Raise ``heights`` to ``triangle``'s height at the centres of the cells it covers."""
    (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = triangle
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    if abs(area) < 1e-18:  # seen edge-on from above: the samples find it
        return
    first = np.floor((triangle[:, :2].min(axis=0) - low) / pitch).astype(int) + 1
    last = np.floor((triangle[:, :2].max(axis=0) - low) / pitch).astype(int) + 1
    i, j = np.meshgrid(np.arange(first[0], last[0] + 1), np.arange(first[1], last[1] + 1),
                       indexing="ij")
    x, y = low[0] + (i - 0.5) * pitch, low[1] + (j - 0.5) * pitch
    a = ((x1 - x) * (y2 - y) - (x2 - x) * (y1 - y)) / area
    b = ((x2 - x) * (y0 - y) - (x0 - x) * (y2 - y)) / area
    inside = (a >= 0) & (b >= 0) & (a + b <= 1)
    if inside.any():
        z = a * z0 + b * z1 + (1 - a - b) * z2
        np.maximum.at(heights, (i[inside], j[inside]), z[inside])


def surface_maps(mesh, cells: int = GRID_CELLS, seed: int = 0):
    """``(top, bottom, pitch)``: the highest and the lowest surface over each cell of one grid
    across the footprint of ``mesh`` as it stands (z up), NaN where there is none."""
    import trimesh

    pitch = float(max(mesh.extents[:2])) / cells
    count = int(min(MAX_SAMPLES, max(cells * cells, SAMPLES_PER_CELL * mesh.area / pitch ** 2)))
    points, _ = trimesh.sample.sample_surface(mesh, count, seed=seed)
    points = np.vstack([points, mesh.vertices])
    triangles = np.asarray(mesh.triangles)
    flipped = np.array([1.0, 1.0, -1.0])
    top, pitch = height_map(triangles, points, cells)
    bottom, _ = height_map(triangles * flipped, points * flipped, cells)
    return top, -bottom, pitch


def held_depths(mesh, cells: int = GRID_CELLS, seed: int = 0):
    """``(depths, pitch)``: how deep the water ``mesh`` holds stands over each cell (0 where
    none)."""
    top, _, pitch = surface_maps(mesh, cells, seed)
    return water_depths(top), pitch


def water_depths(top: np.ndarray) -> np.ndarray:
    """How deep water stands over each cell of a top surface's height map (0 where none)."""
    from toolsub.features.cues import flood_fill_levels

    footprint = ~np.isnan(top)
    depths = np.zeros(top.shape)
    depths[footprint] = (flood_fill_levels(np.nan_to_num(top), footprint) - top)[footprint]
    return np.clip(depths, 0.0, None)


def held_volume(mesh, cells: int = GRID_CELLS, seed: int = 0) -> float:
    """Cubic metres of water ``mesh`` holds as it stands (z up), measured on ``cells`` cells
    across its footprint from seeded surface samples."""
    depths, pitch = held_depths(mesh, cells, seed)
    return float(depths.sum() * pitch * pitch)


def surface_centre(mesh) -> np.ndarray:
    """The centre of the surface (area-weighted): the centre of mass of a thin-walled object,
    used where the parts' overlaps leave the solid's volume undefined."""
    return np.asarray(mesh.triangles_center.T @ mesh.area_faces / mesh.area)


def resting_poses(mesh, least: float = 0.0):
    """``[(posed mesh, probability)]``: the mesh resting on z = 0 in each of its stable poses
    (trimesh's, on the convex hull about the surface's centre) that has at least ``least``
    probability, the most probable first."""
    import trimesh

    transforms, probabilities = trimesh.poses.compute_stable_poses(
        mesh, center_mass=surface_centre(mesh), sigma=0.0, n_samples=1, threshold=0.0)
    posed = []
    for transform, probability in zip(transforms, probabilities, strict=True):
        if probability >= least:
            copy = mesh.copy()
            copy.apply_transform(transform)
            posed.append((copy, float(probability)))
    return posed
