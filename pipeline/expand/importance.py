"""``[rare_event] method = "importance"``: the failure set's design points (OpenTURNS' MultiFORM),
then importance sampling from a mixture around all of them that keeps a share of the nominal
density.

Level 0, the search, within search_budget runs, the noise held fixed at replicate 0's seed so
that the limit state is a function of the plant alone: ``MultiFORM`` (Cobyla in the standard
space, from the dispersions' mean) finds the failure set's most likely point, then raises
the limit state over a ball around each point it found and searches again from that point's
mirror image, until a search lands on no new part of the limit state (or a fourth point is
found). Both sides of a mass that fails too light and too heavy are found that way. A search
that the budget cuts short gives no estimate: it cannot tell whether a region is left.

Level 1, the samples: ``samples`` runs, each with its own noise, in ten batches, drawn in the
standard space from unit normals at the design points (shared by their FORM probabilities)
and the standard normal itself (DEFENSIVE of them), and weighed by the true density
(``ImportanceSamplingExperiment``). Around a design point the weights are bounded, so the
normal interval of the weighted mean holds; the nominal share keeps the estimate unbiased
even where no search went, but a region that no search reaches is seen only through it,
too rarely for an honest interval: that is the method's limit (subset simulation has none).
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.expand.points import Evaluate, case_seed, point_run
from pipeline.expand.rare_event import (LimitState, RareResult, event_threshold, in_failure_set, limit_value,
                                        threshold_event)
from pipeline.expand.cases import Case, replicate_seed
from pipeline.inference.rare_coverage import approximate
from pipeline.spec.joint import column_names, openturns_distribution
from pipeline.spec.study import Spec

BATCHES = 10  # the samples are flown in this many batches
DEFENSIVE = 0.1  # the nominal density's share of the sampling mixture
FIRST_STEP = 2.0  # Cobyla's first step in the standard space, in standard deviations
POINT_TOLERANCE = 1e-4  # Cobyla's tolerance on the design point, in standard deviations
LIMIT_TOLERANCE = 1e-3  # how near the limit state a design point must be, relative to the threshold


class BudgetSpent(Exception):
    """The design points' search asked for more runs than search_budget."""


class Stages:
    """The runs importance sampling asks for, as OpenTURNS' limit state: the search's (level 0,
    noise fixed, at most search_budget distinct runs), then the samples' (level 1, each its own
    noise). A failed run's value is bounded during the search, whose solver models the limit
    state locally (BIG would swamp it)."""

    def __init__(self, spec: Spec, case: Case, evaluate: Evaluate) -> None:
        self.spec, self.case, self.evaluate = spec, case, evaluate
        self.level = 0
        self.asked = 0
        self.distinct: set[str] = set()  # the search may come back to a point it has flown
        self.failed = 0  # sampled runs in the failure set

    def __call__(self, X: np.ndarray) -> list[list[float]]:
        """The limit-state values of the points X, each flown as a run of the current level."""
        r, k = self.spec.rare_event, self.asked
        runs = [point_run(self.spec, self.case, x, k + i, self.level,
                          replicate_seed(self.spec.seed, 0 if self.level == 0 else k + i)) for i, x in enumerate(X)]
        if self.level == 0 and len(self.distinct | {run.run_id for run in runs}) > r.search_budget:
            raise BudgetSpent(f"search_budget = {r.search_budget} runs spent")
        self.asked += len(runs)
        self.distinct.update(run.run_id for run in runs)
        rows = self.evaluate(runs)
        values = [limit_value(row, r.conditions) for row in rows]
        if self.level == 0:
            _, threshold = event_threshold(r)
            bound = 10.0 * max(abs(threshold), 1.0)
            return [[min(max(v, threshold - bound), threshold + bound)] for v in values]
        self.failed += sum(in_failure_set(row, r) for row in rows)
        return [[v] for v in values]


def importance(spec: Spec, case: Case, evaluate: Evaluate) -> RareResult:
    """The case's estimate: design points (level 0), then the weighted samples (level 1)."""
    import openturns as ot

    r = spec.rare_event
    stages = Stages(spec, case, evaluate)
    limit = LimitState(stages)
    joint = openturns_distribution(spec.dispersions, spec.correlations)
    event = threshold_event(spec, limit, joint)
    ot.RandomGenerator.SetSeed(case_seed(spec, case))
    forms, spent = design_points(event, joint, limit, r.search_budget, event_threshold(r)[1])
    forms.sort(key=lambda f: f.getHasoferReliabilityIndex())
    names = column_names(spec.dispersions)
    points = [dict(zip(names, map(float, f.getPhysicalSpaceDesignPoint()))) for f in forms]
    betas = [float(f.getHasoferReliabilityIndex()) for f in forms]
    searched = RareResult(math.nan, math.nan, 1, [], len(stages.distinct), design_points=points, betas=betas)
    if not forms:  # a search off the limit state, or one the budget stopped before MultiFORM kept its point
        searched.note = (f"the design point search did not reach the failure set's edge in search_budget = "
                         f"{r.search_budget} runs: raise it")
        return searched
    if spent:
        searched.note = (f"the search for the failure set's regions spent search_budget = {r.search_budget} runs "
                         f"after {len(forms)} design point(s), before it could tell whether another region is left "
                         "(an estimate around some of them would be too small, its interval too tight): raise it")
        return searched
    stages.level = 1
    algo = ot.ProbabilitySimulationAlgorithm(ot.StandardEvent(event), ot.ImportanceSamplingExperiment(proposal(forms)))
    algo.setBlockSize(r.samples // BATCHES)
    algo.setMaximumOuterSampling(BATCHES)
    algo.setMaximumCoefficientOfVariation(0.0)  # all the samples, whatever the running CoV
    try:
        algo.run()
    except Exception:
        limit.reraise()
        raise
    searched.n_runs = len(stages.distinct)
    if stages.failed == 0:
        searched.note = "no sampled run reached the failure set"
        return searched
    res = algo.getResult()
    ci = res.getProbabilityDistribution().computeBilateralConfidenceInterval(0.95)
    return RareResult(res.getProbabilityEstimate(), res.getCoefficientOfVariation(), 2, [], len(stages.distinct),
                      max(0.0, ci.getLowerBound()[0]), min(1.0, ci.getUpperBound()[0]), "", r.samples,
                      approximate("importance", f"normal over {r.samples} independent weighted samples"), points, betas)


def design_points(event, joint, limit: LimitState, budget: int, threshold: float) -> tuple[list, bool]:
    """MultiFORM's design points of the event (FORM results) and whether the budget cut it short."""
    import openturns as ot

    solver = ot.Cobyla()
    solver.setStartingPoint(joint.getMean())
    solver.setMaximumCallsNumber(budget)  # the budget itself stops it sooner: the calls are shared
    solver.setCheckStatus(False)  # a solver that stops is MultiFORM's to judge
    solver.setRhoBeg(FIRST_STEP)
    for tolerance in (solver.setMaximumAbsoluteError, solver.setMaximumRelativeError, solver.setMaximumResidualError):
        tolerance(POINT_TOLERANCE)
    solver.setMaximumConstraintError(LIMIT_TOLERANCE * (abs(threshold) or 1.0))
    multi = ot.MultiFORM(solver, event)
    try:
        multi.run()
    except Exception:
        limit.reraise(BudgetSpent)
        if not (isinstance(limit.raised, BudgetSpent) or probability_failed(multi)):
            raise
    limit.reraise(BudgetSpent)  # MultiFORM ends a search whose function raised: a gap or Ctrl-C must not pass
    return list(multi.getResult().getFORMResultCollection()), isinstance(limit.raised, BudgetSpent)


def probability_failed(multi) -> bool:
    """True when MultiFORM raised after storing its design points: only the FORM probability of
    their union comes after, which fails when two limit states are exactly opposite (both sides
    of one parameter with no other say), and which the sampling does not use."""
    return len(multi.getResult().getFORMResultCollection()) >= 2


def proposal(forms: list):
    """The sampling density in the standard space: a unit normal at each design point, shared by
    their FORM probabilities, and the standard normal itself with DEFENSIVE of the weight."""
    import openturns as ot

    d = forms[0].getStandardSpaceDesignPoint().getDimension()
    p = np.array([f.getEventProbability() for f in forms])
    units = [ot.Normal(f.getStandardSpaceDesignPoint(), [1.0] * d, ot.CorrelationMatrix(d)) for f in forms]
    return ot.Mixture(units + [ot.Normal(d)], [*((1.0 - DEFENSIVE) * p / p.sum()), DEFENSIVE])
