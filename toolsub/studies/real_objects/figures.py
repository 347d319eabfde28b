"""The real-object study's figures, drawn from ``results/real_objects/`` alone: the scans, the
selection, the decomposition. Importing it registers the study's methods, so the paper's
figures (:mod:`toolsub.experiments.figures`) can draw them too.

>>> scan_statistics(pd.read_csv("results/real_objects/scan_statistics.csv"))
>>> criterion_against_test(pd.read_csv("results/real_objects/variants.csv"))
>>> decomposition_bars(pd.read_csv("results/real_objects/decomposition.csv"))
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from toolsub.experiments.figures import colour
from toolsub.plots import new_figure
from toolsub.studies.real_objects import methods  # noqa: F401  (registers the study's methods)
from toolsub.studies.real_objects.decomposition import DECOMPOSITION
from toolsub.studies.real_objects.scans import GROUPS

#: The statistics :func:`scan_statistics` draws, and their axis labels.
SCAN_PANELS = {"points": "points per cloud (log)", "middle_over_longest": "middle / longest extent",
               "shortest_over_longest": "shortest / longest extent",
               "spacing_over_diagonal": "point spacing / diagonal",
               "noise_over_diagonal": "noise / diagonal", "held_share": "share of the object held"}


def scan_statistics(frame: pd.DataFrame):
    """The real scans beside the complete training clouds and their simulated views: one
    panel per statistic, a box per group. ``frame`` is
    ``results/real_objects/scan_statistics.csv``."""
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


#: The criteria the figure sets against the real objects, with their axis labels.
CRITERIA = {"criterion_hit@1": "test tools' views from above (exp. 1 test objects)",
            "generated_criterion_hit@1": "views of held-out household objects made in code",
            "selection_hit@1": "selection criterion (the mean of the two)"}


def criterion_against_test(variants: pd.DataFrame, fusion: str = "shape"):
    """Each source's training-side criteria (simulated-set shape Hit@1: on the test tools'
    views, on the held-out generated objects' views, and their mean, which chooses; a panel
    each, where the run has them) against its experiment-3 Hit@1 under ``fusion``: whether
    choosing on training-side data picks what the real objects reward. ``variants`` is
    ``results/real_objects/variants.csv``."""
    part = variants[variants["fusion"] == fusion]
    shown = [c for c in CRITERIA if c in part and part[c].notna().any()]
    figure = new_figure((5.2 * len(shown), 4.8))
    for k, column in enumerate(shown):
        ax = figure.add_subplot(1, len(shown), k + 1)
        for _, r in part.dropna(subset=[column]).iterrows():
            ax.scatter(r[column], r["hit@1"], color=colour(r["shape"]), s=40,
                       edgecolor="black" if r["candidate"] else "none")
            ax.annotate(r["source"], (r[column], r["hit@1"]), fontsize=6,
                        xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel(f"criterion: shape Hit@1, {CRITERIA[column]}", fontsize=8)
        if k == 0:
            ax.set_ylabel(f"experiment 3 Hit@1, fusion {fusion} (real objects)")
    figure.suptitle("Training-side criteria against the real objects", fontsize=10)
    figure.tight_layout()
    return figure


def decomposition_bars(frame: pd.DataFrame, sources=None, metric: str = "hit@1"):
    """Per source, ``metric`` under each condition of the decomposition (combined as measured,
    with the oracle material, material alone and its oracle, shape alone, chance).
    ``frame`` is ``results/real_objects/decomposition.csv``."""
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
