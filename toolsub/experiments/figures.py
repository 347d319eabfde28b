"""The paper's figures and Table I, drawn from the experiments' results files alone.

>>> scores = pd.read_csv("results/exp1/scores.csv")
>>> accuracy_by_action(scores, protocol="clean", title="Experiment 1")     # Fig. 5 / Fig. 7
>>> hardest_and_easiest(scores, protocol="clean")                          # Fig. 6
>>> material_shares(pd.read_csv("results/exp2/shares.csv"), "published")   # Fig. 8
>>> rankings(exp3_scores, sets, thumbnails, materials)                     # Fig. 10
>>> hit_rates(pd.read_csv("results/exp3/summary.csv"))                     # Table I as bars

Each returns a matplotlib ``Figure`` built without pyplot (:func:`toolsub.plots.new_figure`).
Methods and score sources are named, labelled and coloured by the registry
(:mod:`toolsub.experiments.methods`) only; a notebook chooses what to show by the registry's
attributes (:func:`methods_where`), which hold a study's methods too once the study's figures
module (which registers them) is imported.
"""

from __future__ import annotations

import textwrap

import numpy as np
import pandas as pd

from toolsub import datasets
from toolsub.errors import ToolsubError
from toolsub.experiments import methods as registry
from toolsub.plots import new_figure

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
    from toolsub.experiments.exp3 import exp3_rows as rows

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
    table = table or datasets.action_table()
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
