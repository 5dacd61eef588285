"""``[rare_event]``: a small failure probability per case, by OpenTURNS.

- ``method = "subset"``: ``SubsetSampling`` (Au and Beck) over the
  dispersions' joint distribution (their marginals and the Gaussian copula of
  ``[[correlation]]``), each of its blocks of points flown as one batch of
  ordinary runs. A block holds one point per Markov chain (samples_per_level x
  p0), so a level is 1 / p0 batches.
- ``method = "importance"``: ``FORM`` finds the design point (Cobyla, noise
  held fixed at replicate 0's seed, within search_budget runs), then
  ``PostAnalyticalImportanceSampling`` draws ``samples`` runs from a unit
  normal around it in the standard space, in ten batches. One design point:
  a failure set made of separate regions (both tails of one parameter, say)
  is underestimated; subset simulation has no such limit.

A sampled run's noise comes from its own seed: the estimate covers the noise.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from pipeline.expand.points import Evaluate, case_seed, point_run
from pipeline.expand.runs import Case, replicate_seed
from pipeline.spec.designs import correlation_matrix
from pipeline.spec.load import Spec
from pipeline.store.row import AXES

BIG = 1e300  # a failed run's limit-state value: far on the failure side
IMPORTANCE_BATCHES = 10  # importance sampling flies its samples in this many batches


@dataclass
class RareResult:
    """A case's failure probability estimate; an empty p_fail says why in ``note``."""

    p_fail: float
    cov: float
    levels: int
    thresholds: list[float]
    n_runs: int
    ci_lo: float = math.nan
    ci_hi: float = math.nan
    note: str = ""
    design_point: dict[str, float] = field(default_factory=dict)  # importance sampling's centre
    beta: float = math.nan  # its distance from the origin of the standard space (Hasofer-Lind)


def joint_distribution(spec: Spec):
    """The dispersions' joint distribution in OpenTURNS: the same marginals and Gaussian copula."""
    import openturns as ot

    marginals = []
    for d in spec.dispersions:
        a = dict(d.args)
        one = (ot.Uniform(a["low"], a["high"]) if d.dist == "uniform" else ot.Normal(a["mean"], a["std"])
               if d.dist == "normal" else ot.TruncatedNormal(a["mean"], a["std"], a["low"], a["high"]))
        marginals += [one] * d.width
    joint = ot.JointDistribution(marginals)
    if spec.correlations:
        C = correlation_matrix(spec.dispersions, spec.correlations)
        R = ot.CorrelationMatrix(len(C))
        for i, j in itertools.product(range(len(C)), repeat=2):
            R[i, j] = float(C[i, j])
        joint.setCopula(ot.NormalCopula(R))
    return joint


def dimension_names(spec: Spec) -> list[str]:
    """A name per dimension of the dispersions' space (a per-axis vector's axes apart)."""
    return [n for d in spec.dispersions for n in ([f"{d.name}_{a}" for a in AXES] if d.per_axis else [d.name])]


def limit_value(row: dict, conditions: tuple[tuple[str, bool, float], ...]) -> float:
    """The value whose exceedance of the event's threshold is failure. One condition: the metric
    itself. Several: the largest relative margin, max of +-(metric - threshold) / |threshold|
    (failure above 0). A run that did not end ok is a failure."""
    (metric, above, _), = conditions[:1]
    if row["status"] != "ok":
        return BIG if above or len(conditions) > 1 else -BIG
    if len(conditions) == 1:
        return float(row[metric])
    return max((1 if up else -1) * (float(row[m]) - t) / abs(t) for m, up, t in conditions)


def in_failure_set(row: dict, r) -> bool:
    """True for a run in a [rare_event]'s failure set."""
    above, threshold = event_threshold(r)
    value = limit_value(row, r.conditions)
    return value > threshold if above else value < threshold


def event_threshold(r) -> tuple[bool, float]:
    """(failure above?, threshold) of the value ``limit_value`` gives."""
    if len(r.conditions) == 1:
        return r.conditions[0][1], r.conditions[0][2]
    return True, 0.0


def rare_event(spec: Spec, case: Case, evaluate: Evaluate) -> RareResult:
    """The case's estimate by the spec's method."""
    return importance(spec, case, evaluate) if spec.rare_event.method == "importance" else subset(spec, case, evaluate)


def threshold_event(spec: Spec, batch, joint):
    """The failure event of [rare_event] as OpenTURNS sees it: ``batch`` (points -> limit values)
    over the joint distribution, beyond the threshold."""
    import openturns as ot

    d = sum(disp.width for disp in spec.dispersions)
    output = ot.CompositeRandomVector(ot.PythonFunction(d, 1, func_sample=batch), ot.RandomVector(joint))
    above, threshold = event_threshold(spec.rare_event)
    return ot.ThresholdEvent(output, ot.Greater() if above else ot.Less(), threshold)


def subset(spec: Spec, case: Case, evaluate: Evaluate) -> RareResult:
    """Subset simulation of one case (OpenTURNS), every block of points an evaluated batch."""
    import openturns as ot

    r = spec.rare_event
    chains = round(r.samples_per_level * r.p0)
    count = {"runs": 0, "calls": 0}

    def batch(X) -> list[list[float]]:
        X = np.array(X)
        level = count["calls"] // (r.samples_per_level // chains)
        runs = [point_run(spec, case, x, count["runs"] + i, level, replicate_seed(spec.seed, count["runs"] + i))
                for i, x in enumerate(X)]
        count["runs"] += len(runs)
        count["calls"] += 1
        return [[limit_value(row, r.conditions)] for row in evaluate(runs)]

    ot.RandomGenerator.SetSeed(case_seed(spec, case))
    above, threshold = event_threshold(r)
    algo = ot.SubsetSampling(threshold_event(spec, batch, joint_distribution(spec)))
    algo.setConditionalProbability(r.p0)
    algo.setBlockSize(chains)
    algo.setMaximumOuterSampling(r.samples_per_level // chains)
    floor = r.p0 ** r.max_levels
    algo.setMinimumProbability(floor)
    try:
        algo.run()
    except RuntimeError as err:
        if "too small" not in str(err):
            raise
        return RareResult(math.nan, math.nan, r.max_levels, [], count["runs"], 0.0, floor,
                          f"{r.max_levels} levels did not reach the failure set: P(fail) < p0^max_levels")
    res = algo.getResult()
    thresholds = list(algo.getThresholdPerStep())
    if not thresholds or (thresholds[-1] < threshold if above else thresholds[-1] > threshold):
        return RareResult(math.nan, math.nan, algo.getStepsNumber(), thresholds, count["runs"], 0.0, floor,
                          "the levels stalled short of the failure set: no run reached it")
    out = RareResult(res.getProbabilityEstimate(), res.getCoefficientOfVariation(), algo.getStepsNumber(),
                     thresholds, count["runs"])
    out.ci_lo, out.ci_hi = subset_interval(out, r.samples_per_level)
    return out


def importance(spec: Spec, case: Case, evaluate: Evaluate) -> RareResult:
    """FORM's design point (level 0: noise fixed), then importance sampling around it (level 1:
    each run its own noise), every block of points an evaluated batch."""
    import openturns as ot

    r = spec.rare_event
    above, threshold = event_threshold(r)
    bound = 10.0 * max(abs(threshold), 1.0)
    stage = {"level": 0, "runs": 0, "failed": 0}
    distinct: set[str] = set()  # the search may come back to a point it has flown

    def batch(X) -> list[list[float]]:
        level, k = stage["level"], stage["runs"]
        runs = [point_run(spec, case, x, k + i, level,
                          replicate_seed(spec.seed, 0 if level == 0 else k + i)) for i, x in enumerate(np.array(X))]
        stage["runs"] += len(runs)
        distinct.update(run.run_id for run in runs)
        rows = evaluate(runs)
        values = [limit_value(row, r.conditions) for row in rows]
        if level == 0:  # the solver models the limit state locally: a failed run's BIG would swamp it
            return [[min(max(v, threshold - bound), threshold + bound)] for v in values]
        stage["failed"] += sum(in_failure_set(row, r) for row in rows)
        return [[v] for v in values]

    ot.RandomGenerator.SetSeed(case_seed(spec, case))
    joint = joint_distribution(spec)
    solver = ot.Cobyla()
    solver.setStartingPoint(joint.getMean())
    solver.setMaximumCallsNumber(r.search_budget - 1)  # FORM flies the point it found once more
    solver.setCheckStatus(False)  # a search out of budget still gives its best point
    form = ot.FORM(solver, threshold_event(spec, batch, joint))
    try:
        form.run()
    except RuntimeError as err:
        if "not on the limit state" not in str(err):
            raise
        return RareResult(math.nan, math.nan, 0, [], len(distinct), note=f"the design point search did not "
                          f"reach the failure set's edge in search_budget = {r.search_budget} runs: raise it")
    design = form.getResult()
    found = design.getOptimizationResult()
    note = "" if found.getStatus() == ot.OptimizationResult.SUCCESS else (
        f"the design point search stopped short ({found.getStatusMessage()}): the estimate stays unbiased, "
        "its coefficient of variation says how much that cost")
    centre = dict(zip(dimension_names(spec), map(float, design.getPhysicalSpaceDesignPoint())))
    stage["level"] = 1
    algo = ot.PostAnalyticalImportanceSampling(design)
    algo.setBlockSize(r.samples // IMPORTANCE_BATCHES)
    algo.setMaximumOuterSampling(IMPORTANCE_BATCHES)
    algo.setMaximumCoefficientOfVariation(0.0)  # all the samples, whatever the running CoV
    algo.run()
    beta = design.getHasoferReliabilityIndex()
    if stage["failed"] == 0:
        return RareResult(math.nan, math.nan, 1, [], len(distinct), note="no sampled run reached the failure set; "
                          + (note or "the design point is no failure"), design_point=centre, beta=beta)
    res = algo.getResult()
    ci = res.getProbabilityDistribution().computeBilateralConfidenceInterval(0.95)
    return RareResult(res.getProbabilityEstimate(), res.getCoefficientOfVariation(), 1, [], len(distinct),
                      max(0.0, ci.getLowerBound()[0]), min(1.0, ci.getUpperBound()[0]), note,
                      design_point=centre, beta=beta)


def subset_interval(res: RareResult, n: int) -> tuple[float, float]:
    """95% interval: exact binomial when one level sufficed (plain Monte Carlo), else lognormal
    with the estimate's coefficient of variation."""
    if res.levels <= 1:
        k = round(res.p_fail * n)
        ci = stats.binomtest(k, n).proportion_ci(0.95, method="exact")
        return float(ci.low), float(ci.high)
    s = math.sqrt(math.log(1.0 + res.cov ** 2))
    return res.p_fail * math.exp(-1.96 * s), res.p_fail * math.exp(1.96 * s)
