"""Interval estimates: t intervals of means and exact binomial intervals (scipy.stats), order-statistic
bounds and the success-run size (OpenTURNS' Wilks)."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

CONFIDENCE = 0.95


def mean_interval(values: np.ndarray, confidence: float = CONFIDENCE) -> tuple[float, float, float]:
    """(mean, low, high): Student-t interval of the mean; exact when every value is the same."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return math.nan, math.nan, math.nan
    mean = float(np.mean(x))
    if len(x) == 1:
        return mean, math.nan, math.nan
    sem = float(stats.sem(x))
    if sem == 0.0:
        return mean, mean, mean
    lo, hi = stats.t.interval(confidence, len(x) - 1, loc=mean, scale=sem)
    return mean, float(lo), float(hi)


def proportion_interval(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float, float]:
    """(k/n, low, high): the exact Clopper-Pearson interval of a binomial proportion."""
    if n == 0:
        return math.nan, math.nan, math.nan
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="exact")
    return k / n, float(ci.low), float(ci.high)


def clopper_pearson_halfwidths(n: int, confidence: float = CONFIDENCE) -> np.ndarray:
    """The half-width of the exact (Clopper-Pearson) interval of a proportion for every count
    0..n of n, from scipy's beta quantiles: what a sequential rule judges at each look."""
    k = np.arange(n + 1)
    tail = (1.0 - confidence) / 2
    with np.errstate(invalid="ignore", divide="ignore"):
        lo = np.where(k > 0, stats.beta.ppf(tail, k, n - k + 1), 0.0)
        hi = np.where(k < n, stats.beta.ppf(1.0 - tail, k + 1, n - k), 1.0)
    return (hi - lo) / 2


def success_lower_bound(failures: int, n: int, confidence: float = CONFIDENCE) -> float:
    """One-sided exact lower bound on the success probability after ``failures`` in ``n`` runs."""
    if n == 0:
        return math.nan
    ci = stats.binomtest(int(n - failures), int(n), alternative="greater").proportion_ci(
        confidence_level=confidence, method="exact")
    return float(ci.low)


def success_upper_bound(failures: int, n: int, confidence: float = CONFIDENCE) -> float:
    """One-sided exact upper bound on the success probability after ``failures`` in ``n`` runs."""
    if n == 0:
        return math.nan
    ci = stats.binomtest(int(n - failures), int(n), alternative="less").proportion_ci(
        confidence_level=confidence, method="exact")
    return float(ci.high)


def quantile_confidence(coverage: float, confidence: float):
    """OpenTURNS' order-statistic bounds of a quantile (Wilks), where this version keeps them."""
    try:
        from openturns import QuantileConfidence
    except ImportError:  # openturns < 1.28 has it among the experimental classes
        from openturns.experimental import QuantileConfidence
    return QuantileConfidence(coverage, confidence)


def tolerance_bound(values: np.ndarray, coverage: float = 0.95, confidence: float = 0.95) -> float:
    """One-sided upper tolerance bound by order statistic (Wilks, OpenTURNS' QuantileConfidence):
    the smallest order statistic that is above the ``coverage`` quantile with probability at least
    ``confidence``. NaN values are left out; +inf values (runs worse than any value) count, so a
    bound that falls on one is +inf. NaN when even the largest value does not suffice (n < 59 for
    95/95)."""
    x = np.asarray(values, dtype=float)
    x = np.sort(x[~np.isnan(x)])
    n = len(x)
    if n == 0:
        return math.nan
    k = quantile_confidence(coverage, confidence).computeUnilateralRank(n)  # 0-based; n when none
    return float(x[k]) if k < n else math.nan


def zero_failure_runs(reliability: float, confidence: float) -> int:
    """Runs with no failure needed to claim ``reliability`` at ``confidence`` (success-run theorem:
    Wilks' sample size for the largest of n values, OpenTURNS' ``Wilks.ComputeSampleSize`` with
    margin index 0)."""
    import openturns as ot

    return int(ot.Wilks.ComputeSampleSize(reliability, confidence, 0))


def spearman_interval(x: np.ndarray, y: np.ndarray, confidence: float = CONFIDENCE
                      ) -> tuple[float, float, float, float]:
    """(rho, low, high, p): Spearman's rank correlation (scipy) with a Fisher-z interval whose
    standard error is Bonett and Wright's sqrt((1 + rho^2 / 2) / (n - 3))."""
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = np.asarray(x)[ok], np.asarray(y)[ok]
    n = len(x)
    if n < 4 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return math.nan, math.nan, math.nan, math.nan
    res = stats.spearmanr(x, y)
    rho = float(res.statistic)
    se = math.sqrt((1.0 + rho * rho / 2.0) / (n - 3))
    z = stats.norm.ppf(0.5 + confidence / 2.0)
    centre = np.arctanh(np.clip(rho, -0.999999, 0.999999))
    return rho, float(np.tanh(centre - z * se)), float(np.tanh(centre + z * se)), float(res.pvalue)
