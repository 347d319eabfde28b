"""The statistics of the experiments: repeated-measures ANOVA, Tukey's HSD as the paper used
it, and a paired post-hoc test that respects the repeated measures.

>>> rm_anova(frame, value="rank", subject="set", within="condition")
>>> tukey_hsd(frame, value="rank", group="condition")
>>> paired_posthoc(frame, value="rank", subject="set", within="condition")

Each function takes a tidy pandas DataFrame (one row per subject and condition; repeated rows
are averaged first) and returns a tidy DataFrame. Tukey's HSD treats the groups as
independent samples, which the paper's design is not (every set is measured under every
condition); :func:`paired_posthoc` compares conditions pairwise on the same subjects (paired
t-tests, or Wilcoxon signed-rank tests) with Holm's correction and an effect size.
"""

from __future__ import annotations

import functools
import itertools

import numpy as np
import pandas as pd


def _one_per_cell(frame: pd.DataFrame, value: str, subject: str, within: str) -> pd.DataFrame:
    return frame.groupby([subject, within], as_index=False, observed=True)[value].mean()


def rm_anova(frame: pd.DataFrame, value: str, subject: str, within: str) -> pd.DataFrame:
    """One-way repeated-measures ANOVA (statsmodels ``AnovaRM``): F, degrees of freedom, p.
    Subjects missing a condition are dropped (AnovaRM needs a balanced design)."""
    from statsmodels.stats.anova import AnovaRM

    data = _one_per_cell(frame, value, subject, within)
    levels = data[within].nunique()
    complete = data.groupby(subject)[within].transform("nunique") == levels
    data = data[complete]
    result = AnovaRM(data, depvar=value, subject=subject, within=[within]).fit()
    table = result.anova_table.reset_index().rename(columns={
        "index": "effect", "F Value": "F", "Num DF": "df_num", "Den DF": "df_den",
        "Pr > F": "p"})
    table["subjects"] = data[subject].nunique()
    return table


def _tukey_critical_q(k, df, alpha=0.05):
    """statsmodels' critical studentized range (``get_tukeyQcrit2``: the distribution's
    quantile, found by numerical inversion, about 0.17 s a call), remembered: it depends only on
    the number of groups, the degrees of freedom and alpha, which an experiment's many tables
    share. Array arguments are passed through unremembered."""
    if np.size(k) == 1 and np.size(df) == 1 and np.size(alpha) == 1:
        return _critical_q_of(int(k), float(df), float(alpha))
    from scipy.stats import studentized_range

    return studentized_range.ppf(1 - alpha, k, df)


@functools.lru_cache(maxsize=256)
def _critical_q_of(k: int, df: float, alpha: float) -> float:
    from scipy.stats import studentized_range

    return studentized_range.ppf(1 - alpha, k, df)


def tukey_hsd(frame: pd.DataFrame, value: str, group: str) -> pd.DataFrame:
    """Tukey's honestly significant difference between every pair of groups (statsmodels).
    Where the groups do not vary at all (every seed scoring 100 %, a small data set) the
    statistic is undefined: its rows are NaN, without statsmodels' division warning."""
    import warnings
    from unittest import mock

    from statsmodels.sandbox.stats import multicomp
    from statsmodels.stats.multicomp import pairwise_tukeyhsd

    with warnings.catch_warnings(), \
            mock.patch.object(multicomp, "get_tukeyQcrit2", _tukey_critical_q):
        warnings.filterwarnings("ignore", "invalid value encountered in divide", RuntimeWarning)
        result = pairwise_tukeyhsd(frame[value].to_numpy(float),
                                   frame[group].astype(str).to_numpy())
    table = pd.DataFrame(result.summary().data[1:], columns=result.summary().data[0])
    return table.rename(columns={"group1": "a", "group2": "b", "meandiff": "mean_b_minus_a",
                                 "p-adj": "p_adj"})


def holm(p_values) -> np.ndarray:
    """Holm's step-down adjustment of a family of p-values."""
    p = np.asarray(p_values, dtype=float)
    order = np.argsort(p)
    adjusted = np.empty_like(p)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(p) - rank) * p[i]))
        adjusted[i] = running
    return adjusted


def paired_posthoc(frame: pd.DataFrame, value: str, subject: str, within: str,
                   test: str = "t") -> pd.DataFrame:
    """Every pair of conditions compared on the same subjects, Holm-corrected.

    ``test="t"``: paired t-test, effect size Cohen's d_z (mean difference / its SD).
    ``test="wilcoxon"``: Wilcoxon signed-rank test, effect size the matched-pairs rank-biserial
    correlation. Differences are ``b - a``.
    """
    from scipy import stats

    if test not in ("t", "wilcoxon"):
        raise ValueError(f"test must be 't' or 'wilcoxon', not {test!r}")
    wide = _one_per_cell(frame, value, subject, within).pivot(index=subject, columns=within,
                                                              values=value).dropna()
    rows = []
    for a, b in itertools.combinations(wide.columns, 2):
        d = (wide[b] - wide[a]).to_numpy(float)
        if test == "t":
            sd = d.std(ddof=1) if len(d) > 1 else 0.0
            if sd == 0:
                statistic, p = (np.nan, 1.0) if d.mean() == 0 else (np.inf, 0.0)
            else:
                statistic, p = stats.ttest_rel(wide[b], wide[a])
            effect = d.mean() / sd if sd > 0 else (0.0 if d.mean() == 0 else np.inf)
        else:
            nonzero = d[d != 0]
            if len(nonzero) == 0:
                statistic, p, effect = np.nan, 1.0, 0.0
            else:
                statistic, p = stats.wilcoxon(nonzero)
                ranks = stats.rankdata(np.abs(nonzero))
                effect = (ranks[nonzero > 0].sum() - ranks[nonzero < 0].sum()) / ranks.sum()
        rows.append({"a": a, "b": b, "n": len(d), "mean_b_minus_a": float(d.mean()),
                     "statistic": float(statistic), "p": float(p), "effect": float(effect)})
    table = pd.DataFrame(rows)
    if len(table):
        table["p_holm"] = holm(table["p"])
        table["test"] = "paired t" if test == "t" else "wilcoxon"
        table["effect_size"] = "cohen d_z" if test == "t" else "rank-biserial"
    return table


def significant(table: pd.DataFrame, alpha: float = 0.01, column: str = "p_holm"
                ) -> pd.DataFrame:
    """The rows of a post-hoc table whose (corrected) p-value is below ``alpha``."""
    return table[table[column] < alpha].reset_index(drop=True)
