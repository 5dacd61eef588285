"""Interval estimates: t intervals of means, exact binomial intervals, order-statistic bounds and the
success-run size, all from scipy.stats' binomial and beta (no library's convention for small n)."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

CONFIDENCE = 0.95


def mean_interval(values: np.ndarray, confidence: float = CONFIDENCE) -> tuple[float, float, float]:
    """(mean, low, high): Student-t interval of the mean. No interval (NaN ends) from one value, nor
    when every value is the same: equal values of a random sample do not make its mean known (ten
    zeros of a metric that is 1 in a fifth of runs come 11% of the time), and the t interval would
    have zero width."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return math.nan, math.nan, math.nan
    mean = float(np.mean(x))
    if len(x) == 1:
        return mean, math.nan, math.nan
    if np.ptp(x) == 0.0:
        return mean, math.nan, math.nan
    sem = float(stats.sem(x))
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


def upper_order_rank(n: int, coverage: float, confidence: float) -> int:
    """The 0-based rank k of the smallest order statistic X_(k+1) of n that lies above the
    ``coverage`` quantile with probability at least ``confidence`` (Wilks): P(X_(k+1) >= q) is
    P(Binomial(n, coverage) <= k), scipy's binomial cdf. n when no rank suffices."""
    if n == 0:
        return 0
    cdf = stats.binom.cdf(np.arange(n), n, coverage)
    return int(np.searchsorted(cdf, confidence, side="left"))


def tolerance_bound(values: np.ndarray, coverage: float = 0.95, confidence: float = 0.95) -> float:
    """One-sided upper tolerance bound by order statistic (Wilks): the smallest order statistic
    that is above the ``coverage`` quantile with probability at least ``confidence``. NaN values
    are left out; +inf values (runs worse than any value) count, so a bound that falls on one is
    +inf. NaN when even the largest value does not suffice (n < 59 for 95/95)."""
    x = np.asarray(values, dtype=float)
    x = np.sort(x[~np.isnan(x)])
    n = len(x)
    if n == 0:
        return math.nan
    k = upper_order_rank(n, coverage, confidence)
    return float(x[k]) if k < n else math.nan


def zero_failure_runs(reliability: float, confidence: float) -> int:
    """Runs with no failure needed to claim ``reliability`` at ``confidence`` (the success-run
    theorem, Wilks' size for the largest of n values): the least n with reliability^n <= 1 - confidence."""
    if not (0.0 < reliability < 1.0 and 0.0 < confidence < 1.0):
        raise ValueError(f"reliability and confidence must lie in (0, 1), not {reliability}, {confidence}")
    n = max(1, math.ceil(math.log1p(-confidence) / math.log(reliability)))
    while n > 1 and reliability ** (n - 1) <= 1.0 - confidence:  # the float log ratio may overshoot
        n -= 1
    while reliability ** n > 1.0 - confidence:  # or fall short
        n += 1
    return n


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
