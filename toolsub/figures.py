"""The figures: the paper's figures and Table I drawn from the experiments' results files
alone, pictures of clouds and fits, and the notebooks that draw them, executed headless.

>>> scores = pd.read_csv("results/exp1/scores.csv")
>>> accuracy_by_action(scores, protocol="clean", title="Experiment 1")     # Fig. 5 / Fig. 7
>>> hardest_and_easiest(scores, protocol="clean")                          # Fig. 6
>>> material_shares(pd.read_csv("results/exp2/shares.csv"), "published")   # Fig. 8
>>> rankings(exp3_scores, sets, thumbnails, materials)                     # Fig. 10
>>> draw_tool_fit(points, fit_tool(points), "fit.png", title="hammer")     # a superquadric fit
>>> run_notebooks(Path("results"), Path("results/figures"))                # `make figures`

Each drawing function returns a matplotlib ``Figure`` built without pyplot (no global state,
any backend: it saves to a file on any machine and shows inline in a notebook). Methods and
score sources are named, labelled and coloured by the registry
(:mod:`toolsub.experiments.methods`) only; a notebook chooses what to show by the registry's
attributes (:func:`methods_where`).

The notebooks live in the folder :func:`notebook_folder` names: ``$TOOLSUB_NOTEBOOKS``, else
``notebooks/`` under the current folder (the checkout's root, where ``make`` runs). Each one
reads ``$TOOLSUB_RESULTS`` and saves its PNGs in ``$TOOLSUB_FIGURES`` (:func:`notebook_paths`).
"""

from __future__ import annotations

import os
import tempfile
import textwrap
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from toolsub.errors import ToolsubError
from toolsub.experiments import methods as registry

# --- pictures of clouds and fits ------------------------------------------------------------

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


# --- which methods a figure shows: the registry's attributes ----------------------------------

def methods_where(experiment: str | None = None, **attributes) -> tuple[str, ...]:
    """The names of the registry's methods (of ``experiment``, when given) whose attributes
    match, in registry order: ``methods_where("exp2", paper=True)``,
    ``methods_where("exp1", study="real-objects")`` (a tuple, list or set allows any of its
    values)."""
    def matches(method, key, wanted):
        value = getattr(method, key)
        return value in wanted if isinstance(wanted, (tuple, list, set, frozenset)) \
            else value == wanted

    return tuple(m.name for m in registry.all_methods()
                 if (experiment is None or experiment in m.experiments)
                 and all(matches(m, k, v) for k, v in attributes.items()))


def esf_methods(experiment: str = "exp1") -> tuple[str, ...]:
    """The shape methods (the paper's and the studies') whose features are ESF rows (the
    authors' or toolsub's), not superquadric parameters or descriptor blocks."""
    return tuple(m.name for m in registry.all_methods()
                 if experiment in m.experiments and m.features is not None
                 and "esf" in m.features.name)


def paper_methods(experiment: str | None = None) -> tuple[str, ...]:
    """The registry's methods of the paper's own figures (the others are toolsub's)."""
    return methods_where(experiment, paper=True)


def reference_method(experiment: str = "exp1") -> str:
    """The method others are read against: the registry's first trained (seeded) method of
    the paper (the retrained Dual NN)."""
    return methods_where(experiment, paper=True, seeded=True)[0]


def released_method(experiment: str = "exp1") -> str:
    """The paper's released networks, scored as they are."""
    return next(m.name for m in registry.for_experiment(experiment) if m.paper and m.released)


def colour(name: str) -> str:
    """A method's colour, or for an experiment-3 source the colour of its shape method."""
    if name in {s.name for s in registry.sources(every=True)}:
        return registry.colour(registry.source(name).shape)
    return registry.colour(name)


#: An experiment-3 source's label (the registry's).
source_label = registry.source_label


def exp3_rows(summary=None) -> list[tuple[str, str]]:
    """``(shape features, source)`` of experiment 3 as the report lists them (each source, the
    paper's and the studies', on the features its shape scorer was trained on, the paper's
    pipeline on toolsub's ESF too), those present in ``summary`` when given."""
    from toolsub.experiments.report import exp3_rows as rows

    present = None if summary is None else set(zip(summary["features"], summary["method"]))
    return [r for r in rows(registry.sources(every=True))
            if present is None or r in present]


def source_features(name: str) -> str:
    """The shape features of experiment 3 a source's shape scorer was trained on."""
    from toolsub.experiments.exp3 import source_features as features

    return features(registry.source(name))


# --- the paper's figures --------------------------------------------------------------------

def per_seed_accuracy(scores: pd.DataFrame, protocol: str | None = None) -> pd.DataFrame:
    """Accuracy of each method x action x seed, graded as the summaries grade it (score at
    0.5, or a row's own decision: the multi-class classifier's most probable material)."""
    from toolsub.experiments.summary import correctness

    frame = scores if protocol is None else scores[scores["protocol"] == protocol]
    return correctness(frame).groupby(["method", "action", "seed"],
                                      as_index=False)["correct"].mean()


def accuracy_by_action(scores: pd.DataFrame, protocol: str | None = None, title: str = "",
                       methods=None):
    """Box plots of accuracy per action, one box per method of ``methods`` (spread over
    seeds), with the mean over actions at the right."""
    acc = per_seed_accuracy(scores, protocol)
    mean = acc.groupby(["method", "seed"], as_index=False)["correct"].mean().assign(
        action="mean")
    acc = pd.concat([acc, mean], ignore_index=True)
    actions = [a for a in sorted(acc["action"].unique()) if a != "mean"] + ["mean"]
    methods = [m for m in (methods or paper_methods()) if m in set(acc["method"])]
    figure = new_figure((1.3 * len(actions) + 2, 3.8))
    ax = figure.add_subplot()
    width = 0.8 / len(methods)
    for j, method in enumerate(methods):
        data = [acc[(acc["method"] == method) & (acc["action"] == a)]["correct"].to_numpy()
                for a in actions]
        positions = np.arange(len(actions)) + (j - (len(methods) - 1) / 2) * width
        parts = ax.boxplot(data, positions=positions, widths=width * 0.85, patch_artist=True,
                           showfliers=False, medianprops={"color": "black"})
        for box in parts["boxes"]:
            box.set_facecolor(registry.colour(method))
            box.set_alpha(0.45)
        for x, values in zip(positions, data):  # the seeds themselves (one for fixed methods)
            ax.scatter(np.full(len(values), x), values, s=12, color=registry.colour(method),
                       edgecolor="black", linewidth=0.4, zorder=3)
        ax.plot([], [], "s", color=registry.colour(method), label=registry.label(method))
    ax.set_xticks(np.arange(len(actions)), actions)
    ax.set_ylim(0, 1.02)
    ax.set_ylabel("accuracy")
    ax.axvline(len(actions) - 1.5, color="0.7", lw=0.8)
    # Below the axes, in as many columns as the labels' length allows: never over the boxes.
    width = figure.get_figwidth() * 17  # characters of 8-point text across the figure
    longest = max(len(registry.label(m)) for m in methods)
    ax.legend(fontsize=8, ncol=max(1, min(len(methods), int(width // (longest + 6)))),
              loc="upper center", bbox_to_anchor=(0.5, -0.09), frameon=False)
    ax.set_title(title or (f"protocol: {protocol}" if protocol else ""), fontsize=10)
    figure.tight_layout()
    return figure


def hardest_and_easiest(scores: pd.DataFrame, protocol: str | None = None,
                        reference: str | None = None):
    """Every method on the action where ``reference`` does worst and the one where it does
    best (the paper: rake and hit)."""
    acc = per_seed_accuracy(scores, protocol)
    means = acc.groupby(["method", "action"])["correct"].agg(["mean", "std"]).reset_index()
    methods = [m for m in paper_methods() if m in set(means["method"])]
    # The retrained Dual NN, else (a run that trained it on one protocol only) the first of
    # the paper's methods scored here.
    reference = reference or next((m for m in (reference_method(), *methods)
                                   if m in set(means["method"])), None)
    if reference is None:
        raise ToolsubError(f"no method of the paper in the scores"
                           f"{f' of protocol {protocol}' if protocol else ''}")
    ref = means[means["method"] == reference].set_index("action")["mean"]
    chosen = [ref.idxmin(), ref.idxmax()]
    figure = new_figure((7.5, 3.6))
    for i, action in enumerate(chosen):
        ax = figure.add_subplot(1, 2, i + 1)
        part = means[means["action"] == action].set_index("method").reindex(methods)
        ax.bar(range(len(methods)), part["mean"], yerr=part["std"].fillna(0),
               color=[registry.colour(m) for m in methods], alpha=0.8, capsize=3)
        ax.set_xticks(range(len(methods)),
                      [textwrap.fill(registry.label(m), 16) for m in methods], fontsize=7)
        ax.set_ylim(0, 1.02)
        ax.set_title(f"{'hardest' if i == 0 else 'easiest'}: {action}", fontsize=10)
    figure.axes[0].set_ylabel("accuracy")
    figure.text(0.99, 0.01, f"hardest and easiest for {registry.label(reference)}",
                ha="right", va="bottom", fontsize=7, color="0.4")
    figure.tight_layout(rect=(0, 0.03, 1, 1))
    return figure


def material_shares(shares: pd.DataFrame, method: str, table=None):
    """Per action, the share of each material's readings predicted suitable, as a heat map;
    a tick marks the materials the action table calls suitable."""
    from toolsub.actions import default_table

    table = table or default_table()
    part = shares[shares["method"] == method]
    grid = part.pivot_table(index="action", columns="material", values="share")
    grid = grid.reindex(index=[a for a in table.actions if a in grid.index],
                        columns=[m for m in table.materials if m in grid.columns])
    figure = new_figure((1.1 * grid.shape[1] + 2, 0.5 * grid.shape[0] + 1.6))
    ax = figure.add_subplot()
    image = ax.imshow(grid.to_numpy(float), cmap="Blues", vmin=0, vmax=1, aspect="auto")
    for i, action in enumerate(grid.index):
        for j, mat in enumerate(grid.columns):
            value = grid.iloc[i, j]
            tick = " \u2713" if table.suitable(action, mat) else ""
            ax.text(j, i, f"{value:.2f}{tick}", ha="center", va="center", fontsize=8,
                    color="white" if value > 0.6 else "black")
    ax.set_xticks(range(grid.shape[1]), grid.columns)
    ax.set_yticks(range(grid.shape[0]), grid.index)
    ax.set_title(f"share predicted suitable: {registry.label(method)}", fontsize=10)
    figure.colorbar(image, ax=ax, fraction=0.04)
    figure.tight_layout()
    return figure


def table_one(summary: pd.DataFrame, features: str | None = None) -> pd.DataFrame:
    """Table I: per source and condition, rank / Hit@1 / Hit@5 of draw 0, the mean and SD over
    the extra draws, and the paper's numbers (the paper's four conditions), for the sources
    scored on shape ``features`` (by default the paper pipeline's, the authors' ESF)."""
    from toolsub.experiments.exp3 import paper_pipeline
    from toolsub.experiments.exp3_sets import PAPER_CONDITIONS

    features = paper_pipeline()[0] if features is None else features

    part = summary[(summary["features"] == features) &
                   summary["condition"].isin(PAPER_CONDITIONS)]
    out = pd.DataFrame({
        "source": [source_label(m) for m in part["method"]], "condition": part["condition"],
        "avg rank": part["rank"].round(2), "Hit@1": part["hit@1"].round(3),
        "Hit@5": part["hit@5"].round(3),
        "Hit@1 over draws": [f"{m:.3f} ± {s:.3f}" for m, s in
                             zip(part["hit@1_draws_mean"], part["hit@1_draws_sd"])],
        "Hit@5 over draws": [f"{m:.3f} ± {s:.3f}" for m, s in
                             zip(part["hit@5_draws_mean"], part["hit@5_draws_sd"])],
        "paper Hit@1": part["paper_hit@1"], "paper Hit@5": part["paper_hit@5"]})
    return out.reset_index(drop=True)


def rankings(scores: pd.DataFrame, sets: pd.DataFrame, thumbnails, materials: dict,
             actions=None, method: str | None = None, features: str = "authors-esf",
             top: int = 3):
    """The top ``top`` objects (combined score) of the first set of each action of draw 0,
    as point-cloud thumbnails with their material; a tick marks the correct substitute."""
    method = method or registry.paper_source().name
    part = scores[(scores["method"] == method) & (scores["features"] == features)]
    part = part[part["seed"] == part["seed"].min()]
    first = sets[(sets["draw"] == 0) & (sets["set"] == 0)]
    actions = list(actions or first["action"].drop_duplicates())
    figure = new_figure((2.3 * top, 2.3 * len(actions)))
    for r, action in enumerate(actions):
        members = first[first["action"] == action]
        correct = members.loc[members["correct"] == 1, "object"].iloc[0]
        ranked = part[(part["action"] == action) & part["item"].isin(members["object"])]
        ranked = ranked.sort_values("score", ascending=False).head(top)
        for c, (_, row) in enumerate(ranked.iterrows()):
            ax = figure.add_subplot(len(actions), top, r * top + c + 1, projection="3d")
            points = np.asarray(thumbnails[row["item"]])
            ax.scatter(*points.T, s=1.5, c=points[:, 2], cmap="viridis", depthshade=False)
            ax.set_axis_off()
            mark = "\u2713 " if row["item"] == correct else ""
            ax.set_title(f"{action} #{c + 1}: {mark}{row['item']}\n"
                         f"{materials.get(row['item'], '?')}, score {row['score']:.2f}",
                         fontsize=7, color="green" if mark else "black")
    figure.tight_layout()
    return figure


def ablation_effects(table: pd.DataFrame, released: float | None = None):
    """The ablation at a glance: each variant's mean accuracy over seeds (dot) with its SD
    over seeds (bar), the baseline (dashed) and the released networks (purple line).
    ``table`` is ``results/ablation/variants.csv``."""
    figure = new_figure((6.5, 0.36 * len(table) + 1.2))
    ax = figure.add_subplot()
    y = np.arange(len(table))[::-1]
    baseline = colour(reference_method())
    ax.errorbar(table["accuracy"], y, xerr=table["sd"].fillna(0), fmt="o", color=baseline,
                ecolor="0.5", capsize=3)
    labels = [f"{f}: {lv}  (n={n})" if f != "baseline" else f"baseline (n={n})"
              for f, lv, n in zip(table["factor"], table["level"], table["seeds"])]
    ax.set_yticks(y, labels, fontsize=8)
    base = table.loc[table["variant"] == "baseline", "accuracy"]
    if len(base):
        ax.axvline(float(base.iloc[0]), color=baseline, ls="--", lw=0.8)
    if released is not None:
        ax.axvline(released, color=colour(released_method()), lw=1.2,
                   label=f"{registry.label(released_method())} {released:.3f}")
        # Above the axes: inside, it would hide a row.
        ax.legend(fontsize=8, loc="lower left", bbox_to_anchor=(0, 1), frameon=False)
    ax.set_ylim(-0.6, len(table) - 0.4)
    ax.set_xlabel("experiment-1 accuracy, mean of the six actions (± SD over seeds)")
    figure.tight_layout()
    return figure


def best_of_n_curve(best: pd.DataFrame, released: float | None = None):
    """The expected accuracy when each action keeps the best of N seeds on the test set
    (``results/ablation/best_of_n.csv``, one line per variant), against the released
    networks."""
    figure = new_figure((4.5, 3.2))
    ax = figure.add_subplot()
    for (variant, part), line in zip(best.groupby("variant", sort=False),
                                     ("tab:blue", "tab:orange", "tab:green")):
        ax.plot(part["n"], part["accuracy"], "o-", color=line,
                label=f"{variant}, best of N")
    if released is not None:
        ax.axhline(released, color=colour(released_method()),
                   label=f"{registry.label(released_method())} {released:.3f}")
    ax.set_xlabel("seeds tried per action (N), best kept by test accuracy")
    ax.set_ylabel("expected mean accuracy")
    ax.set_xticks(sorted(best["n"].unique()))
    ax.legend(fontsize=8)
    figure.tight_layout()
    return figure


def hit_rates(summary: pd.DataFrame, rows=None, conditions=("combined", "shape")):
    """Experiment 3 side by side: Hit@1 and Hit@5 (draw 0, bars; the mean over the extra
    draws, black ticks) for each ``(features, source)`` of ``rows`` (default: every row of
    :func:`exp3_rows` in ``summary``), per condition. Bars are coloured by the source's shape
    method, solid on toolsub's stable ESF; a bar that would look like an earlier one is
    hatched. ``summary`` is ``results/exp3/summary.csv`` or the real-object study's."""
    rows = list(rows) if rows is not None else exp3_rows(summary)
    legend_height = 0.17 * len(rows) + 0.15  # inches: one line per row, below the axes
    figure = new_figure((3.6 * len(conditions) + 1, 3.3 + legend_height))
    width = 0.8 / len(rows)
    styles, seen = [], set()
    for features, method in rows:
        look = (colour(method), features == "toolsub-esf-stable")
        styles.append((look[0], 0.35 + 0.65 * look[1], "//" if look in seen else None))
        seen.add(look)
    for k, condition in enumerate(conditions):
        ax = figure.add_subplot(1, len(conditions), k + 1)
        for j, ((features, method), (fill, alpha, hatch)) in enumerate(zip(rows, styles)):
            part = summary[(summary["features"] == features) & (summary["method"] == method) &
                           (summary["condition"] == condition)]
            if not len(part):
                continue
            x = np.arange(2) + (j - (len(rows) - 1) / 2) * width
            values = [part["hit@1"].iloc[0], part["hit@5"].iloc[0]]
            means = [part["hit@1_draws_mean"].iloc[0], part["hit@5_draws_mean"].iloc[0]]
            ax.bar(x, values, width * 0.9, color=fill, alpha=alpha, hatch=hatch,
                   edgecolor="white" if hatch else None,
                   label=f"{source_label(method)} [{features}]" if k == 0 else None)
            ax.scatter(x, means, marker="_", s=120, color="black", zorder=3)
        ax.set_xticks([0, 1], ["Hit@1", "Hit@5"])
        ax.set_ylim(0, 1.02)
        ax.set_title(condition, fontsize=10)
    figure.axes[0].set_ylabel("hit rate")
    # The legend below the axes: the labels are long and the bars reach the top.
    handles, labels = figure.axes[0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="lower center", fontsize=7, ncol=1, frameon=False)
    figure.tight_layout(rect=(0, legend_height / figure.get_figheight(), 1, 1))
    return figure


# --- real objects: the scans, the selection, the decomposition --------------------------------

#: The statistics :func:`scan_statistics` draws, and their axis labels.
SCAN_PANELS = {"points": "points per cloud (log)", "middle_over_longest": "middle / longest extent",
               "shortest_over_longest": "shortest / longest extent",
               "spacing_over_diagonal": "point spacing / diagonal",
               "noise_over_diagonal": "noise / diagonal", "held_share": "share of the object held"}


def scan_statistics(frame: pd.DataFrame):
    """The real scans beside the complete training clouds and their simulated views: one
    panel per statistic, a box per group. ``frame`` is ``results/real_objects/scan_statistics.csv``."""
    from toolsub.studies.real_objects.scans import GROUPS

    groups = [g for g in GROUPS if g in set(frame["group"])]
    figure = new_figure((12, 6.2))
    for k, (column, label) in enumerate(SCAN_PANELS.items()):
        ax = figure.add_subplot(2, 3, k + 1)
        data = [frame.loc[frame["group"] == g, column].dropna().to_numpy() for g in groups]
        # Every group keeps its row in every panel (a real scan's held share is unknown).
        shown = [(i + 1, d) for i, d in enumerate(data) if len(d)]
        ax.boxplot([d for _, d in shown], positions=[i for i, _ in shown], vert=False,
                   showfliers=False)
        ax.set_ylim(0.5, len(groups) + 0.5)
        ax.set_yticks(range(1, len(groups) + 1), groups if k % 3 == 0 else [""] * len(groups),
                      fontsize=8)
        if column == "points":
            ax.set_xscale("log")
        ax.set_xlabel(label, fontsize=9)
    figure.suptitle("Real single-view scans beside the clouds the shape scorers train on",
                    fontsize=11)
    figure.tight_layout()
    return figure


def criterion_against_test(variants: pd.DataFrame, fusion: str = "shape"):
    """Each source's training-side criterion (simulated-set shape Hit@1) against its
    experiment-3 Hit@1 under ``fusion``: whether choosing on training-side data picks what the
    real objects reward. ``variants`` is ``results/real_objects/variants.csv``."""
    part = variants[variants["fusion"] == fusion].dropna(subset=["criterion_hit@1"])
    figure = new_figure((6.4, 4.8))
    ax = figure.add_subplot(1, 1, 1)
    for _, r in part.iterrows():
        ax.scatter(r["criterion_hit@1"], r["hit@1"], color=colour(r["shape"]), s=40,
                   edgecolor="black" if r["candidate"] else "none")
        ax.annotate(r["source"], (r["criterion_hit@1"], r["hit@1"]), fontsize=7,
                    xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("criterion: shape Hit@1 on simulated views from above (exp. 1 test objects)")
    ax.set_ylabel(f"experiment 3 Hit@1, fusion {fusion} (real objects)")
    ax.set_title("Training-side criterion against the real objects", fontsize=10)
    figure.tight_layout()
    return figure


def decomposition_bars(frame: pd.DataFrame, sources=None, metric: str = "hit@1"):
    """Per source, ``metric`` under each condition of the decomposition (combined as measured,
    with the oracle material, material alone and its oracle, shape alone, chance).
    ``frame`` is ``results/real_objects/decomposition.csv``."""
    from toolsub.studies.real_objects.decomposition import DECOMPOSITION

    sources = list(sources) if sources is not None else list(dict.fromkeys(frame["method"]))
    figure = new_figure((max(6.0, 1.1 * len(sources) + 2), 4.2))
    ax = figure.add_subplot(1, 1, 1)
    import matplotlib

    width = 0.8 / len(DECOMPOSITION)
    cmap = matplotlib.colormaps["tab10"]
    for j, condition in enumerate(DECOMPOSITION):
        values = [frame[(frame["method"] == s) & (frame["condition"] == condition)][metric]
                  .mean() for s in sources]
        ax.bar(np.arange(len(sources)) + (j - (len(DECOMPOSITION) - 1) / 2) * width, values,
               width * 0.9, label=condition, color=cmap(j))
    ax.set_xticks(range(len(sources)), sources, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel(metric)
    ax.set_ylim(0, 1)
    ax.legend(fontsize=7, ncol=3)
    ax.set_title("What decides the ranking of the real objects", fontsize=10)
    figure.tight_layout()
    return figure


# --- the notebooks, executed headless -------------------------------------------------------

#: The notebooks ``make figures`` and the tests execute, in order.
FIGURE_NOTEBOOKS = ("fig5_shape_accuracy", "fig6_hardest_easiest", "fig7_material_accuracy",
                    "fig8_material_shares", "table1_combined", "fig10_rankings",
                    "robust_shape", "real_objects", "ablation", "superquadrics")


class NotebookInputs(NamedTuple):
    """What a notebook reads: files under the results folder, paths under the data folder
    (:func:`toolsub.datasets.data_root`), and the target that writes them."""

    results: tuple[str, ...]
    target: str
    data: tuple[str, ...] = ()


#: What each notebook reads, and the target that writes it.
NOTEBOOK_INPUTS = {
    "fig5_shape_accuracy": NotebookInputs(("exp1/scores.csv",), "make exp1"),
    "fig6_hardest_easiest": NotebookInputs(("exp1/scores.csv",), "make exp1"),
    "fig7_material_accuracy": NotebookInputs(("exp2/scores.csv",), "make exp2"),
    "fig8_material_shares": NotebookInputs(("exp2/shares.csv",), "make exp2"),
    "table1_combined": NotebookInputs(("exp3/summary.csv",), "make exp3"),
    "fig10_rankings": NotebookInputs(("exp3/scores.csv", "exp3/thumbnails.npz"), "make exp3"),
    "robust_shape": NotebookInputs(("exp1/scores.csv", "real_objects/shape/scores.csv",
                                    "real_objects/summary.csv"), "make real-objects"),
    "real_objects": NotebookInputs(("real_objects/variants.csv",
                                    "real_objects/decomposition.csv",
                                    "real_objects/scan_statistics.csv"), "make real-objects"),
    "ablation": NotebookInputs(("ablation/variants.csv",), "make ablation"),
    "superquadrics": NotebookInputs((), "make data", data=("point_clouds",)),
}


def notebook_folder() -> Path:
    """Where the notebooks are: ``$TOOLSUB_NOTEBOOKS`` if set, else ``notebooks/`` under the
    current folder (the checkout's root, where ``make`` runs). A ToolsubError says what to set
    when it is missing."""
    configured = os.environ.get("TOOLSUB_NOTEBOOKS")
    folder = Path(configured) if configured else Path.cwd() / "notebooks"
    if not folder.is_dir():
        where = "$TOOLSUB_NOTEBOOKS" if configured else "the current folder"
        raise ToolsubError(f"no notebooks folder at {folder} (from {where}): run from the "
                           "checkout's root, or set TOOLSUB_NOTEBOOKS to the folder that "
                           "holds the .ipynb files")
    return folder


def notebook_paths() -> tuple[Path, Path]:
    """``(results, figures)`` for a notebook: ``$TOOLSUB_RESULTS`` (``make figures`` and ``make
    notebooks`` set it; run by hand from ``notebooks/``, ``../results``) and
    ``$TOOLSUB_FIGURES`` (default ``<results>/figures``), which is created."""
    results = Path(os.environ.get("TOOLSUB_RESULTS") or "../results")
    figures = Path(os.environ.get("TOOLSUB_FIGURES") or results / "figures")
    figures.mkdir(parents=True, exist_ok=True)
    return results, figures


def ready_notebooks(results: Path, names=FIGURE_NOTEBOOKS) -> tuple[list[str], dict[str, str]]:
    """``(runnable, missing)``: the notebooks whose inputs are in ``results`` (and the data
    folder), and for the others what to run first."""
    from toolsub.datasets import data_root

    runnable, missing = [], {}
    for name in names:
        inputs = NOTEBOOK_INPUTS.get(name, NotebookInputs((), ""))
        absent = [f for f in inputs.results if not (Path(results) / f).is_file()]
        absent += [str(data_root() / d) for d in inputs.data if not (data_root() / d).exists()]
        if absent:
            missing[name] = f"needs {', '.join(absent)}: run `{inputs.target}`"
        else:
            runnable.append(name)
    return runnable, missing


@contextmanager
def _environment(**values: str):
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def run_notebooks(results: Path, figures: Path, names=FIGURE_NOTEBOOKS, timeout: int = 300,
                  folder: Path | None = None) -> list[Path]:
    """Execute each named notebook of ``folder`` (default :func:`notebook_folder`) in that
    folder, on ``results``, saving its PNGs in ``figures``; returns the PNG files there. A
    failing cell raises a ToolsubError with the notebook's name."""
    import nbformat
    from jupyter_client import KernelManager
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    results, figures = Path(results).resolve(), Path(figures).resolve()
    folder = Path(folder).resolve() if folder is not None else notebook_folder().resolve()
    figures.mkdir(parents=True, exist_ok=True)
    before = set(figures.glob("*.png"))
    with _environment(TOOLSUB_RESULTS=str(results), TOOLSUB_FIGURES=str(figures),
                      MPLBACKEND="Agg"), tempfile.TemporaryDirectory() as sockets:
        for name in names:
            path = folder / f"{name}.ipynb"
            if not path.is_file():
                raise ToolsubError(f"{path}: no such notebook in {folder}")
            notebook = nbformat.read(path, as_version=4)
            # IPC transport: the kernel talks over local sockets in a private folder, not TCP.
            manager = KernelManager(kernel_name="python3", transport="ipc",
                                    ip=str(Path(sockets) / name))
            client = NotebookClient(notebook, timeout=timeout, km=manager,
                                    resources={"metadata": {"path": str(folder)}})
            try:
                client.execute()
            except CellExecutionError as exc:
                raise ToolsubError(f"{path}: a cell failed:\n{exc}") from None
            finally:
                if manager.has_kernel:
                    manager.shutdown_kernel(now=True)
            print(f"executed {path.name}", flush=True)
    return sorted(set(figures.glob("*.png")) | before)


def main(argv=None) -> None:
    """``python -m toolsub.experiments figures [--docs]`` (``make figures``): execute the
    notebooks (:func:`notebook_folder`) on ``results/`` and save their PNGs in
    ``results/figures/`` (with ``--docs``, copy the README's key figures to ``docs/figures/``
    under the current folder)."""
    import argparse
    import shutil

    from toolsub.experiments.report import key_figures
    from toolsub.experiments.settings import Settings

    parser = argparse.ArgumentParser(prog="python -m toolsub.experiments figures",
                                     description="execute the notebooks on results/")
    parser.add_argument("--docs", action="store_true",
                        help="copy the README's key figures to docs/figures")
    args = parser.parse_args(argv)
    settings = Settings.from_env()
    figures = settings.results / "figures"
    folder = notebook_folder()
    names, missing = ready_notebooks(settings.results)
    for name, why in missing.items():
        print(f"skipped {name}.ipynb: it {why}")
    written = run_notebooks(settings.results, figures, names, folder=folder)
    print(f"{len(written)} figures in {figures}")
    if args.docs:
        docs = Path("docs") / "figures"
        docs.mkdir(parents=True, exist_ok=True)
        for name in key_figures():
            if (figures / name).is_file():
                shutil.copyfile(figures / name, docs / name)
        print(f"key figures copied to {docs}")
