"""Intervals of a change between two samples: of a mean (paired t, Welch) and of a proportion
(Newcombe's score intervals, paired and unpaired; McNemar's exact test), all from scipy.stats.

Every function returns the change as second minus first (``cand - base``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from pipeline.inference.intervals import CONFIDENCE, mean_interval, proportion_interval

Interval = tuple[float, float, float]  # (estimate, low, high)


def paired_mean_change(base: np.ndarray, cand: np.ndarray, confidence: float = CONFIDENCE) -> Interval:
    """Mean of cand - base over pairs (same index) with its paired Student-t interval."""
    return mean_interval(np.asarray(cand, float) - np.asarray(base, float), confidence)


def welch_mean_change(base: np.ndarray, cand: np.ndarray, confidence: float = CONFIDENCE) -> Interval:
    """mean(cand) - mean(base) with Welch's interval (unequal variances; scipy's ttest_ind); none
    (NaN ends) when one has fewer than two values or neither varies (equal values of random
    samples do not make the change known)."""
    base, cand = np.asarray(base, float), np.asarray(cand, float)
    if len(base) == 0 or len(cand) == 0:
        return math.nan, math.nan, math.nan
    diff = float(np.mean(cand) - np.mean(base))
    if len(base) < 2 or len(cand) < 2:
        return diff, math.nan, math.nan
    if np.ptp(base) == 0 and np.ptp(cand) == 0:
        return diff, math.nan, math.nan
    ci = stats.ttest_ind(cand, base, equal_var=False).confidence_interval(confidence)
    return diff, float(ci.low), float(ci.high)


def mean_change_from(constant: float, sample: np.ndarray, sign: float, confidence: float = CONFIDENCE) -> Interval:
    """The change between a known value (a case with no random input) and a sample's mean: the
    sample's t interval, shifted (``sign`` +1 for sample - constant, -1 for constant - sample)."""
    mean, lo, hi = mean_interval(np.asarray(sample, float), confidence)
    ends = sorted((sign * (lo - constant), sign * (hi - constant)))
    return sign * (mean - constant), ends[0], ends[1]


def wilson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson's score interval of a binomial proportion (scipy)."""
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def newcombe_unpaired(k_base: int, n_base: int, k_cand: int, n_cand: int,
                      confidence: float = CONFIDENCE) -> Interval:
    """p_cand - p_base of two independent samples with Newcombe's hybrid score interval (his
    method 10, 1998: the two Wilson intervals combined by square and add)."""
    if n_base == 0 or n_cand == 0:
        return math.nan, math.nan, math.nan
    p1, p2 = k_cand / n_cand, k_base / n_base
    l1, u1 = wilson(k_cand, n_cand, confidence)
    l2, u2 = wilson(k_base, n_base, confidence)
    d = p1 - p2
    return d, max(-1.0, d - math.hypot(p1 - l1, u2 - p2)), min(1.0, d + math.hypot(u1 - p1, p2 - l2))


def newcombe_paired(both: int, cand_only: int, base_only: int, neither: int,
                    confidence: float = CONFIDENCE) -> Interval:
    """p_cand - p_base of paired binary outcomes with Newcombe's square-and-add score interval for
    paired data (his method 10, 1998): the marginal Wilson intervals combined with the correction
    phi for their correlation (ad - bc, shrunk by n/2 towards 0 when positive). Cells: both fail,
    only cand fails, only base fails, neither fails."""
    a, b, c, d = both, cand_only, base_only, neither
    n = a + b + c + d
    if n == 0:
        return math.nan, math.nan, math.nan
    p1, p2 = (a + b) / n, (a + c) / n
    l1, u1 = wilson(a + b, n, confidence)
    l2, u2 = wilson(a + c, n, confidence)
    margins = (a + b) * (c + d) * (a + c) * (b + d)
    ad_bc = a * d - b * c
    shrunk = ad_bc - n / 2 if ad_bc > n / 2 else min(ad_bc, 0)
    phi = shrunk / math.sqrt(margins) if margins > 0 else 0.0
    dl, ul = p1 - l1, u2 - p2
    du, uu = p2 - l2, u1 - p1
    est = p1 - p2
    low = est - math.sqrt(max(0.0, dl * dl - 2 * phi * dl * ul + ul * ul))
    high = est + math.sqrt(max(0.0, du * du - 2 * phi * du * uu + uu * uu))
    return est, max(-1.0, low), min(1.0, high)


def mcnemar_exact(cand_only: int, base_only: int) -> float:
    """McNemar's exact two-sided p-value: the discordant pairs against Binomial(b + c, 1/2)
    (scipy's binomtest); 1 when no pair is discordant (nothing to test)."""
    discordant = cand_only + base_only
    if discordant == 0:
        return 1.0
    return float(stats.binomtest(int(cand_only), int(discordant), 0.5).pvalue)


def proportion_change_from(known: float, k: int, n: int, sign: float, confidence: float = CONFIDENCE) -> Interval:
    """The change between a known proportion (0 or 1: a case with no random input) and a sample's,
    with the sample's exact Clopper-Pearson interval, shifted (``sign`` as in ``mean_change_from``)."""
    p, lo, hi = proportion_interval(k, n, confidence)
    ends = sorted((sign * (lo - known), sign * (hi - known)))
    return sign * (p - known), ends[0], ends[1]
