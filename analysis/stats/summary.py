"""One row per case: counts by status, metric statistics with intervals, failure probabilities."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from analysis.stats.intervals import (mean_interval, proportion_interval, success_lower_bound,
                                      tolerance_bound, zero_failure_runs)

METRICS = ("mse_x", "mse_y", "mse_z", "max_tilt_deg", "sat_frac", "fuel_kg", "osc_tilt_deg")
CLAIMS = ((0.9973, 0.90),)  # (reliability, confidence) of the zero-failure claim reported


def fails_requirements(runs: pd.DataFrame, requirements: dict[str, float]) -> pd.Series:
    """True for a run that did not end ok or broke a <metric>_max / <metric>_min bound."""
    failed = runs["status"] != "ok"
    for key, bound in requirements.items():
        metric, _, side = key.rpartition("_")
        if side not in ("max", "min") or key in ("gm_db_min", "pm_deg_min"):
            continue  # the margins' requirements are judged on the margins table
        if metric not in runs:
            raise KeyError(f"requirement {key} needs the column {metric!r}, which these runs lack")
        failed |= runs[metric] > bound if side == "max" else runs[metric] < bound
    return failed


def metric_stats(values: pd.Series) -> dict[str, float]:
    """Mean with its 95% t interval, std, median, p95, p99, max, and the one-sided 95/95 upper
    tolerance bound (order statistic; empty below 59 values) of one metric."""
    x = values.to_numpy(dtype=float)
    x = x[np.isfinite(x)]
    mean, lo, hi = mean_interval(x)
    if len(x) == 0:
        return dict(mean=mean, mean_lo=lo, mean_hi=hi, std=np.nan, median=np.nan, p95=np.nan,
                    p99=np.nan, max=np.nan, tol_95_95=np.nan)
    return dict(mean=mean, mean_lo=lo, mean_hi=hi, std=float(np.std(x, ddof=1)) if len(x) > 1 else np.nan,
                median=float(np.median(x)), p95=float(np.percentile(x, 95)),
                p99=float(np.percentile(x, 99)), max=float(np.max(x)), tol_95_95=tolerance_bound(x))


def is_random(runs: pd.DataFrame) -> bool:
    """False for a case with no random input (the store's ``random`` column): one experiment,
    whose outcome is a fact, not an estimate. A table without the column counts as random."""
    return bool(runs["random"].any()) if "random" in runs else True


def case_summary(runs: pd.DataFrame, requirements: dict[str, float]) -> dict[str, Any]:
    """The summary of one case's runs. Metric statistics are over the runs that ended ok; a case
    with no random input gets its one run's values and no intervals."""
    n = len(runs)
    random = is_random(runs)
    counts = runs["status"].value_counts()
    row: dict[str, Any] = {"n": n, "random": random,
                           **{f"n_{s}": int(counts.get(s, 0)) for s in ("ok", "diverged", "error")}}
    ok = runs[runs["status"] == "ok"]
    for m in (m for m in METRICS if m in runs):  # a table from an older store may lack a metric
        row.update({f"{m}_{k}": v for k, v in metric_stats(ok[m]).items()})
    n_div = row["n_diverged"]
    row["p_diverge"], row["p_diverge_lo"], row["p_diverge_hi"] = proportion_interval(n_div, n)
    n_fail = int(fails_requirements(runs, requirements).sum())
    row["n_fail"] = n_fail
    row["p_fail"], row["p_fail_lo"], row["p_fail_hi"] = proportion_interval(n_fail, n)
    row["success_lower_95"] = success_lower_bound(n_fail, n)
    for reliability, confidence in CLAIMS:
        need = zero_failure_runs(reliability, confidence)
        tag = f"{reliability * 100:g}_{confidence * 100:g}"
        row[f"runs_for_{tag}"] = need
        row[f"claim_{tag}"] = bool(random and n_fail == 0 and n >= need)
    if not random:
        row.update({k: np.nan for k in row if k.endswith(("_lo", "_hi", "_tol_95_95")) or k == "success_lower_95"})
    return row


def summary(runs: pd.DataFrame, case_cols: list[str], requirements: dict[str, float],
            sweep: dict[str, list] | None = None) -> pd.DataFrame:
    """The summary table: one row per case, the swept parameters as its first columns, in the
    order of the spec's sweep lists when ``sweep`` is given."""
    keys = case_cols or ["case_id"]
    rows = [{**dict(zip(keys, key if isinstance(key, tuple) else (key,))), **case_summary(g, requirements)}
            for key, g in runs.groupby(keys, sort=False, dropna=False)]
    return in_sweep_order(pd.DataFrame(rows), sweep)


def in_sweep_order(table: pd.DataFrame, sweep: dict[str, list] | None) -> pd.DataFrame:
    """Rows ordered as the spec's sweep lists order their swept columns (stable otherwise)."""
    rank = {k: {v: i for i, v in enumerate(vals)} for k, vals in (sweep or {}).items() if k in table}
    if not rank or table.empty:
        return table
    order = table[list(rank)].apply(lambda col: col.map(rank[col.name]))
    return table.iloc[np.lexsort([order[k].to_numpy() for k in reversed(list(rank))])].reset_index(drop=True)
