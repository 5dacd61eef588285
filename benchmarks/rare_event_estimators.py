"""Why the rare-event intervals are made the way they are (docs/choices.md, "Rare events and worst
cases"), on closed forms through OpenTURNS alone (no flights), run by hand:

    python benchmarks/rare_event_estimators.py [REPEATS]     (default 1000; a few minutes)

The limit state is that of tests/test_adaptive.py: a mass scale s ~ N(mean, 0.05) fails when
s - 1 > d (one-sided, mean 1) or |s - 1| > d (two-sided, mean 1.01: heavy fails 5 times as
often as light), P(fail) = 1e-4 either way. Printed, over REPEATS runs of each estimator:
1. SubsetSampling alone: the spread of its estimates beside the coefficient of variation it
   reports, and how often the lognormal interval on the latter holds the truth;
2. K independent replications of it: how often the Student t interval holds the truth when
   the spread is taken from the estimates themselves, and when from their logarithms (what
   pipeline/expand/subset.py does), and each replication's bias, by runs per level;
3. NAIS and cross-entropy importance sampling: reported against empirical coefficient of
   variation, and coverage;
4. MultiFORM on two two-sided limit states (1e-4 and 2.6e-4): the design points it finds with
   several tolerances on the point and on the limit state, the pipeline's last.
"""

from __future__ import annotations

import sys

import numpy as np
import openturns as ot
from scipy import optimize, stats

from pipeline.expand.importance import FIRST_STEP, LIMIT_TOLERANCE, POINT_TOLERANCE
from pipeline.expand.subset import combined

SIGMA, P = 0.05, 1e-4
ot.Log.Show(ot.Log.NONE)


def event(two_sided: bool, p: float = P):
    """The failure event s - 1 > d or |s - 1| > d with P(fail) = p."""
    mean = 1.01 if two_sided else 1.0
    tails = lambda d: stats.norm.sf((d - (mean - 1)) / SIGMA) + two_sided * stats.norm.sf((d + (mean - 1)) / SIGMA)
    d = optimize.brentq(lambda d: tails(d) - p, 0.01, 1.0)
    g = ot.SymbolicFunction(["s"], ["abs(s - 1)" if two_sided else "s - 1"])
    return ot.ThresholdEvent(ot.CompositeRandomVector(g, ot.RandomVector(ot.Normal(mean, SIGMA))), ot.Greater(), d)


def subset_runs(ev, n: int, repeats: int) -> np.ndarray:
    """(estimate, reported coefficient of variation) of ``repeats`` SubsetSampling runs of n per level."""
    out = []
    for seed in range(repeats):
        ot.RandomGenerator.SetSeed(seed + 1)
        algo = ot.SubsetSampling(ev)
        algo.setConditionalProbability(0.1)
        algo.setBlockSize(n // 10)
        algo.setMaximumOuterSampling(10)
        try:
            algo.run()
        except TypeError:  # its variance came out negative: the estimate is in its state (subset.py)
            pass
        out.append((algo.getProbabilityEstimatePerStep()[-1], algo.getCoefficientOfVariationPerStep()[-1]))
    return np.array(out)


def holds(lo: np.ndarray, hi: np.ndarray) -> float:
    """The share of intervals that hold the truth."""
    return float(np.mean((lo <= P) & (P <= hi)))


def subset_alone(runs: np.ndarray) -> str:
    """OpenTURNS' own coefficient of variation against the spread, and its lognormal interval."""
    p, cov = runs[:, 0], runs[:, 1]
    s = np.sqrt(np.log1p(cov ** 2))
    return (f"spread {p.std() / p.mean():.3f}, reported {np.nanmean(cov):.3f} on average, lognormal interval "
            f"holds the truth {holds(p * np.exp(-1.96 * s), p * np.exp(1.96 * s)):.0%}")


def replications(runs: np.ndarray, k: int) -> str:
    """Coverage of the t interval over k replications: spread of the estimates, of their logarithms."""
    groups = runs[: len(runs) // k * k, 0].reshape(-1, k)
    m, sd = groups.mean(1), groups.std(1, ddof=1)
    t = stats.t.ppf(0.975, k - 1) * sd / np.sqrt(k)
    logs = np.array([combined(list(g))[2:] for g in groups])
    return f"K={k}: plain spread {holds(m - t, m + t):.0%}, logarithms {holds(logs[:, 0], logs[:, 1]):.0%}"


def adaptive_importance(ev, name: str, repeats: int) -> str:
    """NAIS or standard-space cross-entropy importance sampling, 1000 per step."""
    out, failed = [], 0
    for seed in range(repeats):
        ot.RandomGenerator.SetSeed(seed + 1)
        algo = (ot.NAIS(ot.StandardEvent(ev), 0.1) if name == "NAIS"
                else ot.StandardSpaceCrossEntropyImportanceSampling(ev, 0.1))
        algo.setBlockSize(100)
        algo.setMaximumOuterSampling(10)
        try:
            algo.run()
        except (RuntimeError, TypeError):  # cross-entropy: "sumPdfCritic is equal to zero", "sigma=0"
            failed += 1
            continue
        r = algo.getResult()
        ci = r.getProbabilityDistribution().computeBilateralConfidenceInterval(0.95)
        out.append((r.getProbabilityEstimate(), r.getCoefficientOfVariation(), ci.getLowerBound()[0],
                    ci.getUpperBound()[0]))
    e = np.array(out)
    return (f"{name}: spread {e[:, 0].std() / e[:, 0].mean():.3f}, reported {e[:, 1].mean():.3f} on average, "
            f"interval holds the truth {holds(e[:, 2], e[:, 3]):.0%}, {failed} of {repeats} runs raised")


def multiform(ev, point: float, limit: float) -> str:
    """The design points MultiFORM finds with these Cobyla tolerances (point; limit state, relative)."""
    solver = ot.Cobyla()
    solver.setStartingPoint([1.01])
    solver.setMaximumCallsNumber(200)
    solver.setCheckStatus(False)
    solver.setRhoBeg(FIRST_STEP)
    for tolerance in (solver.setMaximumAbsoluteError, solver.setMaximumRelativeError, solver.setMaximumResidualError):
        tolerance(point)
    solver.setMaximumConstraintError(limit * ev.getThreshold())
    multi = ot.MultiFORM(solver, ev)
    try:
        multi.run()
    except TypeError:  # the FORM probability of two exactly opposite design points (importance.py)
        pass
    found = [f"{f.getPhysicalSpaceDesignPoint()[0]:.4f}" for f in multi.getResult().getFORMResultCollection()]
    return f"tolerance {point:g} on the point, {limit:g} x threshold on the limit state: design points {found}"


def main(repeats: int = 1000) -> None:
    """Print the four comparisons."""
    for two_sided in (False, True):
        ev = event(two_sided)
        print(f"{'two' if two_sided else 'one'}-sided tail of 1e-4")
        for n in (200, 300, 500, 1000):
            runs = subset_runs(ev, n, repeats)
            print(f"  subset, {n} per level: bias {runs[:, 0].mean() / P - 1:+.1%}; alone: {subset_alone(runs)}; "
                  + "; ".join(replications(runs, k) for k in (3, 4, 8)))
        for name in ("NAIS", "cross-entropy"):
            print("  " + adaptive_importance(ev, name, repeats // 4))
    for p in (1e-4, 2.6e-4):
        two = event(True, p)
        t = two.getThreshold()
        for point, limit in ((1e-5, 1e-5 / t), (1e-4, 1e-5 / t), (POINT_TOLERANCE, LIMIT_TOLERANCE)):
            print(f"MultiFORM, two-sided {p:g} (edges {1 + t:.4f}, {1 - t:.4f}): " + multiform(two, point, limit))


if __name__ == "__main__":
    main(*map(int, sys.argv[1:2]))
