"""What drives each metric (drivers.csv): Spearman rank correlation of each varied parameter with each metric."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.inference.intervals import spearman_interval
from pipeline.vocabulary import METRICS


def drivers(runs: pd.DataFrame, parameters: list[str], group: str | None = "controller",
            metrics: tuple[str, ...] = METRICS) -> pd.DataFrame:
    """Per group, parameter and metric: rho with its interval over ``n`` pairs (the runs that ended ok
    and measured both), sorted by |rho| (largest first); a parameter that does not vary in a group
    is skipped."""
    ok = runs[runs["status"] == "ok"]
    groups = ok.groupby(group, sort=False) if group and group in ok else [("all", ok)]
    rows = []
    for key, g in groups:
        for p in parameters:
            if p not in g or g[p].nunique() < 2:
                continue
            for m in metrics:
                x, y = g[p].to_numpy(float), g[m].to_numpy(float)
                rho, lo, hi, pv = spearman_interval(x, y)
                pairs = int((np.isfinite(x) & np.isfinite(y)).sum())  # what rho is of (an unmeasured metric is NaN)
                rows.append({"group": key, "parameter": p, "metric": m, "n": pairs, "rho": rho,
                             "rho_lo": lo, "rho_hi": hi, "p_value": pv})
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    return out.assign(abs_rho=out["rho"].abs()).sort_values("abs_rho", ascending=False).drop(columns="abs_rho")
