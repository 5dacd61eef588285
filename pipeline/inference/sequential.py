"""Group-sequential designs on a failure count, computed exactly by the binomial recursion.

A ``[stopping]`` case is looked at after every batch (n_1 < n_2 < ... < n_K =
max_replicates). A rule re-tested at every look errs far more often than one
look says, so the claim's boundaries spend its error over the looks: at look
k the cumulative probability, under a true reliability of exactly the claimed
one, of having shown the claim (failures <= lower_k) is at most
alpha ln(1 + k) / ln(1 + K), and likewise for refuting it (failures >=
upper_k); alpha = 1 - confidence. The spending runs on the look count, not on
the share of runs n_k / n_K, and is front-loaded: it spends ln 2 / ln(1 + K)
of alpha at the first look, 16.9% of it at the first of 60 looks, where
Pocock's spending function (Lan and DeMets, alpha ln(1 + (e - 1) k / K))
spends 2.8% and O'Brien-Fleming's almost none. A vehicle much better than
claimed is shown early, and the rest of alpha is spread thinly over the many
later looks. Every figure comes from the same recursion: the design's
exact error rates and expected runs, and an exact interval for P(fail) after
the case stopped (stagewise ordering, Jennison and Turnbull 2000, ch. 8.4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np
from scipy import optimize, stats


@dataclass(frozen=True)
class Design:
    """Where a case stops: at look k (after ``looks[k]`` runs), when its failures are at most
    ``lower[k]`` or at least ``upper[k]``; the last look stops every case. ``lower[k] = -1`` and
    ``upper[k] = looks[k] + 1`` stop nothing there."""

    looks: tuple[int, ...]
    lower: tuple[int, ...]
    upper: tuple[int, ...]


@dataclass(frozen=True)
class Operating:
    """A design's exact behaviour at one failure probability."""

    p_lower: float  # P(stop at some look through the lower boundary)
    p_upper: float  # P(stop through the upper boundary)
    p_neither: float  # P(reach the last look without crossing either)
    expected_runs: float


def look_sizes(batch: int, top: int) -> tuple[int, ...]:
    """The run counts at which a case is judged: every batch, and max_replicates last."""
    return tuple([*range(batch, top, batch), top])


def spent(k: int, looks: int) -> float:
    """The share of the error spent by look k of K (1-based): ln(1 + k) / ln(1 + K)."""
    return math.log1p(k) / math.log1p(looks)


def step(f: np.ndarray, runs: int, p: float) -> np.ndarray:
    """The failure-count distribution after ``runs`` more Bernoulli(p) runs."""
    return np.convolve(f, stats.binom.pmf(np.arange(runs + 1), runs, p))


@lru_cache(maxsize=64)
def claim_design(batch: int, top: int, reliability: float, confidence: float) -> Design:
    """The claim's boundaries: lower (shown) and upper (refuted) at every look, each the widest
    whose cumulative crossing probability at failure probability 1 - reliability stays within
    the spending ``spent``: its error over the whole sequence of looks is at most 1 - confidence."""
    looks = look_sizes(batch, top)
    alpha, p0 = 1.0 - confidence, 1.0 - reliability
    f, prev = np.array([1.0]), 0
    lower, upper = [], []
    shown = refuted = 0.0
    for k, n in enumerate(looks, start=1):
        f, prev = step(f, n - prev, p0), n
        allowed = alpha * spent(k, len(looks))
        below = np.nonzero(shown + np.cumsum(f) <= allowed)[0]
        a = int(below[-1]) if len(below) else -1
        shown += f[:a + 1].sum()
        f[:a + 1] = 0.0
        above = np.nonzero(refuted + np.cumsum(f[::-1])[::-1] <= allowed)[0]
        b = int(above[0]) if len(above) else n + 1
        refuted += f[b:].sum()
        f[b:] = 0.0
        if a >= b:
            raise ValueError(f"confidence {confidence} <= 0.5: the boundaries at {n} runs overlap")
        lower.append(a)
        upper.append(b)
    return Design(looks, tuple(lower), tuple(upper))


def absorbed(design: Design, p: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per look: P(stop there through the lower boundary), P(through the upper one), and
    P(continue past it, or reach the last look inside) at failure probability p."""
    f, prev = np.array([1.0]), 0
    low, up, inside = [], [], []
    for n, a, b in zip(design.looks, design.lower, design.upper):
        f, prev = step(f, n - prev, p), n
        low.append(f[:a + 1].sum())
        up.append(f[b:].sum())
        f[:a + 1] = 0.0
        f[b:] = 0.0
        inside.append(f.sum())
    return np.array(low), np.array(up), np.array(inside)


def operating(design: Design, p: float) -> Operating:
    """The design's exact error or power figures and expected runs at failure probability p."""
    low, up, inside = absorbed(design, p)
    stopped = low + up
    stopped[-1] += inside[-1]
    return Operating(float(low.sum()), float(up.sum()), float(inside[-1]),
                     float(np.dot(stopped, design.looks)))


def stopping_design(looks: tuple[int, ...], stops: list[np.ndarray]) -> Design:
    """A Design from the failure counts at which a case stops at each look (``stops[k]`` a boolean
    array over 0..n_k); the stop set must be two tails of each look's counts."""
    lower, upper = [], []
    for n, stop in zip(looks, stops):
        if len(stop) != n + 1:
            raise ValueError(f"the stop set at {n} runs has {len(stop)} counts, not {n + 1}")
        go = np.nonzero(~stop)[0]
        if len(go) == 0:
            lower.append(n)
            upper.append(n + 1)
            continue
        a, b = int(go[0]) - 1, int(go[-1]) + 1
        if stop[go[0]:go[-1] + 1].any():
            raise ValueError(f"the stop set at {n} runs is not two tails of the failure counts")
        lower.append(a)
        upper.append(b)
    return Design(looks, tuple(lower), tuple(upper))


def at_least(design: Design, look: int, failures: int, p: float, strict: bool = False) -> float:
    """P(an outcome at or above (look, failures) in the stagewise order) at failure probability p:
    an earlier stop through the upper boundary, or reaching ``look`` with at least ``failures``
    (more than, when ``strict``)."""
    f, prev = np.array([1.0]), 0
    total = 0.0
    for k, (n, a, b) in enumerate(zip(design.looks, design.lower, design.upper)):
        f, prev = step(f, n - prev, p), n
        if k == look:
            return total + float(f[failures + (1 if strict else 0):].sum())
        total += f[b:].sum()
        f[:a + 1] = 0.0
        f[b:] = 0.0
    raise ValueError(f"look {look} is not one of the design's {len(design.looks)}")


def interval(design: Design, look: int, failures: int, confidence: float = 0.95,
             sided: Literal["two", "upper"] = "two") -> tuple[float, float]:
    """The exact confidence interval of P(fail) after a case stopped at ``look`` (0-based) with
    ``failures``, by the stagewise ordering of the design's outcomes (the sequential analogue of
    Clopper-Pearson). ``sided = "upper"`` gives the one-sided upper bound (low end 0)."""
    tail = (1.0 - confidence) / (2.0 if sided == "two" else 1.0)
    n = design.looks[look]
    lo = 0.0 if failures == 0 or sided == "upper" else optimize.brentq(
        lambda p: at_least(design, look, failures, p) - tail, 1e-15, 1.0 - 1e-15, xtol=1e-14)
    hi = 1.0 if failures == n else optimize.brentq(
        lambda p: 1.0 - at_least(design, look, failures, p, strict=True) - tail, 1e-15, 1.0 - 1e-15, xtol=1e-14)
    return lo, hi
