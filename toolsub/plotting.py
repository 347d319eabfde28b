"""Pictures a reader can check at a glance. Matplotlib is imported only here.

>>> from toolsub.plotting import draw_tool_fit
>>> draw_tool_fit(points, fit_tool(points), "fit.png", title="hammer")

The helpers draw what they are given (they fit nothing) and never change matplotlib's global
backend: without an ``ax`` they build a stand-alone ``Figure``, which saves to a file on any
machine and shows inline in a notebook.
"""

from __future__ import annotations

import os

import numpy as np

PART_COLOURS = ("tab:orange", "tab:blue")


def draw_tool_fit(points: np.ndarray, tool, path: str | os.PathLike | None = None, *,
                  title: str | None = None, ax=None, max_points: int = 3000, seed: int = 0):
    """Draw a cloud (grey dots) with its fitted superquadric parts (coloured wireframes).

    ``tool`` is a :class:`~toolsub.features.superquadrics.ToolFit` or a single
    :class:`~toolsub.features.superquadrics.Superquadric`. Saves a PNG when ``path`` is given;
    draws into ``ax`` (a 3-D axes) when given. Returns the figure.
    """
    figure = ax.figure if ax is not None else new_figure((4.5, 4.5))
    ax = ax or figure.add_subplot(projection="3d")
    points = np.asarray(points, dtype=np.float64)
    if len(points) > max_points:
        points = points[np.random.default_rng(seed).choice(len(points), max_points,
                                                           replace=False)]
    ax.scatter(*points.T, s=0.5, c="0.6", alpha=0.2, depthshade=False)
    parts = getattr(tool, "parts", (tool,))
    for part, colour in zip(parts, PART_COLOURS):
        surface = part.surface(18)
        ax.plot_wireframe(surface[..., 0], surface[..., 1], surface[..., 2], color=colour,
                          linewidth=0.8, alpha=0.9)
    _equal_axes(ax, points)
    ax.set_axis_off()
    label = title or ""
    residual = getattr(tool, "residual", None)
    if residual is not None:
        label = f"{label}\nresidual {residual:.3f}".strip()
    ax.set_title(label, fontsize=9)
    if path is not None:
        figure.savefig(path, dpi=120, bbox_inches="tight")
    return figure


def new_figure(size: tuple[float, float]):
    """A matplotlib Figure not registered with pyplot (no global state, any backend)."""
    from matplotlib.figure import Figure
    import mpl_toolkits.mplot3d  # noqa: F401  (registers the "3d" projection)

    return Figure(figsize=size)


def _equal_axes(ax, points: np.ndarray) -> None:
    centre = (points.max(axis=0) + points.min(axis=0)) / 2
    radius = (points.max(axis=0) - points.min(axis=0)).max() / 2
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - radius, c + radius)


def superquadric_gallery(examples: dict[str, list], path: str | os.PathLike | None = None):
    """A grid of two-part SQ fits: one row per action, one column per tool.

    ``examples`` maps an action to a list of ``(name, points, fit)`` where ``fit`` is the
    :class:`~toolsub.features.superquadrics.ToolFit` of ``points`` (fit them first with
    :func:`~toolsub.features.superquadrics.fit_tool`). Returns the figure (and saves a PNG at
    ``path``).
    """
    rows = len(examples)
    columns = max(len(v) for v in examples.values())
    figure = new_figure((2.6 * columns, 2.6 * rows))
    for r, (action, tools) in enumerate(examples.items()):
        for c, (name, points, fit) in enumerate(tools):
            ax = figure.add_subplot(rows, columns, r * columns + c + 1, projection="3d")
            draw_tool_fit(points, fit, ax=ax, title=f"{action}: {name}")
    figure.tight_layout()
    if path is not None:
        figure.savefig(path, dpi=110, bbox_inches="tight")
    return figure
