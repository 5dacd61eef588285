"""Designs whose next runs depend on the last ones' results: rare events and worst cases.

- ``[rare_event] method = "subset"``: OpenTURNS' ``SubsetSampling`` (Au and
  Beck) over the dispersions' joint distribution (their marginals and the
  Gaussian copula of ``[[correlation]]``), each of its blocks of points flown
  as one batch of ordinary runs. A block holds one point per Markov chain
  (samples_per_level x p0), so a level is 1 / p0 batches.
- ``[worst_case]``: the box's vertices first when there are few enough, then
  ``scipy.optimize.differential_evolution`` with one batch per generation;
  a point that is no possible vehicle is an error row, never the worst.

Both algorithms are seeded from the study seed and replayed from the start
whenever they are run: an ``Evaluate`` callback answers each batch from the
store and flies only the runs it lacks. The same requests come back in the
same order, so an interrupted study resumes where it stopped and any worker
count gives the same runs and the same estimate. A subset run's noise comes
from its own seed (the estimate covers the noise); a worst-case search holds
the noise fixed (replicate 0's seed), so that it searches the plant alone.
"""

from __future__ import annotations

import itertools
import math
import zlib
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy import optimize, stats

from pipeline.expand.run import Run
from pipeline.expand.runs import Case, digest, replicate_seed
from pipeline.sim.params import ParamError
from pipeline.spec.designs import correlation_matrix
from pipeline.spec.dispersions import as_parameters
from pipeline.spec.load import Spec

Evaluate = Callable[[list[Run]], list[dict]]  # runs -> their stored rows (status and metrics)
BIG = 1e300  # a failed run's limit-state value: far on the failure side


class Incomplete(Exception):
    """A replay reached runs the store does not hold yet."""

    def __init__(self, runs: list[Run]) -> None:
        super().__init__(f"{len(runs)} runs not stored yet")
        self.runs = runs


@dataclass
class SubsetResult:
    """Subset simulation's estimate for one case."""

    p_fail: float
    cov: float
    levels: int
    thresholds: list[float]
    n_runs: int
    ci_lo: float = math.nan
    ci_hi: float = math.nan


@dataclass
class WorstResult:
    """The worst run a search found for one case."""

    value: float
    run: Run
    row: dict
    n_runs: int
    evaluated: list[tuple[Run, float]] = field(default_factory=list)


def point_run(spec: Spec, case: Case, x: np.ndarray, k: int, level: int, seed: int) -> Run:
    """Evaluation k of a case at dispersion values x (the draw's columns), as a stored run; a point
    beyond the box the spec loader checked (a normal's far tail) is an error row, hence a failure."""
    try:
        params = case.params.replace(**as_parameters(np.asarray(x, float), spec.dispersions), seed=seed)
    except ParamError as err:
        problem = f"impossible vehicle at the design's point: {err}"
        identity = {"case": case.case_id, "seed": seed, "x": [float(v) for v in x]}
        return Run(digest(identity, 16), case.case_id, case.values, k, None, problem, keep_trace=False,
                   random=True, level=level)
    return Run(digest(params.identity(), 16), case.case_id, case.values, k, params, "", keep_trace=False,
               random=True, level=level)


def case_seed(spec: Spec, case: Case) -> int:
    """The seed of a case's algorithm (OpenTURNS, differential evolution), from the study seed."""
    ss = np.random.SeedSequence(spec.seed, spawn_key=(zlib.crc32(case.case_id.encode()), 3))
    return int(ss.generate_state(1, np.uint32)[0])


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


def subset(spec: Spec, case: Case, evaluate: Evaluate) -> SubsetResult:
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
    d = sum(disp.width for disp in spec.dispersions)
    model = ot.PythonFunction(d, 1, func_sample=batch)
    output = ot.CompositeRandomVector(model, ot.RandomVector(joint_distribution(spec)))
    above, threshold = event_threshold(r)
    event = ot.ThresholdEvent(output, ot.Greater() if above else ot.Less(), threshold)
    algo = ot.SubsetSampling(event)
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
        # max_levels levels did not reach the failure set: p_fail is below p0^max_levels
        return SubsetResult(math.nan, math.nan, r.max_levels, [], count["runs"], 0.0, floor)
    res = algo.getResult()
    thresholds = list(algo.getThresholdPerStep())
    if not thresholds or (thresholds[-1] < threshold if above else thresholds[-1] > threshold):
        # the levels stalled short of the failure set (a bounded metric): no run reached it
        return SubsetResult(math.nan, math.nan, algo.getStepsNumber(), thresholds, count["runs"], 0.0, floor)
    out = SubsetResult(res.getProbabilityEstimate(), res.getCoefficientOfVariation(), algo.getStepsNumber(),
                       thresholds, count["runs"])
    out.ci_lo, out.ci_hi = subset_interval(out, r.samples_per_level)
    return out


def subset_interval(res: SubsetResult, n: int) -> tuple[float, float]:
    """95% interval: exact binomial when one level sufficed (plain Monte Carlo), else lognormal
    with the estimate's coefficient of variation."""
    if res.levels <= 1:
        k = round(res.p_fail * n)
        ci = stats.binomtest(k, n).proportion_ci(0.95, method="exact")
        return float(ci.low), float(ci.high)
    s = math.sqrt(math.log(1.0 + res.cov ** 2))
    return res.p_fail * math.exp(-1.96 * s), res.p_fail * math.exp(1.96 * s)


def search_box(spec: Spec) -> list[tuple[float, float]]:
    """The box a worst-case search spans: bounds of uniform and truncated dispersions, normal +- 3 sigma."""
    out = []
    for d in spec.dispersions:
        a = dict(d.args)
        lo, hi = (a["mean"] - 3 * a["std"], a["mean"] + 3 * a["std"]) if d.dist == "normal" else (a["low"], a["high"])
        out += [(lo, hi)] * d.width
    return out


def worst(spec: Spec, case: Case, evaluate: Evaluate) -> WorstResult:
    """The box's vertices (when 2^d <= budget / 3), then differential evolution for the rest of
    the budget; the worst run found."""
    w = spec.worst_case
    bounds = search_box(spec)
    d = len(bounds)
    seed = replicate_seed(spec.seed, 0)
    evaluated: list[tuple[Run, dict]] = []

    def flown(X: np.ndarray) -> np.ndarray:
        level = len({r.level for r, _ in evaluated})
        runs = [point_run(spec, case, x, len(evaluated) + i, level, seed) for i, x in enumerate(X)]
        rows = evaluate(runs)
        evaluated.extend(zip(runs, rows))
        return np.array([objective(w, row) for row in rows])

    if 2 ** d <= w.budget // 3:
        flown(np.array(list(itertools.product(*bounds))))
    left = w.budget - len(evaluated)
    pop = max(5, min(15 * d, left // 4))
    generations = max(0, left // pop - 1)
    if left >= pop:
        init = stats.qmc.LatinHypercube(d, seed=np.random.default_rng(case_seed(spec, case))).random(pop)
        init = stats.qmc.scale(init, [b[0] for b in bounds], [b[1] for b in bounds])
        optimize.differential_evolution(
            lambda x: 0.0, bounds, init=init, maxiter=generations, seed=case_seed(spec, case), polish=False,
            updating="deferred", tol=0.0, atol=0.0, workers=lambda f, xs: list(flown(np.array(list(xs)))))
    scores = [objective(w, row) for _, row in evaluated]
    i = int(np.argmin(scores))
    run, row = evaluated[i]
    return WorstResult(float(row[w.metric]), run, row, len(evaluated),
                       [(r, float(rw[w.metric])) for r, rw in evaluated])


def objective(w, row: dict) -> float:
    """What the search minimises: the metric (negated to maximise); a run that diverged is worse
    than any that ended ok, and an impossible vehicle (an error row) is never the worst."""
    if row["status"] == "error":
        return 1e18
    value = (-1.0 if w.maximize else 1.0) * float(row[w.metric])
    return value - (1e9 if row["status"] != "ok" else 0.0)


def replay(spec: Spec, case: Case, evaluate: Evaluate):
    """The case's algorithm (subset simulation or worst-case search) against ``evaluate``."""
    return subset(spec, case, evaluate) if spec.rare_event else worst(spec, case, evaluate)


def lookup(stored: dict[str, dict]) -> Evaluate:
    """An evaluator that answers from stored rows only (raises Incomplete at the first gap)."""
    def evaluate(runs: list[Run]) -> list[dict]:
        missing = [r for r in runs if r.run_id not in stored]
        if missing:
            raise Incomplete(missing)
        return [stored[r.run_id] for r in runs]
    return evaluate


@dataclass
class Progress:
    """A study's adaptive design replayed against its stored rows."""

    asked: dict[str, Run]  # every run the algorithms asked for so far, by id
    next_runs: list[Run]  # the batches they wait for (empty when every case is done)
    results: dict[str, object]  # case id -> SubsetResult or WorstResult, for the cases done


def progress(spec: Spec, stored: dict[str, dict]) -> Progress:
    """Replay every case against the stored rows (run id -> row), flying nothing."""
    from pipeline.expand.runs import cases

    asked: dict[str, Run] = {}
    base = lookup(stored)

    def evaluate(runs: list[Run]) -> list[dict]:
        asked.update((r.run_id, r) for r in runs)
        return base(runs)

    out = Progress(asked, [], {})
    for case in cases(spec):
        try:
            out.results[case.case_id] = replay(spec, case, evaluate)
        except Incomplete as gap:
            out.next_runs += gap.runs
    return out


def stored_rows(rows) -> dict[str, dict]:
    """Rows of a DataFrame by run id (status and metrics: what an evaluation needs)."""
    return {r["run_id"]: r for r in rows.to_dict("records")}
