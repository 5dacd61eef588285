"""One row per case: counts by status, metric statistics with intervals, failure probabilities."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from pipeline.inference.intervals import (mean_interval, proportion_interval, success_lower_bound,
                                      tolerance_bound, zero_failure_runs)
from pipeline.inference.requirements import broken, fails_requirements, not_judged
from pipeline.vocabulary import METRICS, RUN_STATUSES, TOUCHDOWN_METRICS

CLAIMS = ((0.9973, 0.90),)  # (reliability, confidence) of the zero-failure claim reported


def metric_stats(values: pd.Series, ok: pd.Series) -> dict[str, float]:
    """One metric's statistics over a case's runs (``ok``: the runs that ended ok). The mean, its
    95% t interval and the std are of the ok runs; the median, p95, p99, max and the one-sided
    95/95 upper tolerance bound (order statistic; empty below 59 runs) count every run, one that
    did not end ok as +inf (worse than any value). A value that was not measured (NaN in an ok
    run) is left out of both."""
    x = values.to_numpy(dtype=float)
    ok = ok.to_numpy(dtype=bool)
    finite = x[ok & np.isfinite(x)]
    every = np.concatenate([x[ok & ~np.isnan(x)], np.full(int((~ok).sum()), np.inf)])
    mean, lo, hi = mean_interval(finite)
    out = dict(mean=mean, mean_lo=lo, mean_hi=hi, std=float(np.std(finite, ddof=1)) if len(finite) > 1 else np.nan)
    if len(every) == 0:
        return out | dict(median=np.nan, p95=np.nan, p99=np.nan, max=np.nan, tol_95_95=np.nan)
    return out | dict(median=order_percentile(every, 50), p95=order_percentile(every, 95),
                      p99=order_percentile(every, 99), max=float(np.max(every)), tol_95_95=tolerance_bound(every))


def measured(runs: pd.DataFrame, metric: str) -> bool:
    """A touchdown metric is measured on a descent only: a circle's or hover's are no values, and a
    diverged run of theirs, counted as +inf, would make its percentiles infinite."""
    return metric not in TOUCHDOWN_METRICS or bool("trajectory" in runs and (runs["trajectory"] == "descent").any())


def no_interval(runs: pd.DataFrame, ok: pd.Series) -> list[str]:
    """The metrics whose ok runs (two or more) all gave one value: their mean has no interval,
    since equal values of a random sample do not make its mean known."""
    out = []
    for m in (m for m in METRICS if m in runs):
        x = runs.loc[ok, m].to_numpy(float)
        x = x[np.isfinite(x)]  # the values its mean is of (metric_stats)
        if len(x) > 1 and np.ptp(x) == 0:
            out.append(m)
    return out


def order_percentile(x: np.ndarray, q: float) -> float:
    """numpy's percentile (linear between the two nearest order statistics), +inf where one of
    those two is +inf and the weight on it is not zero."""
    x = np.sort(x)
    h = (len(x) - 1) * q / 100.0
    lo = math.floor(h)
    if h == lo:
        return float(x[lo])
    return math.inf if math.isinf(x[lo + 1]) else float(np.percentile(x, q))


def is_random(runs: pd.DataFrame) -> bool:
    """False for a case with no random input (the store's ``random`` column): one experiment,
    whose outcome is a fact, not an estimate. A table without the column counts as random."""
    return bool(runs["random"].any()) if "random" in runs else True


def case_summary(runs: pd.DataFrame, requirements: dict[str, float]) -> dict[str, Any]:
    """The summary of one case's runs (``metric_stats``: means over the ok runs, percentiles and
    bounds over every run); a case with no random input gets its one run's values and no intervals."""
    n = len(runs)
    random = is_random(runs)
    counts = runs["status"].value_counts()
    row: dict[str, Any] = {"n": n, "random": random,
                           **{f"n_{s}": int(counts.get(s, 0)) for s in RUN_STATUSES}}
    ok = runs["status"] == "ok"
    for m in (m for m in METRICS if m in runs):  # a table from an older store may lack a metric
        stats = metric_stats(runs[m], ok)
        row.update({f"{m}_{k}": v if measured(runs, m) else np.nan for k, v in stats.items()})
    row["mean_no_interval"] = ", ".join(no_interval(runs, ok)) if random else ""
    n_div = row["n_diverged"]
    row["p_diverge"], row["p_diverge_lo"], row["p_diverge_hi"] = proportion_interval(n_div, n)
    n_fail = int(fails_requirements(runs, requirements).sum())
    row["n_fail"] = n_fail
    row.update(requirement_counts(runs, requirements))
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


def requirement_counts(runs: pd.DataFrame, requirements: dict[str, float]) -> dict[str, int]:
    """``n_not_judged``: the ok runs on which some requirement's metric is empty (not judged, so
    neither a pass nor a failure of it); per requirement, ``n_fail_<key>`` (ok runs that broke it)
    and ``n_not_judged_<key>``."""
    unjudged = not_judged(runs, requirements)
    out = {"n_not_judged": int(unjudged.any(axis=1).sum())}
    for key, column in broken(runs, requirements).items():
        out[f"n_fail_{key}"] = int(column.sum())
        out[f"n_not_judged_{key}"] = int(unjudged[key].sum())
    return out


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
