"""Sequential stopping: how many replicates each case of a ``[stopping]`` study gets.

Every open case gets ``batch`` more replicates per round. At each batch
boundary n, once replicates 0..n-1 of a case are all stored, its targets are
judged on exactly those rows (never on which runs finished first): the 95%
Clopper-Pearson half-width of P(fail), the 95% t half-width of each metric's
mean, and a reliability claim shown or refuted by the boundaries of its
group-sequential design (``pipeline/inference/sequential.py``), whose error over
the whole sequence of looks is at most 1 - confidence. A case closes at the
first boundary where all hold, or at ``max_replicates``. The decision is a
function of the stored rows alone, so ``--jobs``, order and interruptions give
the same replicates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import NamedTuple

import numpy as np
import pandas as pd

from pipeline.inference.intervals import (clopper_pearson_halfwidths, mean_interval, proportion_interval,
                                      success_lower_bound, success_upper_bound)
from pipeline.inference.sequential import Design, claim_design, interval, look_sizes, operating, stopping_design
from pipeline.inference.requirements import fails_requirements
from pipeline.expand.cases import cases, expand
from pipeline.spec.study import Spec, Stopping


@dataclass(frozen=True)
class CaseState:
    """Where a case stands: replicates judged, whether it is closed and why, its half-widths."""

    case_id: str
    judged: int  # the last boundary judged (replicates 0..judged-1)
    closed: bool
    why: str  # "targets met", "max_replicates", "no random input", "" while open
    next_limit: int  # replicates it needs stored before its next judgement (= judged when closed)
    p_fail_halfwidth: float = math.nan
    mean_halfwidths: dict[str, float] = field(default_factory=dict)
    claim: str = ""  # "shown", "refuted" or "open": its first crossing, kept once made
    failures: int = 0  # failed runs among the replicates judged
    random: bool = True  # False: a case with no random input, run once


class Judgement(NamedTuple):
    """The targets' measures at one look, and whether they all hold."""

    met: bool
    p_fail_halfwidth: float
    mean_halfwidths: dict[str, float]
    claim: str
    failures: int


def judge(rows: pd.DataFrame, failed: np.ndarray, spec: Spec, claimed: str) -> Judgement:
    """The targets on these rows (one case's replicates 0..n-1, n a look of the design; ``failed``
    says which failed a requirement). ``claimed`` is the claim's verdict at an earlier look: a
    crossing is final, so that the claim's error is that of its design alone. A metric whose values
    are all the same has no interval (``mean_interval``): its half-width is infinite, never met."""
    st = spec.stopping
    n = len(rows)
    fails = int(failed.sum())
    p_half = float(clopper_pearson_halfwidths(n)[fails])
    ok = rows[rows["status"] == "ok"]
    halves = {}
    for metric, _ in st.mean_halfwidth:
        mean, mlo, mhi = mean_interval(ok[metric].to_numpy(float))
        halves[metric] = (mhi - mlo) / 2 if math.isfinite(mlo) else math.inf
    met = all(halves[m] <= target for m, target in st.mean_halfwidth)
    if st.p_fail_halfwidth is not None:
        met &= p_half <= st.p_fail_halfwidth
    claim = "" if not st.claim else claimed if claimed in ("shown", "refuted") else claim_verdict(st, n, fails)
    met &= claim != "open"
    return Judgement(met, p_half, halves, claim, fails)


def claim_verdict(st: Stopping, n: int, fails: int) -> str:
    """"shown", "refuted" or "open": the claim's group-sequential boundaries at look n."""
    design = claim_design(st.batch, st.max_replicates, *st.claim)
    k = look_sizes(st.batch, st.max_replicates).index(n)
    return "shown" if fails <= design.lower[k] else "refuted" if fails >= design.upper[k] else "open"


@lru_cache(maxsize=16)
def rule_design(st: Stopping) -> Design | None:
    """Where the whole rule stops a case, as failure counts per look, or None when no binomial
    computation of one count per look covers it: a mean half-width target (the rule then depends
    on the metrics' values), or a claim with a P(fail) half-width (the claim's first crossing is
    kept while the half-width is awaited, so the stop depends on the path)."""
    if st.mean_halfwidth or (st.claim and st.p_fail_halfwidth is not None):
        return None
    looks = look_sizes(st.batch, st.max_replicates)
    if st.claim:
        return claim_design(st.batch, st.max_replicates, *st.claim)
    return stopping_design(looks, [clopper_pearson_halfwidths(n) <= st.p_fail_halfwidth for n in looks])


@dataclass(frozen=True)
class Estimate:
    """P(fail) of a case with its 95% interval, and how the interval was made."""

    p_fail: float
    lo: float
    hi: float
    success_lower_95: float  # one-sided 95% lower bound on success
    how: str


def no_exact_bound(st: Stopping, state: CaseState) -> str:
    """Why a case has no exact sequential bound: it is open, or more than its failure count chose its stop."""
    if not state.closed:
        return "the case is still open"
    if st.mean_halfwidth:
        return "a mean half-width target chose when to stop"
    return "the claim's crossing and the P(fail) half-width chose when to stop"


def estimate(st: Stopping, state: CaseState) -> Estimate:
    """P(fail) and its interval: exact for the sequential design (stagewise ordering) when the
    rule depends on one failure count per look and the case has stopped; else the fixed-n
    Clopper-Pearson interval, which says that the data chose its n. A case with no random input
    is one experiment: its outcome, no interval."""
    n, f = state.judged, state.failures
    if not state.random:
        return Estimate(f / n, math.nan, math.nan, math.nan, "one experiment (no random input): no interval")
    if n == 0:
        return Estimate(math.nan, math.nan, math.nan, math.nan, "no replicates judged yet")
    design = rule_design(st)
    if state.closed and design is not None:
        k = design.looks.index(n)
        lo, hi = interval(design, k, f)
        return Estimate(f / n, lo, hi, 1.0 - interval(design, k, f, sided="upper")[1],
                        "exact for the sequential design (stagewise ordering)")
    p, lo, hi = proportion_interval(f, n)
    why = no_exact_bound(st, state)
    return Estimate(p, lo, hi, success_lower_bound(f, n),
                    f"fixed-n Clopper-Pearson on a sample whose size the data chose ({why}): it may hold P(fail) "
                    "less often than 95%")


def success_bound(st: Stopping, state: CaseState, confidence: float, upper: bool = False) -> float:
    """The one-sided lower (or ``upper``) bound on success at ``confidence`` after a closed case,
    exact for the sequential design; NaN when no binomial computation covers the rule or the case
    is open."""
    if not state.closed or not state.random or rule_design(st) is None:
        return math.nan
    bounds = success_bounds(st, state, confidence)
    return bounds.upper if upper else bounds.lower


class SuccessBounds(NamedTuple):
    """One-sided lower and upper bounds on a case's success probability, each at the confidence
    asked, and how they were made (``exact``: the design's own; ``conservative``: a union over looks)."""

    lower: float
    upper: float
    kind: str
    how: str


def success_bounds(st: Stopping, state: CaseState, confidence: float) -> SuccessBounds:
    """What a [stopping] case's failures bound its success probability by, at ``confidence``: exact
    for the sequential design (stagewise ordering) when the rule depends on one failure count per
    look and the case has stopped; otherwise each bound is Clopper-Pearson's at 1 - (1 - confidence)
    / K over the K looks (Bonferroni), which holds whatever chose the look it rests on, where the
    fixed-n bound would not."""
    n, f = state.judged, state.failures
    design = rule_design(st)
    if state.closed and design is not None:
        k = design.looks.index(n)
        lower = 1.0 - interval(design, k, f, confidence, sided="upper")[1]
        upper = 1.0 - interval(design, k, f, 2.0 * confidence - 1.0)[0]  # one tail of a two-sided interval
        return SuccessBounds(lower, upper, "exact",
                             "the sequential design's exact one-sided bound (stagewise ordering)")
    looks = len(look_sizes(st.batch, st.max_replicates))
    level = 1.0 - (1.0 - confidence) / looks
    why = no_exact_bound(st, state)
    return SuccessBounds(success_lower_bound(f, n, level), success_upper_bound(f, n, level), "conservative",
                         f"Clopper-Pearson at {level:.6g}, Bonferroni over the design's {looks} looks ({why}: no "
                         "exact sequential bound)")


def design_figures(st: Stopping) -> dict[str, float]:
    """The design's exact figures at a true reliability of exactly the claimed one: P(shown)
    (``error_rate``) and P(refuted), whatever the other targets (a crossing is final), and the
    expected runs per case when the rule depends on one failure count per look."""
    out = {"error_rate": math.nan, "refute_error_rate": math.nan, "expected_runs": math.nan}
    if st.claim:
        oc = operating(claim_design(st.batch, st.max_replicates, *st.claim), 1.0 - st.claim[0])
        out |= {"error_rate": oc.p_lower, "refute_error_rate": oc.p_upper}
        design = rule_design(st)
        if design is not None:
            out["expected_runs"] = operating(design, 1.0 - st.claim[0]).expected_runs
    return out


def case_states(spec: Spec, rows: pd.DataFrame) -> dict[str, CaseState]:
    """The state of every case of a [stopping] spec, from its stored rows (case_id, replicate,
    status and the metrics; one row per run)."""
    st = spec.stopping
    by_case = {k: g.set_index("replicate").sort_index() for k, g in rows.groupby("case_id")}
    out = {}
    for case in cases(spec):
        stored = by_case.get(case.case_id)
        have = set() if stored is None else set(stored.index)
        failed = None if stored is None else fails_requirements(stored, spec.requirements)
        if not case.random:  # one experiment, run once
            done = 0 in have
            out[case.case_id] = CaseState(case.case_id, int(done), done, "no random input" if done else "", 1,
                                          failures=int(failed.loc[0]) if done else 0, random=False)
            continue
        state = CaseState(case.case_id, 0, False, "", min(st.batch, st.max_replicates))
        while not state.closed and set(range(state.next_limit)) <= have:
            b = state.next_limit
            j = judge(stored.loc[range(b)], failed.loc[range(b)].to_numpy(), spec, state.claim)
            closed = j.met or b >= st.max_replicates
            state = CaseState(case.case_id, b, closed, "targets met" if j.met else "max_replicates" if closed else "",
                              b if closed else min(b + st.batch, st.max_replicates), j.p_fail_halfwidth,
                              j.mean_halfwidths, j.claim, j.failures)
        out[case.case_id] = state
    return out


def limits(states: dict[str, CaseState]) -> dict[str, int]:
    """Replicates per case that the next round must have stored."""
    return {k: s.next_limit for k, s in states.items()}


def judged(states: dict[str, CaseState]) -> dict[str, int]:
    """Replicates per case that the decisions so far rest on (what the analysis reads)."""
    return {k: s.judged for k, s in states.items()}


def run_ids_within(spec: Spec, per_case: dict[str, int]) -> set[str]:
    """The ids of each case's first replicates (``per_case``: case id -> how many)."""
    return {r.run_id for r in expand(spec, per_case)}
