"""Interval estimates, all from scipy.stats: t intervals of means, exact binomial intervals."""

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


def tolerance_bound(values: np.ndarray, coverage: float = 0.95, confidence: float = 0.95) -> float:
    """One-sided upper tolerance bound by order statistic (Wilks): the smallest k-th of n values
    such that P(X_(k) >= the coverage quantile) >= confidence, i.e. binom.cdf(k - 1, n, coverage)
    >= confidence; NaN when even the largest value does not reach it (n < 59 for 95/95)."""
    x = np.sort(np.asarray(values, dtype=float)[np.isfinite(values)])
    n = len(x)
    if n == 0:
        return math.nan
    k = int(stats.binom.ppf(confidence, n, coverage)) + 1  # smallest k with cdf(k - 1) >= confidence
    return float(x[k - 1]) if k <= n else math.nan


def zero_failure_runs(reliability: float, confidence: float) -> int:
    """Runs with no failure needed to claim ``reliability`` at ``confidence`` (success-run theorem)."""
    return math.ceil(math.log(1.0 - confidence) / math.log(reliability))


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
