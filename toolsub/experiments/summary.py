"""Tables and statistics computed from an experiment's ``scores.csv`` alone.

>>> accuracy_summary(scores)        # per protocol, method, action: mean and SD over seeds
>>> accuracy_statistics(scores)     # RM-ANOVA, paired post-hoc, Tukey: methods compared
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from toolsub import stats
from toolsub.metrics import THRESHOLD, grade


def correctness(scores: pd.DataFrame, threshold: float = THRESHOLD) -> pd.DataFrame:
    """``scores`` with a 0/1 ``correct`` column: the prediction equals the label. The
    prediction is a row's ``decision`` where it has one (the multi-class classifier decides by
    its most probable material, as the paper scored it), else :func:`toolsub.metrics.grade`
    of its score."""
    out = scores.copy()
    predicted = pd.Series(grade(out["score"], threshold).astype(float), index=out.index)
    if "decision" in out.columns:
        predicted = out["decision"].where(out["decision"].notna(), predicted)
    out["correct"] = (predicted.astype(int) == out["label"]).astype(float)
    return out


def accuracy_summary(scores: pd.DataFrame) -> pd.DataFrame:
    """Accuracy per protocol x method x action (and ``mean`` over the actions): the mean and
    standard deviation over seeds, and the number of seeds."""
    graded = correctness(scores)
    per_seed = graded.groupby(["protocol", "method", "action", "seed"], as_index=False)[
        "correct"].mean()
    mean_rows = per_seed.groupby(["protocol", "method", "seed"], as_index=False)[
        "correct"].mean().assign(action="mean")
    both = pd.concat([per_seed, mean_rows], ignore_index=True)
    summary = both.groupby(["protocol", "method", "action"], as_index=False).agg(
        accuracy=("correct", "mean"), sd=("correct", "std"), seeds=("seed", "nunique"))
    summary["sd"] = summary["sd"].fillna(0.0)
    return summary.iloc[np.lexsort((summary["action"].map(action_order(summary["action"])),
                                    summary["method"], summary["protocol"]))
                        ].reset_index(drop=True)


def action_order(actions) -> dict[str, int]:
    """The position of each action in a table: the data set's order (its ``actions.csv``, else
    the paper's), ``mean`` after them, any other name after those, alphabetically."""
    from toolsub.datasets import action_table

    known = action_table().actions
    others = sorted(set(actions) - set(known) - {"mean"})
    return {a: i for i, a in enumerate([*known, "mean", *others])}


def accuracy_statistics(scores: pd.DataFrame, methods=None) -> dict[str, pd.DataFrame]:
    """Per protocol, the methods compared on the same items (action x item as subjects; a
    retrained method's correctness is averaged over its seeds): RM-ANOVA, paired t-tests with
    Holm's correction, and Tukey's HSD as the paper ran it."""
    graded = correctness(scores)
    if methods is not None:
        graded = graded[graded["method"].isin(methods)]
    graded["subject"] = graded["action"] + ":" + graded["item"].astype(str)
    cells = graded.groupby(["protocol", "subject", "method"], as_index=False)["correct"].mean()
    out = {"anova": [], "posthoc": [], "tukey": []}
    for protocol, part in cells.groupby("protocol"):
        if part["method"].nunique() < 2:
            continue
        out["anova"].append(stats.rm_anova(part, "correct", "subject", "method")
                            .assign(protocol=protocol))
        out["posthoc"].append(stats.paired_posthoc(part, "correct", "subject", "method")
                              .assign(protocol=protocol))
        out["tukey"].append(stats.tukey_hsd(part, "correct", "method").assign(protocol=protocol))
    return {k: pd.concat(v, ignore_index=True) if v else pd.DataFrame() for k, v in out.items()}


def timing_summary(frame: pd.DataFrame, feature_seconds: dict[str, float]) -> pd.DataFrame:
    """Seconds per object of each method: its features (measured in the run) plus scoring."""
    rows = []
    for method, part in frame.groupby("method"):
        feature = feature_seconds.get(method, np.nan)
        score = float(part["score_seconds_per_object"].mean())
        rows.append({"method": method, "feature_s_per_object": feature,
                     "score_s_per_object": score, "total_s_per_object": feature + score,
                     "fit_s_mean": float(part.groupby(["protocol", "action", "seed"])[
                         "fit_seconds"].first().mean())})
    return pd.DataFrame(rows)


def write_statistics(tables: dict[str, pd.DataFrame], out, alpha: float = 0.01) -> None:
    """Write ``anova.csv``, ``posthoc.csv``, ``tukey.csv`` and ``significant.csv`` (the paired
    post-hoc differences with a Holm-corrected p below ``alpha``) into folder ``out``."""
    from toolsub.io.writers import write_frame

    for name, table in tables.items():
        write_frame(table, out / f"{name}.csv")
    posthoc = tables.get("posthoc", pd.DataFrame())
    write_frame(stats.significant(posthoc, alpha) if len(posthoc) else posthoc,
                out / "significant.csv")
