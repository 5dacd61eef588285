"""Verdicts on one requirement of one case: verified, refuted or undecided, with the bound the
verdict rests on and its confidence.

A verdict states only what the runs have shown: "verified" when a one-sided bound at the
confidence asked for meets the requirement, "refuted" when the opposite bound breaks it (or a
run is a counterexample to a statement about every vehicle), "undecided" otherwise. A case with
no random input is one experiment: its verdict is a fact (confidence 1).

Each verdict names the kind of bound it rests on (``bound_kind``): ``exact`` (Clopper-Pearson,
order statistics, a sequential design's own recursion: at least the confidence stated),
``conservative`` (a union over a sequential design's looks: at least it too), ``approximate``
(a [rare_event] interval: no confidence is stated, its measured coverage is given instead, and
`verify --strict` does not accept it unless [verify] accept_approximate = true),
``fact`` (one run, or a run that is a counterexample) or ``search`` (no probability at all).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from pipeline.inference.intervals import success_lower_bound, success_upper_bound, tolerance_bound
from pipeline.inference.rare_coverage import MEASURED

VERIFIED, REFUTED, UNDECIDED = "verified", "refuted", "undecided"
EXACT, CONSERVATIVE, APPROXIMATE, FACT, SEARCH = "exact", "conservative", "approximate", "fact", "search"
# the share of runs a <metric>_max / _min verdict is about: 95/95 (docs/spec.md, "Comparing and verifying")
COVERAGE = 0.95


@dataclass(frozen=True)
class Verdict:
    """One requirement's verdict: the bound it rests on (``method`` says which, ``bound_kind`` what
    it is), its confidence (NaN for an approximate bound: ``coverage`` gives what was measured
    instead) and the number of runs behind it."""

    verdict: str
    bound: float
    confidence: float
    n: int
    method: str
    note: str = ""
    bound_kind: str = EXACT
    coverage: str = ""


def reliability_verdict(failures: int, n: int, reliability: float, confidence: float, random: bool = True) -> Verdict:
    """P(success) >= reliability by the exact one-sided Clopper-Pearson bounds: verified when the
    lower bound reaches it, refuted when the upper bound falls below it."""
    if not random:
        ok = failures == 0
        return Verdict(VERIFIED if ok else REFUTED, 1.0 - failures, 1.0, n, "the one run (no random input)",
                       bound_kind=FACT)
    lower = success_lower_bound(failures, n, confidence)
    if lower >= reliability:
        return Verdict(VERIFIED, lower, confidence, n, "P(success) >= bound (exact one-sided)")
    upper = success_upper_bound(failures, n, confidence)
    if upper < reliability:
        return Verdict(REFUTED, upper, confidence, n, "P(success) <= bound (exact one-sided)")
    return Verdict(UNDECIDED, lower, confidence, n, "P(success) >= bound (exact one-sided)",
                   f"{failures} failures in {n} runs: neither bound decides")


def bounds_verdict(lower: float, upper: float, reliability: float, confidence: float, n: int, method: str,
                   kind: str, failures: int) -> Verdict:
    """P(success) >= reliability by given one-sided bounds on success (a [stopping] case's:
    ``stopping.success_bounds``): verified when the lower reaches it, refuted when the upper falls
    below it."""
    if lower >= reliability:
        return Verdict(VERIFIED, lower, confidence, n, f"P(success) >= bound: {method}", bound_kind=kind)
    if upper < reliability:
        return Verdict(REFUTED, upper, confidence, n, f"P(success) <= bound: {method}", bound_kind=kind)
    return Verdict(UNDECIDED, lower, confidence, n, f"P(success) >= bound: {method}",
                   f"{failures} failures in {n} runs: neither bound decides", kind)


def quantile_lower_bound(values: np.ndarray, coverage: float, confidence: float) -> float:
    """One-sided lower confidence bound of the ``coverage`` quantile by order statistic: the
    largest X_(j) with P(X_(j) <= quantile) = P(Binomial(n, coverage) >= j) >= confidence; NaN
    when even the smallest value does not suffice."""
    x = np.sort(np.asarray(values, dtype=float))
    j = np.arange(1, len(x) + 1)
    holds = stats.binom.sf(j - 1, len(x), coverage) >= confidence
    return float(x[j[holds].max() - 1]) if holds.any() else math.nan


def metric_verdict(values: np.ndarray, limit: float, upper: bool, confidence: float, random: bool = True) -> Verdict:
    """``<metric>_max`` (``upper``) or ``_min`` on every run of a case, a run that did not end ok
    given as +inf (resp. -inf): verified when the 95%-coverage tolerance bound meets the limit,
    refuted when the lower confidence bound of that quantile breaks it."""
    sign = 1.0 if upper else -1.0
    x = sign * np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    side = "above" if upper else "below"
    if not random:
        if len(x) == 0:
            return Verdict(UNDECIDED, math.nan, 1.0, 0, "the one run (no random input)",
                           "not judged: the run did not measure it (osc_tilt_deg is empty below 40 s of flight)", FACT)
        v = float(sign * x[0])
        return Verdict(VERIFIED if sign * v <= sign * limit else REFUTED, v, 1.0, 1, "the one run (no random input)",
                       bound_kind=FACT)
    bound = tolerance_bound(x, COVERAGE, confidence)
    if bound <= sign * limit:
        return Verdict(VERIFIED, sign * bound, confidence, len(x), f"95% of runs {'below' if upper else 'above'} "
                                                                  "bound (order statistic)")
    low = quantile_lower_bound(x, COVERAGE, confidence)
    if low > sign * limit:
        return Verdict(REFUTED, sign * low, confidence, len(x), f"over 5% of runs {side} bound (order statistic)")
    note = ("not judged: no run measured it (osc_tilt_deg is empty below 40 s of flight)" if len(x) == 0 else
            f"{len(x)} runs are too few for a 95% tolerance bound at {confidence:g}" if math.isnan(bound) else
            "the bound falls on a run that did not end ok" if math.isinf(bound) else "")
    return Verdict(UNDECIDED, sign * bound, confidence, len(x), f"95% of runs {'below' if upper else 'above'} bound "
                                                               "(order statistic)", note)


def margin_verdict(worst: float, where: str, limit: float, n: int, confidence: float, plant_varies: bool) -> Verdict:
    """A margin requirement (every loop of every vehicle at least ``limit``) by the worst run's
    loop (``where``: which loop of which run): refuted by a run below it; verified when no run is,
    and either the plant is the same in every run or the worst of the n runs bounds 95% of
    vehicles at the confidence asked (1 - 0.95^n, the confidence of a sample minimum as a
    tolerance bound)."""
    method = "the worst loop of any run"
    if worst < limit:
        return Verdict(REFUTED, worst, 1.0, n, method, f"{where} misses it", FACT)
    if not plant_varies:
        return Verdict(VERIFIED, worst, 1.0, n, method, f"{where}; the plant is the same in every run", FACT)
    reached = 1.0 - COVERAGE ** n
    if reached >= confidence:
        return Verdict(VERIFIED, worst, reached, n, method + ", bounding 95% of vehicles", where)
    return Verdict(UNDECIDED, worst, reached, n, method + ", bounding 95% of vehicles",
                   f"{where}; {n} runs give {reached:.3g} confidence, below {confidence:g}")


def sequential_verdict(claim: str, n: int, confidence: float, bound: float = math.nan) -> Verdict:
    """A [stopping] claim, as its design judged it over the whole sequence of looks (stopping.csv),
    with the design's exact one-sided bound on success where it has one: the lower bound of a claim
    shown, the upper bound of one refuted."""
    verdict = {"shown": VERIFIED, "refuted": REFUTED}.get(claim, UNDECIDED)
    return Verdict(verdict, bound, confidence, n, "the [stopping] design's sequential verdict",
                   "" if verdict != UNDECIDED else "the design has not closed the claim")


def rare_event_verdict(ci_lo: float, ci_hi: float, reliability: float, confidence: float, n: int, method: str,
                       level: float = 0.95) -> Verdict:
    """P(fail) <= 1 - reliability by the [rare_event] estimate's interval (nominal ``level``):
    verified when its upper end is below, refuted when its lower end is above. The interval is
    approximate (``rare_coverage``): no confidence is stated, the measured coverage of ``method``'s
    interval is given instead."""
    approx = {"confidence": math.nan, "bound_kind": APPROXIMATE, "coverage": MEASURED[method]}
    how = f"(the design's approximate {level:g} interval)"
    if confidence > level:
        return Verdict(UNDECIDED, ci_hi, n=n, method=f"P(fail) <= bound {how}",
                       note=f"the design's interval is nominally {level:g}, below the {confidence:g} asked", **approx)
    if ci_hi <= 1.0 - reliability:
        return Verdict(VERIFIED, ci_hi, n=n, method=f"P(fail) <= bound {how}", **approx)
    if ci_lo > 1.0 - reliability:
        return Verdict(REFUTED, ci_lo, n=n, method=f"P(fail) >= bound {how}", **approx)
    return Verdict(UNDECIDED, ci_hi, n=n, method=f"P(fail) <= bound {how}", **approx)


def search_verdict(worst: float, limit: float, upper: bool, n: int) -> Verdict:
    """A [worst_case] search's metric against its requirement: refuted by the worst run found (a
    replayable counterexample); otherwise verified as far as the search reached (no probability)."""
    if math.isnan(worst):
        return Verdict(UNDECIDED, worst, math.nan, n, "the worst run the search found", "its run measured nothing",
                       SEARCH)
    if worst > limit if upper else worst < limit:
        return Verdict(REFUTED, worst, 1.0, n, "the worst run the search found", "a replayable run breaks it", FACT)
    return Verdict(VERIFIED, worst, math.nan, n, "the worst run the search found",
                   "a search, not a proof: no run it made breaks it", SEARCH)
