"""``[worst_case]``: the search box's vertices (``pipeline/spec/box.py``) first when there are
few enough (d <= 6), then ``scipy.optimize.differential_evolution`` with one batch per
generation (``vectorized=True, updating="deferred"``: a generation is one call). The
noise is held fixed (replicate 0's seed), so that the search explores the
plant alone; a point that is no possible vehicle is an error row with its case,
never the extreme, and a diverged run is the worst outcome whichever the goal."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

from pipeline.expand.points import Evaluate, case_seed, point_run
from pipeline.expand.run import Run
from pipeline.expand.cases import Case, replicate_seed
from pipeline.spec.box import search_box, vertex_count
from pipeline.spec.designs import FIRST_GENERATION
from pipeline.spec.study import Spec


@dataclass
class WorstResult:
    """The worst run a search found for one case."""

    value: float
    run: Run
    row: dict
    n_runs: int
    evaluated: list[tuple[Run, float]] = field(default_factory=list)


def worst(spec: Spec, case: Case, evaluate: Evaluate) -> WorstResult:
    """The box's vertices (when there are few enough: ``vertex_count``), then differential
    evolution for the rest of the budget; the worst run found."""
    w = spec.worst_case
    bounds = search_box(spec.dispersions)
    d = len(bounds)
    seed = replicate_seed(spec.seed, 0)
    evaluated: list[tuple[Run, dict]] = []

    def flown(X: np.ndarray) -> np.ndarray:
        level = len({r.level for r, _ in evaluated})
        runs = [point_run(spec, case, x, len(evaluated) + i, level, seed) for i, x in enumerate(X)]
        rows = evaluate(runs)
        evaluated.extend(zip(runs, rows))
        return np.array([objective(w, row) for row in rows])

    if vertex_count(d):
        flown(np.array(list(itertools.product(*bounds))))
    left = w.budget - len(evaluated)
    pop = max(FIRST_GENERATION, min(15 * d, left // 4))
    generations = max(0, left // pop - 1)
    if left >= pop:
        init = stats.qmc.LatinHypercube(d, seed=np.random.default_rng(case_seed(spec, case))).random(pop)
        init = stats.qmc.scale(init, [b[0] for b in bounds], [b[1] for b in bounds])
        optimize.differential_evolution(  # a generation is one batch: vectorized takes it whole
            lambda X: flown(X.T), bounds, init=init, maxiter=generations, seed=case_seed(spec, case), polish=False,
            updating="deferred", tol=0.0, atol=0.0, vectorized=True)
    scores = [objective(w, row) for _, row in evaluated]
    i = int(np.argmin(scores))
    run, row = evaluated[i]
    return WorstResult(float(row[w.metric]), run, row, len({r.run_id for r, _ in evaluated}),
                       [(r, float(rw[w.metric])) for r, rw in evaluated])


NEVER = 1e18  # the objective of a run that can be no extreme: an impossible vehicle, an unmeasured metric
DIVERGED = 1e9  # how far a diverged run lies beyond every run that ended ok


def objective(w, row: dict) -> float:
    """What the search minimises: the metric (negated to maximise). A diverged run is the worst
    outcome: beyond every ok run when maximising a badness metric, and never the best when
    minimising; an impossible vehicle (an error row) or a metric not measured is never chosen."""
    value = float(row[w.metric])
    if row["status"] == "error" or (row["status"] == "ok" and not np.isfinite(value)):
        return NEVER
    value = value if np.isfinite(value) else 0.0  # a diverged run's metric covers the steps flown
    if w.maximize:
        return -value - (DIVERGED if row["status"] != "ok" else 0.0)
    return value + (DIVERGED if row["status"] != "ok" else 0.0)
