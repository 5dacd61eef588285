"""Paired comparisons: replicate r of two cases shares its draw and noise, so compare per replicate.

A case with no random input has one run, whose value is what every replicate
of it would give: against a random case it pairs with each of that case's
replicates; against another such case it gives the one difference, with no
interval and no p-value.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pandas as pd
from scipy import stats

from pipeline.inference.intervals import mean_interval, proportion_interval
from analysis.stats.summary import is_random


def differences(wide: pd.DataFrame, a: str, b: str, fixed: set[str]) -> np.ndarray:
    """A - B per replicate where both ended ok; a case without random input is its one value."""
    va, vb = wide[a].dropna(), wide[b].dropna()
    if a in fixed and b in fixed:
        return np.array([va.iloc[0] - vb.iloc[0]])
    if a in fixed:
        return va.iloc[0] - vb.to_numpy()
    if b in fixed:
        return va.to_numpy() - vb.iloc[0]
    return (va - vb).dropna().to_numpy()


def paired(runs: pd.DataFrame, case_cols: list[str], by: str = "controller", metric: str = "mse_z",
           levels: list | None = None) -> pd.DataFrame:
    """For every pair (A, B) of ``by`` (in the order of ``levels``, default sorted) and every
    combination of the other swept values: how often A's metric is below B's in the same
    replicate, and the mean difference A - B. Only replicates where both runs ended ok are paired."""
    others = [c for c in case_cols if c != by]
    levels = list(levels) if levels is not None else sorted(runs[by].unique())
    groups = runs.groupby(others, sort=False, dropna=False) if others else [((), runs)]
    rows = []
    for key, g in groups:
        fixed = {level for level, runs_of in g.groupby(by, sort=False) if not is_random(runs_of)}
        ok = g[g["status"] == "ok"]
        wide = ok.pivot_table(index="replicate", columns=by, values=metric, aggfunc="first")
        for a, b in combinations(levels, 2):
            if a not in wide or b not in wide:
                continue
            d = differences(wide, a, b, fixed)
            n = len(d)
            random = not (a in fixed and b in fixed)
            frac, lo, hi = proportion_interval(int((d < 0).sum()), n) if random else (
                float(np.mean(d < 0)), np.nan, np.nan)
            mean, mlo, mhi = mean_interval(d)
            p = float(stats.wilcoxon(d).pvalue) if random and n > 0 and np.any(d != 0) else np.nan
            key = key if isinstance(key, tuple) else (key,)
            rows.append({**dict(zip(others, key)), "a": a, "b": b, "metric": metric, "n_pairs": n,
                         "random": random, "a_beats_b": frac, "a_beats_b_lo": lo, "a_beats_b_hi": hi,
                         "mean_diff": mean, "mean_diff_lo": mlo, "mean_diff_hi": mhi, "wilcoxon_p": p})
    return pd.DataFrame(rows)
