"""``[rare_event] method = "subset"``: independent subset simulations of a case, whose spread is
the interval.

Each replication is OpenTURNS' ``SubsetSampling`` (Au and Beck) over the dispersions' joint
distribution, seeded on its own, each of its blocks of points (one point per Markov chain,
samples_per_level x p0 of them) flown as one batch of ordinary runs; a level is 1 / p0 batches.

OpenTURNS' coefficient of variation adds the levels' variances as if the levels were
independent, with a factor for the correlation along each level's chains estimated from
that one run. The levels are not independent (each grows from the last one's failures, at
thresholds the data chose), and a failure set of separate regions keeps the share of chains
the first level happened to give each: over repeated studies its 95% interval held the truth
71% of the time (issue 18). Replications are independent by construction, so their spread
measures all of it.

The estimate is the mean of the replications' estimates. A subset estimate is a product of
level estimates, so its logarithm is a sum and near normal: the interval is lognormal, its
spread taken from the logarithms of the estimates (steadier than their plain spread, which a
single large estimate dominates), with Student's t on replications - 1 degrees of freedom.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from pipeline.expand.points import Evaluate, case_seed, point_run
from pipeline.expand.rare_event import LimitState, RareResult, event_threshold, limit_value, threshold_event
from pipeline.expand.cases import Case, replicate_seed
from pipeline.inference.rare_coverage import approximate
from pipeline.spec.joint import openturns_distribution
from pipeline.spec.study import Spec


@dataclass(frozen=True)
class Replication:
    """One subset simulation of a case: its estimate (NaN when it did not reach the failure set),
    the levels it flew, their thresholds, and why it stopped short."""

    p_fail: float
    levels: int
    thresholds: list[float]
    short: str = ""  # "" when it reached the failure set
    below_floor: bool = False  # it stopped short because its estimate fell below p0^max_levels


def subset(spec: Spec, case: Case, evaluate: Evaluate) -> RareResult:
    """The case's estimate from spec.rare_event.replications independent subset simulations."""
    r = spec.rare_event
    reps = [replication(spec, case, evaluate, j) for j in range(r.replications)]
    levels, thresholds = max(x.levels for x in reps), [x.thresholds for x in reps]
    n_runs = sum(x.levels for x in reps) * r.samples_per_level
    short = [x.short for x in reps if x.short]
    if short:
        floor = r.p0 ** r.max_levels
        below = all(x.below_floor for x in reps)  # every one ran out of levels before the failure set
        note = (f"{len(short)} of {len(reps)} replications stopped short of the failure set "
                f"({'; '.join(sorted(set(short)))}): no estimate" +
                (f"; their levels fell below p0^max_levels = {floor:g} first, which is where they stopped, "
                 "no confidence bound on P(fail)" if below else ""))
        return RareResult(math.nan, math.nan, levels, thresholds, n_runs, math.nan, math.nan, note, len(reps),
                          "none: no estimate")
    p, cov, lo, hi = combined([x.p_fail for x in reps])
    return RareResult(p, cov, levels, thresholds, n_runs, lo, hi, "", len(reps), approximate(
        "subset", f"lognormal over {len(reps)} independent replications (Student t, {len(reps) - 1} dof)"))


def combined(estimates: list[float]) -> tuple[float, float, float, float]:
    """The mean of independent subset estimates, its coefficient of variation (from the spread of
    their logarithms) and its 95% lognormal interval with Student's t."""
    p = np.asarray(estimates, float)
    k = len(p)
    cov = math.sqrt(math.expm1(np.log(p).var(ddof=1)) / k)
    half = stats.t.ppf(0.975, k - 1) * math.sqrt(math.log1p(cov ** 2))
    mean = float(p.mean())
    return mean, cov, mean * math.exp(-half), min(1.0, mean * math.exp(half))


def replication(spec: Spec, case: Case, evaluate: Evaluate, j: int) -> Replication:
    """Replication j of the case's subset simulation (OpenTURNS, seeded from the study seed and
    j); its runs are replicates j x replication_runs onwards, every block an evaluated batch."""
    import openturns as ot

    r = spec.rare_event
    chains = round(r.samples_per_level * r.p0)
    blocks = r.samples_per_level // chains
    first = j * r.replication_runs
    count = {"runs": 0, "calls": 0}
    above, threshold = event_threshold(r)
    # level -> whether each of its runs is in the failure set. SubsetSampling flies a last level
    # without recording it when every chain's state lies beyond the threshold it compares them
    # with: the failure threshold when some of that level's runs are in the failure set (the
    # levels reached it, and the estimate stands), a plateau's when none are (they stalled)
    failed: dict[int, list[bool]] = {}

    def batch(X: np.ndarray) -> list[list[float]]:
        k, level = first + count["runs"], count["calls"] // blocks
        runs = [point_run(spec, case, x, k + i, level, replicate_seed(spec.seed, k + i)) for i, x in enumerate(X)]
        count["runs"] += len(runs)
        count["calls"] += 1
        values = [limit_value(row, r.conditions) for row in evaluate(runs)]
        failed.setdefault(level, []).extend(v > threshold if above else v < threshold for v in values)
        return [[v] for v in values]

    limit = LimitState(batch)
    ot.RandomGenerator.SetSeed(case_seed(spec, case, j))
    algo = ot.SubsetSampling(threshold_event(spec, limit, openturns_distribution(spec.dispersions, spec.correlations)))
    algo.setConditionalProbability(r.p0)
    algo.setBlockSize(chains)
    algo.setMaximumOuterSampling(blocks)
    algo.setMinimumProbability(r.p0 ** r.max_levels)  # it stops after max_levels levels past the first
    try:
        algo.run()
    except Exception:
        limit.reraise()
        if not ended_after_a_level(algo):
            raise
    thresholds = list(algo.getThresholdPerStep())
    levels = count["calls"] // blocks
    beyond = thresholds and (thresholds[-1] >= threshold if above else thresholds[-1] <= threshold)
    unrecorded = len(thresholds) < levels and any(failed[levels - 1])
    if not (beyond or unrecorded):
        below = algo.getProbabilityEstimatePerStep()[-1] < algo.getMinimumProbability()
        why = ("its levels' estimate fell below p0^max_levels first" if below
               else "its chains stalled below the failure threshold: raise samples_per_level")
        return Replication(math.nan, levels, thresholds, why, below)
    return Replication(float(algo.getProbabilityEstimatePerStep()[-1]), levels,
                       thresholds if beyond else thresholds + [threshold])


def ended_after_a_level(algo) -> bool:
    """True when SubsetSampling raised with its levels done (their estimates are in its state):
    the estimate fell below the minimum probability (max_levels reached), or its own variance
    came out negative (its chain correlation factor below -1), which it refuses to return."""
    p, cov = algo.getProbabilityEstimatePerStep(), algo.getCoefficientOfVariationPerStep()
    return len(p) > 0 and (p[-1] < algo.getMinimumProbability() or math.isnan(cov[-1]))
