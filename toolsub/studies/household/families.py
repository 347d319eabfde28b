"""The families of generated household objects: what each action physically needs, as shapes
with broad ranges of size in metres, declared before any run on the real objects.

>>> from toolsub.studies.household.families import FAMILIES, families_markdown
>>> FAMILIES["open_container"].ranges["depth"]        # (0.01, 0.2): metres
>>> print(families_markdown())                       # the table in docs/experiments.md

The families come from the actions, not from the 30 real objects: something that holds
(scoop), something flat and thin that slides under (flip), an edge (cut), a tip at the end of a
long body (poke), tines or a straight edge across a handle's end (rake), and a compact rigid
mass (hit), with and without handles. A family's name says how an object was made, never what
it is good for: its labels come from simulated tests of the whole object (issue 38), so a
plate with a rim may hold water and a pan may be good to hit with.

Lengths are drawn log-uniformly between their bounds (sizes span decades: a 1 mm wall and a
1 cm one are equally likely), counts uniformly, choices with equal probability and each
optional part with its probability. Where two drawn lengths would make an impossible object
(a wall thicker than the radius), the generator clips the dependent one and says so in its
builder's docstring.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Family:
    """A family of generated objects: ``ranges`` of lengths in metres (log-uniform),
    ``counts`` of whole numbers (uniform, both ends included), ``choices`` among kinds and
    ``parts``: optional parts with their probabilities."""

    name: str
    made_for: str
    ranges: dict[str, tuple[float, float]]
    counts: dict[str, tuple[int, int]] = field(default_factory=dict)
    choices: dict[str, tuple[str, ...]] = field(default_factory=dict)
    parts: dict[str, float] = field(default_factory=dict)


HANDLE = {"handle_length": (0.05, 0.35), "handle_radius": (0.004, 0.02)}

FAMILIES = {family.name: family for family in (
    Family("open_container", "a cavity that opens upward: it holds what it scoops",
           {"radius": (0.015, 0.15), "depth": (0.01, 0.2), "wall": (0.001, 0.008),
            "base": (0.001, 0.01), **HANDLE},
           choices={"plan": ("round", "square"), "handle": ("none", "loop", "stick")},
           parts={"spout": 0.25}),
    Family("flat_sheet", "a flat, thin part that slides under something",
           {"length": (0.04, 0.35), "width": (0.03, 0.3), "thickness": (0.0005, 0.01),
            "rim": (0.002, 0.03), **HANDLE},
           choices={"plan": ("round", "rectangular")}, parts={"rim": 0.4, "handle": 0.5}),
    Family("blade", "a long edge thinner than its spine",
           {"length": (0.03, 0.3), "width": (0.008, 0.07), "spine": (0.001, 0.008),
            "edge": (0.0001, 0.002), **HANDLE},
           parts={"handle": 0.8, "pointed": 0.5}),
    Family("pointed_body", "a narrow tip at the end of a long body",
           {"length": (0.03, 0.35), "radius": (0.0008, 0.015), "tip": (0.003, 0.08), **HANDLE},
           parts={"handle": 0.5}),
    Family("tined_body", "tines at the end of a handle or across a head",
           {"tine_length": (0.01, 0.15), "tine_width": (0.0008, 0.008),
            "gap": (0.001, 0.03), **HANDLE},
           counts={"tines": (2, 14)}, choices={"arrangement": ("end", "across")}),
    Family("compact_closed", "a compact, closed, rigid body",
           {"length": (0.03, 0.3), "width": (0.02, 0.2), "height": (0.02, 0.3),
            "neck": (0.01, 0.1)},
           choices={"kind": ("box", "cylinder", "bottle", "tin")}),
    Family("head_on_handle", "a compact head at the end of a handle, its mass away from the grip",
           {"head_length": (0.02, 0.15), "head_width": (0.01, 0.06), **HANDLE},
           choices={"head": ("box", "cylinder")}),
)}


def families_markdown() -> str:
    """The families as a Markdown table (docs/experiments.md holds it; a test checks it)."""
    lines = ["| family | made for | lengths (m, log-uniform) | counts, choices, parts |",
             "| --- | --- | --- | --- |"]
    for family in FAMILIES.values():
        lengths = ", ".join(f"{name} {low:g}-{high:g}" for name, (low, high)
                            in family.ranges.items())
        other = [f"{name} {low}-{high}" for name, (low, high) in family.counts.items()]
        other += [f"{name}: {' / '.join(kinds)}" for name, kinds in family.choices.items()]
        other += [f"{name} (p {p:g})" for name, p in family.parts.items()]
        lines.append(f"| `{family.name}` | {family.made_for} | {lengths} | "
                     f"{'; '.join(other) or '-'} |")
    return "\n".join(lines)
