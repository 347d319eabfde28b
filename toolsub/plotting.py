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


def draw_views(points: np.ndarray, views, path: str | os.PathLike | None = None, *,
               title: str | None = None, max_points: int = 2500, seed: int = 0):
    """A complete cloud (left) beside its simulated views, each drawn from its own camera.

    ``views`` are :class:`~toolsub.features.views.View` objects (make them with
    :func:`~toolsub.features.views.simulate_views`). In the first panel the cameras are red
    dots (in their directions, nearer than they stand); each view panel looks along its
    camera's ray, so it shows what that camera saw.
    Returns the figure (and saves a PNG at ``path``).
    """
    points = np.asarray(points, dtype=np.float64)
    rng = np.random.default_rng(seed)

    def thin(p):
        return p[rng.choice(len(p), max_points, replace=False)] if len(p) > max_points else p

    columns = 1 + len(views)
    figure = new_figure((2.4 * columns, 2.6))
    ax = figure.add_subplot(1, columns, 1, projection="3d")
    shown = thin(points)
    ax.scatter(*shown.T, s=0.4, c="0.45", depthshade=False)
    # The cameras stand 3 diagonals away; their directions are marked just outside the cloud.
    centre = (points.max(axis=0) + points.min(axis=0)) / 2
    reach = 0.6 * np.linalg.norm(points.max(axis=0) - points.min(axis=0))
    rays = np.array([v.camera - centre for v in views])
    marks = centre + reach * rays / np.linalg.norm(rays, axis=1, keepdims=True)
    ax.scatter(*marks.T, s=12, c="tab:red", depthshade=False)
    _equal_axes(ax, np.vstack([points, marks]))
    ax.set_axis_off()
    ax.set_title(f"{title or 'complete'}\n{len(points)} points", fontsize=8)
    for i, view in enumerate(views, start=2):
        ax = figure.add_subplot(1, columns, i, projection="3d")
        seen = thin(view.points)
        ax.scatter(*seen.T, s=0.4, c="tab:blue", depthshade=False)
        direction = view.camera - points.mean(axis=0)
        # Look from the camera: azimuth and elevation of its direction from the centre.
        ax.view_init(elev=float(np.degrees(np.arcsin(direction[2] / np.linalg.norm(
            direction)))), azim=float(np.degrees(np.arctan2(direction[1], direction[0]))))
        _equal_axes(ax, points)
        ax.set_axis_off()
        ax.set_title(f"view {i - 2}\n{len(view.points)} points", fontsize=8)
    figure.tight_layout()
    if path is not None:
        figure.savefig(path, dpi=110, bbox_inches="tight")
    return figure
