"""The rows of the README's results table that a run of the paper's methods gives: shared by
the README's report (:mod:`toolsub.runs.report`) and the studies' reports, which show their own
methods' accuracies the same way. No driver imports it, so its layout never enters a cell's
code fingerprint.

>>> accuracy_rows(summary, "exp1", methods.for_experiment("exp1"))
>>> paper_value("exp1", "dual")              # 0.81: the paper's number for a method
"""

from __future__ import annotations

import pandas as pd

from toolsub.experiments import methods
from toolsub.markdown import percent
from toolsub.paper import paper_number


def paper_value(experiment: str, method: str, metric: str = "accuracy") -> float | None:
    """The paper's number for a registered method (None for a method or number it lacks)."""
    return paper_number(experiment, methods.get(method).paper_key(), metric) \
        if method in {m.name for m in methods.all_methods()} else None


def accuracy_rows(summary: pd.DataFrame, experiment: str, chosen, where: str = "") -> list[str]:
    """The headline table's rows of experiment 1 or 2: each method of ``chosen`` with its
    mean accuracy (experiment 1: the clean protocol, no test object in training) and the
    paper's number where it gives one; ``where`` names a study that ran them."""
    means = summary[summary["action"] == "mean"]
    lines = []
    for method in chosen:
        for _, r in means[means["method"] == method.name].iterrows():
            if experiment == "exp1" and r["protocol"] != "clean":
                continue
            seeds = f"{int(r['seeds'])} seed{'s' if r['seeds'] > 1 else ''}"
            paper = percent(paper_value(experiment, method.name))
            lines.append(f"| {experiment[-1]}{where} | {method.label} | accuracy "
                         f"({r['protocol']}, {seeds}) | {percent(r['accuracy'])} | {paper} |")
    return lines
