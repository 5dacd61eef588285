"""Sequential claims keep their word: the error over the whole sequence of looks, computed exactly.

The verdicts come from the code under test (``claim_verdict``, looked at as a black box
at every look and failure count); the error rates from an independent recursion over
failure counts written here (numpy's convolution with scipy's binomial pmf).
"""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pipeline.inference.intervals import success_lower_bound, success_upper_bound
from pipeline.inference.intervals import clopper_pearson_halfwidths
from pipeline.inference.sequential import claim_design, interval, look_sizes, operating, stopping_design
from pipeline.expand.stopping import CaseState, claim_verdict, estimate, judge, rule_design
from pipeline.spec.study import Stopping

DESIGNS = [(50, 3000, 0.99, 0.95), (10, 300, 0.8, 0.95), (25, 500, 0.9, 0.9), (1, 200, 0.95, 0.95),
           (100, 5000, 0.999, 0.95), (7, 100, 0.7, 0.99)]


def verdicts(batch: int, top: int, reliability: float, confidence: float) -> list[tuple[int, np.ndarray]]:
    """Per look: its run count and the code's verdict for every failure count 0..n."""
    st = Stopping(batch, top, None, (), (reliability, confidence))
    return [(n, np.array([claim_verdict(st, n, f) for f in range(n + 1)])) for n in look_sizes(batch, top)]


def first_crossing(table: list[tuple[int, np.ndarray]], p: float) -> dict[str, float]:
    """P(each verdict first reached) and the expected runs: the failure-count distribution carried
    from look to look (numpy's convolution with scipy's binomial pmf), absorbed where the verdict
    is not "open" (at the last look, everything)."""
    dist, prev = np.array([1.0]), 0
    out = {"shown": 0.0, "refuted": 0.0, "open": 0.0, "runs": 0.0}
    for i, (n, verdict) in enumerate(table):
        dist, prev = np.convolve(dist, stats.binom.pmf(np.arange(n - prev + 1), n - prev, p)), n
        last = i == len(table) - 1
        for v in ("shown", "refuted", "open"):
            mass = dist[(verdict == v) if v != "open" or last else np.zeros(n + 1, bool)].sum()
            out[v] += mass
            out["runs"] += mass * n
        dist = np.where(verdict == "open", dist, 0.0)
    return out


def naive(batch: int, top: int, reliability: float, confidence: float) -> list[tuple[int, np.ndarray]]:
    """The rule this design replaced: one look's exact one-sided Clopper-Pearson bounds on success
    (scipy's beta quantiles), re-tested at every look."""
    out = []
    for n in look_sizes(batch, top):
        f = np.arange(n + 1)
        with np.errstate(invalid="ignore"):
            low = np.where(f < n, stats.beta.ppf(1 - confidence, n - f, f + 1), 0.0)
            high = np.where(f > 0, stats.beta.ppf(confidence, n - f + 1, f), 1.0)
        out.append((n, np.where(low >= reliability, "shown", np.where(high < reliability, "refuted", "open"))))
    return out


def test_the_naive_table_is_the_one_sided_exact_bound():
    table = dict(naive(10, 50, 0.8, 0.95))
    for n, f in ((10, 0), (20, 1), (50, 3), (50, 20)):
        expect = ("shown" if success_lower_bound(f, n) >= 0.8 else
                  "refuted" if success_upper_bound(f, n) < 0.8 else "open")
        assert table[n][f] == expect


@pytest.mark.parametrize("design", DESIGNS)
def test_a_claim_errs_at_most_one_minus_its_confidence_over_every_look(design):
    batch, top, reliability, confidence = design
    table = verdicts(*design)
    at_claim = first_crossing(table, 1.0 - reliability)
    alpha = 1.0 - confidence
    assert at_claim["shown"] <= alpha + 1e-12 and at_claim["refuted"] <= alpha + 1e-12
    assert at_claim["shown"] > 0.6 * alpha  # the spending is used, not wasted
    # the code's own figures (written to stopping.csv) are the same numbers
    oc = operating(claim_design(*design), 1.0 - reliability)
    assert (oc.p_lower, oc.p_upper, oc.expected_runs) == pytest.approx(
        (at_claim["shown"], at_claim["refuted"], at_claim["runs"]), rel=1e-9, abs=1e-15)


def test_the_rule_re_tested_at_every_look_erred_three_times_as_often_as_the_code_s_design():
    # studies/reliability_claim.toml's settings: the 0.18 for the naive rule (this file's
    # transcription), against the error of the code's claim design at the same settings, from the
    # code's verdicts carried through the independent recursion and from its own operating figures
    design = (50, 3000, 0.99, 0.95)
    old = first_crossing(naive(*design), 0.01)["shown"]
    new = first_crossing(verdicts(*design), 0.01)["shown"]
    assert old == pytest.approx(0.18, abs=0.005)
    assert new <= 0.05 + 1e-12 and old >= 3 * new
    assert operating(claim_design(*design), 0.01).p_lower == pytest.approx(new, rel=1e-9)


@pytest.mark.parametrize("design", [(50, 3000, 0.99, 0.95), (10, 300, 0.8, 0.95)])
def test_a_vehicle_clearly_better_than_claimed_is_still_shown_with_about_the_runs_of_one_look(design):
    # failure probability a fifth of the claimed one: shown almost always, with at most half as
    # many runs again as the rule that re-tested one look's bound (which erred 18% of the time)
    p = (1.0 - design[2]) / 5
    new, old = first_crossing(verdicts(*design), p), first_crossing(naive(*design), p)
    assert new["shown"] > 0.99 and new["runs"] <= 1.5 * old["runs"]


def test_after_a_single_look_the_sequential_interval_is_clopper_pearson():
    design = stopping_design((40,), [np.ones(41, bool)])
    for f in (0, 1, 7, 40):
        ci = stats.binomtest(f, 40).proportion_ci(0.95, method="exact")
        assert interval(design, 0, f) == pytest.approx((ci.low, ci.high), abs=1e-9)
        upper = stats.binomtest(f, 40, alternative="less").proportion_ci(0.95, method="exact").high
        assert interval(design, 0, f, sided="upper")[1] == pytest.approx(upper, abs=1e-9)


HALFWIDTH = Stopping(10, 100, 0.12, (), None)  # P(fail) half-width 0.12, looks every 10 runs


@pytest.mark.parametrize("which", ["claim", "half-width"])
@pytest.mark.parametrize("sided", ["two", "upper"])
def test_the_sequential_interval_holds_p_fail_at_its_confidence_over_the_design(which, sided):
    # every outcome (stop look, failures) of the rule, its exact probability at p, and whether
    # its interval holds p: the coverage is at least 95% at every p of the grid. The rule's stop
    # sets come from the code's run-time judgement (claim_verdict, or the half-width it judges)
    if which == "claim":
        st = Stopping(10, 100, None, (), (0.8, 0.95))
        stops = [verdict != "open" for _, verdict in verdicts(10, 100, 0.8, 0.95)]
    else:
        st = HALFWIDTH
        stops = [judged_stops(st, n) for n in look_sizes(10, 100)]
    design = rule_design(st)
    table = list(zip(design.looks, stops))
    outcomes = [(k, f, interval(design, k, f, sided=sided)) for k, (n, stop) in enumerate(table)
                for f in range(n + 1) if stop[f] or k == len(table) - 1]
    for p in np.linspace(0.01, 0.6, 60):
        prob = outcome_probabilities(table, p)
        covered = sum(prob.get((k, f), 0.0) for k, f, (lo, hi) in outcomes if lo <= p <= hi)
        assert math.fsum(prob.values()) == pytest.approx(1.0)
        assert covered >= 0.95 - 1e-9, p


def judged_stops(st: Stopping, n: int) -> np.ndarray:
    """Where the run-time judgement closes a case of rule ``st`` at look n, failure count by count."""
    rows = pd.DataFrame({"status": ["ok"] * n})  # no mean half-width target reads the metrics
    return np.array([judge(rows, np.arange(n) < f, StoppingSpec(st), "").met for f in range(n + 1)])


class StoppingSpec:
    """What ``judge`` reads of a spec: its [stopping] table."""

    def __init__(self, stopping: Stopping) -> None:
        self.stopping = stopping


def test_a_half_width_rule_stops_where_its_clopper_pearson_half_width_is_met():
    # the run-time judgement and the design's stop sets agree, count by count, with scipy's exact
    # interval half-width (binomtest) away from ties
    for n in look_sizes(10, 100):
        stops = judged_stops(HALFWIDTH, n)
        for f in range(n + 1):
            ci = stats.binomtest(f, n).proportion_ci(0.95, method="exact")
            half = (ci.high - ci.low) / 2
            if abs(half - 0.12) > 1e-9:
                assert stops[f] == (half <= 0.12), (n, f)
    design = rule_design(HALFWIDTH)
    for k, n in enumerate(design.looks[:-1]):
        f = np.arange(n + 1)
        np.testing.assert_array_equal(judged_stops(HALFWIDTH, n), (f <= design.lower[k]) | (f >= design.upper[k]))
    # its expected runs against the independent recursion, at several failure probabilities
    for p in (0.02, 0.1, 0.3):
        table = [(n, np.array(["stop" if s else "open" for s in judged_stops(HALFWIDTH, n)]))
                 for n in look_sizes(10, 100)]
        relabeled = [(n, np.where(v == "stop", "shown", "open")) for n, v in table]
        assert operating(design, p).expected_runs == pytest.approx(first_crossing(relabeled, p)["runs"], rel=1e-9)


def test_a_claims_first_crossing_is_final_so_its_error_is_its_designs():
    # a claim with a P(fail) half-width: refuted at the first look, the half-width not met; later
    # looks with no failure at all would show it, yet it stays refuted
    st = Stopping(10, 100, 0.05, (), (0.8, 0.95))
    first = judge(pd.DataFrame({"status": ["ok"] * 10}), np.arange(10) < 8, StoppingSpec(st), "")
    assert first.claim == "refuted" and not first.met
    later = judge(pd.DataFrame({"status": ["ok"] * 20}), np.zeros(20, bool), StoppingSpec(st), first.claim)
    assert claim_verdict(st, 20, 0) == "shown" and later.claim == "refuted"
    assert rule_design(st) is None  # path-dependent: no exact interval, said so
    e = estimate(st, CaseState("c", 20, True, "targets met", 20, claim="refuted", failures=8))
    assert "data chose" in e.how and "crossing" in e.how


def test_a_case_with_no_random_input_is_one_experiment_with_no_interval():
    e = estimate(Stopping(10, 100, None, (), (0.8, 0.95)),
                 CaseState("c", 1, True, "no random input", 1, claim="", failures=1, random=False))
    assert e.p_fail == 1.0 and math.isnan(e.lo) and math.isnan(e.hi) and math.isnan(e.success_lower_95)


def test_a_stop_set_that_is_not_two_tails_or_of_the_wrong_length_is_refused():
    with pytest.raises(ValueError, match="not two tails"):
        stopping_design((4,), [np.array([True, False, True, False, True])])
    with pytest.raises(ValueError, match="4 counts, not 5"):
        stopping_design((4,), [np.ones(4, bool)])
    with pytest.raises(ValueError, match="overlap"):
        claim_design(10, 100, 0.8, 0.3)


def outcome_probabilities(table: list[tuple[int, np.ndarray]], p: float) -> dict[tuple[int, int], float]:
    """P(stop at look k with f failures), carried as in first_crossing (``table``: each look's run
    count and where it stops)."""
    dist, prev, out = np.array([1.0]), 0, {}
    for k, (n, stop) in enumerate(table):
        dist, prev = np.convolve(dist, stats.binom.pmf(np.arange(n - prev + 1), n - prev, p)), n
        here = np.asarray(stop, bool) | (k == len(table) - 1)
        out |= {(k, f): float(dist[f]) for f in np.nonzero(here)[0]}
        dist = np.where(here, 0.0, dist)
    return out
