"""What a generated object is good for, by tests of its whole shape (never its family's name).

>>> from toolsub.studies.household.labels import label_object, RULES
>>> label_object(mesh)          # {"scoop": True, "flip": False, ...} and the measured values
>>> RULES["cut"]                # the thresholds, declared before any run on the real objects

Every test is geometry on the mesh in metres; none needs a physics engine (the flood of
:mod:`toolsub.studies.household.containment` is the scoop test's simulation). The object's
long axis and its cross axes are its surface's principal axes; sections across the long axis
are cut from the triangles exactly (:func:`cross_sections`).

- **scoop**: in some stable pose of probability at least ``pose_probability`` it holds at
  least ``volume`` of water, at least ``depth`` deep;
- **flip**: in some stable pose a part no thicker than ``thickness`` lies within ``thickness``
  of the table over at least ``area``, reaching the footprint's edge (it can slide under);
- **poke**: a body at least ``length`` long and ``elongation`` times longer than it is wide,
  no wider than ``width`` within ``window`` of one end;
- **rake**: a body at least ``length`` long whose end (the last ``end_share`` of its length)
  is at least ``width`` across and ``widening`` times wider than the middle of the body, or
  holds at least ``tines`` separate prongs across;
- **cut**: along at least ``length`` of the long axis, a side's section no thicker than
  ``edge`` at ``inset`` in from its outermost point;
- **hit**: compact (the box around it at most ``elongation`` times longer than wide) with a
  convex hull of at least ``hull`` cubic metres; or a head on a handle: one end (the last
  ``head_share`` of the length) whose largest section is at least ``head_ratio`` times the
  middle's in area, and the convex hull of that end at least ``head_hull``.
"""

from __future__ import annotations

import numpy as np

from toolsub.studies.household.containment import resting_poses, surface_maps, water_depths

RULES = {
    "scoop": {"pose_probability": 0.05, "volume": 5e-6, "depth": 0.005},
    "flip": {"pose_probability": 0.05, "thickness": 0.006, "area": 0.0015},
    "poke": {"length": 0.06, "elongation": 4.0, "width": 0.006, "window": 0.005},
    "rake": {"length": 0.12, "end_share": 0.15, "width": 0.04, "widening": 2.5, "tines": 3},
    "cut": {"length": 0.03, "edge": 0.001, "inset": 0.001},
    "hit": {"elongation": 4.0, "hull": 1e-4, "head_share": 0.2, "head_ratio": 3.0,
            "head_hull": 4e-5},
}
#: The actions the tests of function are for, in the tables' order.
ACTIONS = tuple(RULES)
#: Spacing of the sections across the long axis.
SECTION_STEP = 0.004


def principal_frame(mesh):
    """``(centre, axes, lengths)``: the surface's centre, its principal axes (rows: long axis
    first) and the mesh's extent along each."""
    centres, weights = mesh.triangles_center, mesh.area_faces
    centre = weights @ centres / weights.sum()
    spread = ((centres - centre) * weights[:, None]).T @ (centres - centre)
    _, vectors = np.linalg.eigh(spread)
    axes = vectors[:, ::-1].T
    along = (mesh.vertices - centre) @ axes.T
    return centre, axes, along.max(axis=0) - along.min(axis=0)


def cross_sections(mesh, centre, axes, step: float = SECTION_STEP):
    """``[(position, segments)]`` along the long axis every ``step``: the section's segments
    in the cross axes' coordinates, shape (n, 2, 2)."""
    import trimesh

    along = (mesh.vertices - centre) @ axes[0]
    out = []
    for position in np.arange(along.min() + step / 2, along.max(), step):
        lines = trimesh.intersections.mesh_plane(mesh, axes[0], centre + position * axes[0])
        if len(lines):
            out.append((float(position), (np.asarray(lines) - centre) @ axes[1:].T))
    return out


def _crossing(segments, u: float) -> np.ndarray:
    """The v coordinates where the section's segments cross the line at cross coordinate u."""
    (u1, v1), (u2, v2) = segments[:, 0].T, segments[:, 1].T
    hit = (np.minimum(u1, u2) <= u) & (np.maximum(u1, u2) >= u) & (u1 != u2)
    share = (u - u1[hit]) / (u2[hit] - u1[hit])
    return v1[hit] + share * (v2[hit] - v1[hit])


def _pieces(segments) -> int:
    """How many separate pieces a section holds along its wide direction (gaps between the
    pieces' spans along u)."""
    spans = np.sort(np.column_stack([segments[:, :, 0].min(axis=1),
                                     segments[:, :, 0].max(axis=1)]), axis=0)
    order = np.argsort(spans[:, 0])
    starts, ends = spans[order, 0], np.maximum.accumulate(spans[order, 1])
    return int(1 + np.sum(starts[1:] > ends[:-1] + 1e-6))


def _width(segments) -> float:
    return float(np.ptp(segments[:, :, 0])) if len(segments) else 0.0


def _section_area(segments) -> float:
    return float(np.ptp(segments[:, :, 0]) * np.ptp(segments[:, :, 1])) if len(segments) else 0.0


def pose_maps(poses, least: float) -> list[tuple[float, np.ndarray, np.ndarray, float]]:
    """``[(probability, top, bottom, pitch)]``: the surface maps of each pose of at least
    ``least`` probability (computed once for the scoop and the flip tests)."""
    return [(probability, *surface_maps(posed)) for posed, probability in poses
            if probability >= least]


def scoop(maps, rule=RULES["scoop"]) -> dict:
    """The most water held in a likely pose, and its depth (``maps``: :func:`pose_maps`)."""
    best = {"volume": 0.0, "depth": 0.0}
    for probability, top, _, pitch in maps:
        if probability < rule["pose_probability"]:
            continue
        depth = water_depths(top)
        volume = float(depth.sum() * pitch * pitch)
        if volume > best["volume"]:
            best = {"volume": volume, "depth": float(depth.max(initial=0.0))}
    best["suits"] = best["volume"] >= rule["volume"] and best["depth"] >= rule["depth"]
    return best


def flip(maps, rule=RULES["flip"]) -> dict:
    """The largest thin part lying on the table and reaching the footprint's edge."""
    from scipy import ndimage

    best = 0.0
    for probability, top, bottom, pitch in maps:
        if probability < rule["pose_probability"]:
            continue
        with np.errstate(invalid="ignore"):  # NaN where no surface: not thin
            thin = (top - bottom <= rule["thickness"]) & (bottom <= rule["thickness"])
        regions, _ = ndimage.label(thin)
        edge = ndimage.binary_dilation(np.isnan(top)) & ~np.isnan(top)
        reaching = np.setdiff1d(np.unique(regions[edge & (regions > 0)]), [0])
        best = max(best, float(np.isin(regions, reaching).sum() * pitch * pitch))
    return {"area": best, "suits": best >= rule["area"]}


def poke(sections, lengths, rule=RULES["poke"]) -> dict:
    """The narrowest end's width within the window."""
    length = float(lengths[0])
    ends = [s for s in sections if s[0] - sections[0][0] <= rule["window"]], \
        [s for s in sections if sections[-1][0] - s[0] <= rule["window"]]
    tip = min(max((_width(seg) for _, seg in end), default=np.inf) for end in ends)
    long = length >= rule["length"] and length >= rule["elongation"] * float(lengths[1])
    return {"tip": float(tip), "suits": bool(long and tip <= rule["width"])}


def _ends_and_middle(sections, share, positions=False):
    """``((first end, last end), middle)``: the sections within ``share`` of the length of
    either end and of the middle (their segments, or ``(position, segments)``)."""
    first, last = sections[0][0], sections[-1][0]
    span = last - first
    keep = (lambda p, seg: (p, seg)) if positions else (lambda p, seg: seg)
    ends = ([keep(p, seg) for p, seg in sections if p - first <= share * span],
            [keep(p, seg) for p, seg in sections if last - p <= share * span])
    middle = [keep(p, seg) for p, seg in sections if abs(p - (first + last) / 2) <= share * span]
    return ends, middle


def rake(sections, lengths, rule=RULES["rake"]) -> dict:
    """The wider end's width against the middle's, and its most prongs."""
    ends, middle = _ends_and_middle(sections, rule["end_share"])
    middle_width = float(np.median([_width(s) for s in middle])) if middle else np.inf
    width = max(max((_width(s) for s in end), default=0.0) for end in ends)
    prongs = max(max((_pieces(s) for s in end), default=0) for end in ends)
    long = float(lengths[0]) >= rule["length"]
    across = width >= rule["width"] and width >= rule["widening"] * middle_width
    tines = prongs >= rule["tines"] and width >= rule["width"]
    return {"end_width": width, "prongs": prongs, "suits": bool(long and (across or tines))}


def cut(sections, rule=RULES["cut"]) -> dict:
    """How much of the long axis has a side no thicker than the edge rule."""
    sharp = 0
    for _, segments in sections:
        u = segments[:, :, 0]
        for inner in (u.max() - rule["inset"], u.min() + rule["inset"]):
            v = _crossing(segments, inner)
            if len(v) >= 2 and np.ptp(v) <= rule["edge"]:
                sharp += 1
                break
    length = sharp * SECTION_STEP
    return {"edge_length": length, "suits": length >= rule["length"]}


def hit(mesh, sections, lengths, rule=RULES["hit"]) -> dict:
    """Compact and heavy, or a head on a handle."""
    hull = float(mesh.convex_hull.volume)
    compact = float(lengths[0]) <= rule["elongation"] * float(lengths[2]) and hull >= rule["hull"]
    ends, middle = _ends_and_middle(sections, rule["head_share"], positions=True)
    middle_area = float(np.median([_section_area(s) for _, s in middle])) if middle else np.inf
    head_hull = 0.0
    for end in ends:
        area = max((_section_area(s) for _, s in end), default=0.0)
        if area >= rule["head_ratio"] * middle_area:
            head_hull = max(head_hull, _hull_volume(end))
    return {"hull": hull, "head_hull": head_hull,
            "suits": bool(compact or head_hull >= rule["head_hull"])}


def _hull_volume(sections) -> float:
    """The volume of the convex hull of sections' points (position along the axis, u, v)."""
    from scipy.spatial import ConvexHull, QhullError

    points = np.vstack([np.column_stack([np.full(2 * len(s), p), s.reshape(-1, 2)])
                        for p, s in sections])
    try:
        return float(ConvexHull(points).volume)
    except (QhullError, ValueError):  # flat or too few points: no volume
        return 0.0


def label_object(mesh, poses=None) -> dict:
    """Every action's test on ``mesh``: ``{action: bool}`` plus ``measured`` (what each test
    measured). ``poses``: the mesh's resting poses, where they were found already."""
    centre, axes, lengths = principal_frame(mesh)
    sections = cross_sections(mesh, centre, axes)
    poses = resting_poses(mesh) if poses is None else poses
    maps = pose_maps(poses, min(RULES["scoop"]["pose_probability"],
                                RULES["flip"]["pose_probability"]))
    measured = {"scoop": scoop(maps), "flip": flip(maps), "poke": poke(sections, lengths),
                "rake": rake(sections, lengths), "cut": cut(sections),
                "hit": hit(mesh, sections, lengths)}
    return {**{action: m["suits"] for action, m in measured.items()}, "measured": measured}


def rules_markdown() -> str:
    """The declared thresholds as a Markdown table (docs/experiments.md holds it; a test checks
    it)."""
    lines = ["| action | thresholds (metres, square and cubic metres, shares) |", "| --- | --- |"]
    lines += [f"| {action} | " + ", ".join(f"{name} {value:g}" for name, value in rule.items())
              + " |" for action, rule in RULES.items()]
    return "\n".join(lines)
