"""Drawing helpers at the bottom of the package: pictures of clouds, their views and their
superquadric fits, the thumbnails of a ranking page, and where a notebook reads and writes.

>>> draw_tool_fit(points, fit_tool(points), "fit.png", title="hammer")     # a superquadric fit
>>> draw_views(points, simulate_views(points, ViewSettings()), "views.png")
>>> cloud_png(points)                                  # base64 PNG of a cloud (a thumbnail)
>>> results, figures = notebook_paths()                # in a notebook: where to read and save

Each drawing function returns a matplotlib ``Figure`` built without pyplot (no global state,
any backend: it saves to a file on any machine and shows inline in a notebook). The figures of
the paper live with the paper (:mod:`toolsub.experiments.figures`), each study's with the study.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from toolsub.results import figures_folder

#: The two parts of a superquadric tool fit: the larger part, the smaller one.
PART_COLOURS = ("tab:orange", "tab:blue")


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


def draw_tool_fit(points: np.ndarray, tool, path: str | os.PathLike | None = None, *,
                  title: str | None = None, ax=None, max_points: int = 3000, seed: int = 0):
    """Draw a cloud (grey dots) with its fitted superquadric parts (coloured wireframes).

    ``tool`` is a :class:`~toolsub.features.superquadrics.ToolFit` or a single
    :class:`~toolsub.features.superquadrics.Superquadric`. Saves a PNG when ``path`` is given;
    draws into ``ax`` (a 3-D axes) when given. Returns the figure. It fits nothing.
    """
    figure = ax.figure if ax is not None else new_figure((4.5, 4.5))
    ax = ax or figure.add_subplot(projection="3d")
    points = np.asarray(points, dtype=np.float64)
    if len(points) > max_points:
        points = points[np.random.default_rng(seed).choice(len(points), max_points,
                                                           replace=False)]
    ax.scatter(*points.T, s=0.5, c="0.6", alpha=0.2, depthshade=False)
    parts = getattr(tool, "parts", (tool,))
    for part, part_colour in zip(parts, PART_COLOURS):
        surface = part.surface(18)
        ax.plot_wireframe(surface[..., 0], surface[..., 1], surface[..., 2], color=part_colour,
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


def cloud_png(points: np.ndarray | None, size: float = 1.4) -> str | None:
    """A small PNG (base64) of a cloud seen from above and the side; None for no points."""
    if points is None or len(points) == 0:
        return None
    import base64
    import io

    rng = np.random.default_rng(0)
    if len(points) > 1500:
        points = points[rng.choice(len(points), 1500, replace=False)]
    figure = new_figure((size, size))
    ax = figure.add_subplot(projection="3d")
    ax.scatter(*np.asarray(points, dtype=float).T, s=0.6, c=points[:, 2], cmap="viridis",
               depthshade=False)
    ax.set_axis_off()
    figure.subplots_adjust(0, 0, 1, 1)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=80)
    return base64.b64encode(buffer.getvalue()).decode()


def notebook_paths() -> tuple[Path, Path]:
    """``(results, figures)`` for a notebook: ``$TOOLSUB_RESULTS`` (``make figures`` and ``make
    notebooks`` set it; run by hand from ``notebooks/``, ``../results``) and
    ``$TOOLSUB_FIGURES`` (default ``<results>/figures``), which is created."""
    results = Path(os.environ.get("TOOLSUB_RESULTS") or "../results")
    figures = Path(os.environ.get("TOOLSUB_FIGURES") or figures_folder(results))
    figures.mkdir(parents=True, exist_ok=True)
    return results, figures
