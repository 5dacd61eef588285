"""Paired comparisons: replicate r of two cases shares its draw and noise, so compare per replicate."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pandas as pd
from scipy import stats

from analysis.stats.intervals import mean_interval, proportion_interval


def paired(runs: pd.DataFrame, case_cols: list[str], by: str = "controller",
           metric: str = "mse_z") -> pd.DataFrame:
    """For every pair (A, B) of ``by`` and every combination of the other swept values:
    how often A's metric is below B's in the same replicate, and the mean difference A - B.
    Only replicates where both runs ended ok are paired."""
    others = [c for c in case_cols if c != by]
    levels = list(dict.fromkeys(runs[by]))
    ok = runs[runs["status"] == "ok"]
    groups = ok.groupby(others, sort=False) if others else [((), ok)]
    rows = []
    for key, g in groups:
        wide = g.pivot_table(index="replicate", columns=by, values=metric, aggfunc="first")
        for a, b in combinations(levels, 2):
            if a not in wide or b not in wide:
                continue
            d = (wide[a] - wide[b]).dropna().to_numpy()
            n = len(d)
            frac, lo, hi = proportion_interval(int((d < 0).sum()), n)
            mean, mlo, mhi = mean_interval(d)
            p = float(stats.wilcoxon(d).pvalue) if n > 0 and np.any(d != 0) else np.nan
            key = key if isinstance(key, tuple) else (key,)
            rows.append({**dict(zip(others, key)), "a": a, "b": b, "metric": metric, "n_pairs": n,
                         "a_beats_b": frac, "a_beats_b_lo": lo, "a_beats_b_hi": hi,
                         "mean_diff": mean, "mean_diff_lo": mlo, "mean_diff_hi": mhi, "wilcoxon_p": p})
    return pd.DataFrame(rows)
