"""Seeded meshes of the declared families (:mod:`toolsub.studies.household.families`), in metres.

>>> from toolsub.studies.household.generate import generate, make_object
>>> objects = generate(1000, seed=0)              # every family in turn, a list of Generated
>>> cup = make_object("open_container", 7, seed=0)
>>> cup.mesh.bounds, cup.params                   # a trimesh.Trimesh; what was drawn

Object ``k`` of a family depends on ``(seed, family, k)`` alone: asking for more objects adds
objects and changes none. Each object is built in its own frame: resting on z = 0 as it was
built (its stable poses on a table come later), z up, a handle along +x. Parts are joined by
concatenation, not by a boolean union (they may overlap): the tests of function sample or
voxelise the surface, for which overlapping parts are the same object.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toolsub.studies.household.families import FAMILIES, Family

#: Segments around a revolved or round part: enough for points a few millimetres apart on the
#: largest declared radius (15 cm).
SECTIONS = 48


@dataclass
class Generated:
    """One generated object: its name (``<family>-<k>``), family, drawn parameters and mesh."""

    name: str
    family: str
    params: dict
    mesh: object  # trimesh.Trimesh


def draw(family: Family, rng: np.random.Generator) -> dict:
    """One draw of a family's parameters (lengths log-uniform, counts and choices uniform,
    each part present with its probability)."""
    params = {name: float(np.exp(rng.uniform(np.log(low), np.log(high))))
              for name, (low, high) in family.ranges.items()}
    params.update({name: int(rng.integers(low, high + 1))
                   for name, (low, high) in family.counts.items()})
    params.update({name: str(kinds[rng.integers(len(kinds))])
                   for name, kinds in family.choices.items()})
    params.update({f"with_{name}": bool(rng.random() < p) for name, p in family.parts.items()})
    return params


def make_object(family: str, k: int, seed: int = 0) -> Generated:
    """Object ``k`` of ``family`` under ``seed``."""
    import trimesh

    index = list(FAMILIES).index(family)
    params = draw(FAMILIES[family], np.random.default_rng([seed, index, k]))
    mesh = trimesh.util.concatenate(BUILDERS[family](params))
    return Generated(f"{family}-{k:05d}", family, params, mesh)


def generate(n: int, seed: int = 0, families=None) -> list[Generated]:
    """``n`` objects, the families (all unless named) taking turns."""
    names = list(families or FAMILIES)
    unknown = sorted(set(names) - set(FAMILIES))
    if unknown:
        raise ValueError(f"unknown families {unknown}; known: {sorted(FAMILIES)}")
    return [make_object(names[i % len(names)], i // len(names), seed) for i in range(n)]


# ----------------------------------------------------------------------------- parts

def _box(size, centre):
    import trimesh

    return trimesh.creation.box(extents=size, transform=_moved(centre))


def _rod(radius, start, end):
    """A cylinder of ``radius`` from ``start`` to ``end``."""
    import trimesh

    return trimesh.creation.cylinder(radius=radius, segment=np.array([start, end], float),
                                     sections=SECTIONS // 2)


def _moved(centre):
    matrix = np.eye(4)
    matrix[:3, 3] = centre
    return matrix


def _revolved(profile, z=0.0):
    """A solid of revolution about z from ``(radius, height)`` points (closed on the axis)."""
    import trimesh

    mesh = trimesh.creation.revolve(np.asarray(profile, float), sections=SECTIONS)
    mesh.apply_translation((0.0, 0.0, z))
    return mesh


def _handle(p, x0, z, direction=1.0):
    """A straight handle from ``x = x0`` outwards along ``direction`` * x, at height ``z``."""
    r = min(p["handle_radius"], 0.4 * p["handle_length"])
    return _rod(r, (x0, 0.0, z), (x0 + direction * p["handle_length"], 0.0, z))


# ----------------------------------------------------------------------------- builders

def open_container(p):
    """A cup, bowl, pot or box open at the top. The wall is at most a third of the radius
    and the base at most a third of the depth."""
    r, depth = p["radius"], p["depth"]
    wall, base = min(p["wall"], r / 3), min(p["base"], depth / 3)
    if p["plan"] == "round":
        parts = [_revolved([(0, 0), (r, 0), (r, depth), (r - wall, depth), (r - wall, base),
                            (0, base)])]
    else:
        side = 2 * r
        parts = [_box((side, side, base), (0, 0, base / 2))]
        for sign in (-1, 1):
            parts.append(_box((wall, side, depth), (sign * (r - wall / 2), 0, depth / 2)))
            parts.append(_box((side, wall, depth), (0, sign * (r - wall / 2), depth / 2)))
    if p["handle"] == "stick":
        parts.append(_handle(p, r - wall / 2, depth * 0.9))
    elif p["handle"] == "loop":
        reach = min(p["handle_length"], 2 * r, depth) / 2 + 0.01
        bar = min(p["handle_radius"], depth / 6, 0.008)
        low, high = depth * 0.2, depth * 0.85
        parts += [_rod(bar, (r - wall / 2, 0, low), (r + reach, 0, low)),
                  _rod(bar, (r - wall / 2, 0, high), (r + reach, 0, high)),
                  _rod(bar, (r + reach, 0, low), (r + reach, 0, high))]
    if p["with_spout"]:
        length, width = min(0.5 * r, 0.04), min(0.6 * r, 0.03)
        angle = np.radians(30)
        lip = _box((length, width, wall), (0, 0, 0))
        tilt = np.eye(4)
        tilt[:3, :3] = [[np.cos(angle), 0, -np.sin(angle)], [0, 1, 0],
                        [np.sin(angle), 0, np.cos(angle)]]
        lip.apply_transform(tilt)
        lip.apply_translation((-(r + length * np.cos(angle) / 2), 0,
                               depth + length * np.sin(angle) / 2))
        parts.append(lip)
    return parts


def flat_sheet(p):
    """A plate, lid, tray, card or turner. A rim is at most a quarter of the smaller side."""
    length, width, thick = p["length"], min(p["width"], p["length"]), p["thickness"]
    rim = min(p["rim"], width / 4)
    if p["plan"] == "round":
        r = width / 2
        profile = [(0, 0), (r, 0), (r, thick), (0, thick)]
        if p["with_rim"]:
            profile = [(0, 0), (r, 0), (r, rim), (r - thick, rim), (r - thick, thick),
                       (0, thick)]
        parts, edge = [_revolved(profile)], r
    else:
        parts, edge = [_box((length, width, thick), (0, 0, thick / 2))], length / 2
        if p["with_rim"]:
            for sign in (-1, 1):
                parts.append(_box((thick, width, rim), (sign * (length - thick) / 2, 0, rim / 2)))
                parts.append(_box((length, thick, rim), (0, sign * (width - thick) / 2, rim / 2)))
    if p["with_handle"]:
        parts.append(_handle(p, edge, max(thick, p["handle_radius"])))
    return parts


def blade(p):
    """A knife, scraper or cleaver: a wedge whose spine is thicker than its edge (the edge at
    most the spine) along a straight edge, optionally pointed (the spine falls to a tenth of
    the width at the end, the wedge's slope kept), on a handle at -x."""
    import trimesh

    length, width = p["length"], min(p["width"], p["length"] / 2)
    spine, edge = p["spine"], min(p["edge"], p["spine"])
    z = max(p["handle_radius"], width / 2)
    bottom = z - width / 2
    corners = []
    for x, scale in ((0.0, 1.0), (length, 0.1 if p["with_pointed"] else 1.0)):
        # The thickness at the spine shrinks with the width: every section is the same wedge
        # cut shorter, so the sides stay planes and the edge as thin all along.
        top, thick = bottom + width * scale, edge + (spine - edge) * scale
        corners += [(x, -thick / 2, top), (x, thick / 2, top),
                    (x, -edge / 2, bottom), (x, edge / 2, bottom)]
    parts = [trimesh.convex.convex_hull(np.array(corners))]
    if p["with_handle"]:
        parts.append(_handle(p, 0.0, z, direction=-1.0))
    return parts


def pointed_body(p):
    """A skewer, awl, pen or screwdriver: a shaft and a conical tip along +x (the tip at most
    a third of the length), optionally a thicker handle behind it."""
    import trimesh

    length, r = p["length"], p["radius"]
    tip = min(p["tip"], length / 3)
    z = max(r, p["handle_radius"] if p["with_handle"] else r)
    cone = trimesh.creation.cone(radius=r, height=tip, sections=SECTIONS // 2)
    turn = np.array([[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]], float)
    cone.apply_transform(turn)
    cone.apply_translation((length - tip, 0, z))
    parts = [_rod(r, (0, 0, z), (length - tip, 0, z)), cone]
    if p["with_handle"]:
        parts.append(_handle(p, 0.0, z, direction=-1.0))
    return parts


def tined_body(p):
    """A fork (tines along the handle, at its end) or a rake (tines across a head at the
    handle's end, pointing down)."""
    n, length, width, gap = p["tines"], p["tine_length"], p["tine_width"], p["gap"]
    span = n * width + (n - 1) * gap
    z = max(p["handle_radius"], length if p["arrangement"] == "across" else width)
    parts = [_handle(p, 0.0, z, direction=-1.0)]
    offsets = (np.arange(n) - (n - 1) / 2) * (width + gap)
    head = max(width, 0.005)
    if p["arrangement"] == "end":
        parts.append(_box((head, span, width), (head / 2, 0, z)))
        parts += [_box((length, width, width), (head + length / 2, y, z)) for y in offsets]
    else:
        parts.append(_box((head, span, head), (head / 2, 0, z)))
        parts += [_box((width, width, length), (head / 2, y, z - length / 2)) for y in offsets]
    return parts


def compact_closed(p):
    """A box, a cylinder, a bottle (body, shoulder and neck; the neck at most half the body's
    radius) or a tin (a cylinder at most as tall as it is wide)."""
    length, width, height = p["length"], p["width"], p["height"]
    kind = p["kind"]
    if kind == "box":
        return [_box((length, width, height), (0, 0, height / 2))]
    r = width / 2
    if kind == "tin":
        height = min(height, width)
    if kind in ("cylinder", "tin"):
        return [_revolved([(0, 0), (r, 0), (r, height), (0, height)])]
    neck = min(p["neck"], height / 2)
    body, shoulder = height - neck, min(r, (height - neck) / 3)
    neck_r = min(r / 2, 0.015)
    return [_revolved([(0, 0), (r, 0), (r, body - shoulder), (neck_r, body),
                       (neck_r, height), (0, height)])]


def head_on_handle(p):
    """A hammer, mallet or meat tenderiser: a handle along -x and a head across its end."""
    head_length, head_width = p["head_length"], min(p["head_width"], p["head_length"])
    z = max(head_width / 2, p["handle_radius"])
    parts = [_handle(p, 0.0, z, direction=-1.0)]
    if p["head"] == "box":
        parts.append(_box((head_width, head_length, head_width), (head_width / 2, 0, z)))
    else:
        parts.append(_rod(head_width / 2, (head_width / 2, -head_length / 2, z),
                          (head_width / 2, head_length / 2, z)))
    return parts


BUILDERS = {"open_container": open_container, "flat_sheet": flat_sheet, "blade": blade,
            "pointed_body": pointed_body, "tined_body": tined_body,
            "compact_closed": compact_closed, "head_on_handle": head_on_handle}
