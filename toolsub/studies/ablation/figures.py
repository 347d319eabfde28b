"""The ablation study's figures, drawn from ``results/ablation/`` alone.

>>> ablation_effects(pd.read_csv("results/ablation/variants.csv"), released=0.79)
>>> best_of_n_curve(pd.read_csv("results/ablation/best_of_n.csv"), released=0.79)
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from toolsub.experiments import methods as registry
from toolsub.experiments.figures import colour, reference_method, released_method
from toolsub.plots import new_figure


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
