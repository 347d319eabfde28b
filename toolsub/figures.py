"""The paper's figures and Table I, drawn from the experiments' results files alone.

>>> scores = pd.read_csv("results/exp1/scores.csv")
>>> accuracy_by_action(scores, protocol="clean", title="Experiment 1")     # Fig. 5 / Fig. 7
>>> hardest_and_easiest(scores, protocol="clean")                          # Fig. 6
>>> material_shares(pd.read_csv("results/exp2/shares.csv"), "published")   # Fig. 8
>>> rankings(exp3_scores, sets, thumbnails)                                # Fig. 10

Each function returns a matplotlib ``Figure`` (no global pyplot state); the notebooks in
``notebooks/`` call them and ``make figures`` saves the PNGs under ``results/figures/``.
"""

from __future__ import annotations

import textwrap

import numpy as np
import pandas as pd

from toolsub.experiments import methods as registry
from toolsub.plotting import new_figure

def paper_methods(experiment: str | None = None) -> tuple[str, ...]:
    """The registry's methods of the paper's own figures (the others are toolsub's)."""
    return tuple(m.name for m in registry.all_methods()
                 if m.paper and (experiment is None or experiment in m.experiments))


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
    ax.legend(fontsize=8, ncol=min(4, len(methods)), loc="lower left")
    ax.set_title(title or (f"protocol: {protocol}" if protocol else ""), fontsize=10)
    figure.tight_layout()
    return figure


def hardest_and_easiest(scores: pd.DataFrame, protocol: str | None = None,
                        reference: str | None = None):
    """Every method on the action where ``reference`` does worst and the one where it does
    best (the paper: rake and hit)."""
    acc = per_seed_accuracy(scores, protocol)
    means = acc.groupby(["method", "action"])["correct"].agg(["mean", "std"]).reset_index()
    reference = reference or paper_methods()[0]  # the registry's first: the retrained Dual NN
    ref = means[means["method"] == reference].set_index("action")["mean"]
    chosen = [ref.idxmin(), ref.idxmax()]
    methods = [m for m in paper_methods() if m in set(means["method"])]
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
    figure.tight_layout()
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
            tick = " \u2713" if mat in table.suits[action] else ""
            ax.text(j, i, f"{value:.2f}{tick}", ha="center", va="center", fontsize=8,
                    color="white" if value > 0.6 else "black")
    ax.set_xticks(range(grid.shape[1]), grid.columns)
    ax.set_yticks(range(grid.shape[0]), grid.index)
    ax.set_title(f"share predicted suitable: {registry.label(method)}", fontsize=10)
    figure.colorbar(image, ax=ax, fraction=0.04)
    figure.tight_layout()
    return figure


def table_one(summary: pd.DataFrame, protocol: str = "authors-esf") -> pd.DataFrame:
    """Table I: per source and condition, rank / Hit@1 / Hit@5 of draw 0, the mean and SD over
    the extra draws, and the paper's numbers."""
    part = summary[summary["protocol"] == protocol]
    out = pd.DataFrame({
        "source": part["method"], "condition": part["condition"],
        "avg rank": part["rank"].round(2), "Hit@1": part["hit@1"].round(3),
        "Hit@5": part["hit@5"].round(3),
        "Hit@1 over draws": [f"{m:.3f} ± {s:.3f}" for m, s in
                             zip(part["hit@1_draws_mean"], part["hit@1_draws_sd"])],
        "Hit@5 over draws": [f"{m:.3f} ± {s:.3f}" for m, s in
                             zip(part["hit@5_draws_mean"], part["hit@5_draws_sd"])],
        "paper Hit@1": part["paper_hit@1"], "paper Hit@5": part["paper_hit@5"]})
    return out.reset_index(drop=True)


def rankings(scores: pd.DataFrame, sets: pd.DataFrame, thumbnails, materials: dict,
             actions=None, method: str | None = None, protocol: str = "authors-esf",
             top: int = 3):
    """The top ``top`` objects (combined score) of the first set of each action of draw 0,
    as point-cloud thumbnails with their material; a tick marks the correct substitute."""
    method = method or registry.paper_source().name
    part = scores[(scores["method"] == method) & (scores["protocol"] == protocol)]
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
    ``table`` is ``results/exp1_ablation/variants.csv``."""
    figure = new_figure((6.5, 0.36 * len(table) + 1.2))
    ax = figure.add_subplot()
    y = np.arange(len(table))[::-1]
    ax.errorbar(table["accuracy"], y, xerr=table["sd"].fillna(0), fmt="o", color="tab:blue",
                ecolor="0.5", capsize=3)
    labels = [f"{f}: {lv}  (n={n})" if f != "baseline" else f"baseline (n={n})"
              for f, lv, n in zip(table["factor"], table["level"], table["seeds"])]
    ax.set_yticks(y, labels, fontsize=8)
    base = table.loc[table["variant"] == "baseline", "accuracy"]
    if len(base):
        ax.axvline(float(base.iloc[0]), color="tab:blue", ls="--", lw=0.8)
    if released is not None:
        ax.axvline(released, color="tab:purple", lw=1.2, label=f"released {released:.3f}")
        ax.legend(fontsize=8, loc="lower left")
    ax.set_xlabel("experiment-1 accuracy, mean of the six actions (± SD over seeds)")
    figure.tight_layout()
    return figure


def best_of_n_curve(best: pd.DataFrame, released: float | None = None):
    """The expected accuracy when each action keeps the best of N seeds on the test set
    (``results/exp1_ablation/best_of_n.csv``, one line per variant), against the released
    networks."""
    figure = new_figure((4.5, 3.2))
    ax = figure.add_subplot()
    for (variant, part), colour in zip(best.groupby("variant", sort=False),
                                       ("tab:blue", "tab:orange", "tab:green")):
        ax.plot(part["n"], part["accuracy"], "o-", color=colour,
                label=f"{variant}, best of N")
    if released is not None:
        ax.axhline(released, color="tab:purple", label=f"released {released:.3f}")
    ax.set_xlabel("seeds tried per action (N), best kept by test accuracy")
    ax.set_ylabel("expected mean accuracy")
    ax.set_xticks(sorted(best["n"].unique()))
    ax.legend(fontsize=8)
    figure.tight_layout()
    return figure


def hit_rates(summary: pd.DataFrame, rows, conditions=("combined", "shape")):
    """Experiment 3 side by side: Hit@1 and Hit@5 (draw 0, bars; the mean over the extra
    draws, black ticks) for each ``(protocol, method)`` of ``rows``, per condition.
    ``summary`` is ``results/exp3/summary.csv``."""
    figure = new_figure((3.6 * len(conditions) + 1, 3.6))
    width = 0.8 / len(rows)
    for k, condition in enumerate(conditions):
        ax = figure.add_subplot(1, len(conditions), k + 1)
        for j, (protocol, method) in enumerate(rows):
            part = summary[(summary["protocol"] == protocol) & (summary["method"] == method) &
                           (summary["condition"] == condition)]
            if not len(part):
                continue
            x = np.arange(2) + (j - (len(rows) - 1) / 2) * width
            values = [part["hit@1"].iloc[0], part["hit@5"].iloc[0]]
            means = [part["hit@1_draws_mean"].iloc[0], part["hit@5_draws_mean"].iloc[0]]
            ax.bar(x, values, width * 0.9, color=registry.colour(method),
                   alpha=0.35 + 0.65 * (protocol == "toolsub-esf-stable"),
                   label=f"{registry.label(method)} [{protocol}]")
            ax.scatter(x, means, marker="_", s=120, color="black", zorder=3)
        ax.set_xticks([0, 1], ["Hit@1", "Hit@5"])
        ax.set_ylim(0, 1.02)
        ax.set_title(condition, fontsize=10)
    figure.axes[0].legend(fontsize=6.5, loc="upper left")
    figure.tight_layout()
    return figure


def main(argv=None) -> None:
    """``python -m toolsub.experiments figures [--docs]`` (``make figures``): execute the
    notebooks on ``results/`` and save their PNGs in ``results/figures/`` (with ``--docs``,
    copy the README's key figures to ``docs/figures/`` under the current folder)."""
    import argparse
    import shutil
    from pathlib import Path

    from toolsub.experiments.report import KEY_FIGURES
    from toolsub.experiments.settings import Settings
    from toolsub.notebooks import ready_notebooks, run_notebooks

    parser = argparse.ArgumentParser(prog="python -m toolsub.experiments figures",
                                     description="execute the notebooks on results/")
    parser.add_argument("--docs", action="store_true",
                        help="copy the README's key figures to docs/figures")
    args = parser.parse_args(argv)
    settings = Settings.from_env()
    figures = settings.results / "figures"
    names, missing = ready_notebooks(settings.results)
    for name, why in missing.items():
        print(f"skipped {name}.ipynb: it {why}")
    written = run_notebooks(settings.results, figures, names)
    print(f"{len(written)} figures in {figures}")
    if args.docs:
        docs = Path("docs") / "figures"
        docs.mkdir(parents=True, exist_ok=True)
        for name in KEY_FIGURES:
            if (figures / name).is_file():
                shutil.copyfile(figures / name, docs / name)
        print(f"key figures copied to {docs}")
