"""The runs an adaptive design asks for: one per point of the dispersions' space, seeded from the study."""

from __future__ import annotations

import zlib
from typing import Callable

import numpy as np

from pipeline.expand.run import Run
from pipeline.expand.cases import Case, digest
from pipeline.sim.params import ParamError
from pipeline.spec.dispersions import as_parameters
from pipeline.spec.study import Spec

Evaluate = Callable[[list[Run]], list[dict]]  # runs -> their stored rows (status and metrics)


def point_run(spec: Spec, case: Case, x: np.ndarray, k: int, level: int, seed: int) -> Run:
    """Evaluation k of a case at dispersion values x (the draw's columns), as a stored run; a point
    beyond the box the spec loader checked (a normal's far tail) is an error row, hence a failure."""
    drawn = as_parameters(np.asarray(x, float), spec.dispersions)
    try:
        params = case.params.replace(**drawn, seed=seed)
    except ParamError as err:
        problem = f"impossible vehicle at the design's point: {err}"
        identity = {"case": case.case_id, "seed": seed, "x": [float(v) for v in x]}
        return Run(digest(identity, 16), case.case_id, case.values, k, None, problem, keep_trace=False,
                   random=True, level=level, base=case.params, drawn=drawn)
    return Run(digest(params.identity(), 16), case.case_id, case.values, k, params, "", keep_trace=False,
               random=True, level=level)


def case_seed(spec: Spec, case: Case, *stream: int) -> int:
    """The seed of a case's algorithm (OpenTURNS, differential evolution), from the study seed;
    ``stream`` tells apart the independent runs of one algorithm (subset simulation's replications)."""
    ss = np.random.SeedSequence(spec.seed, spawn_key=(zlib.crc32(case.case_id.encode()), 3, *stream))
    return int(ss.generate_state(1, np.uint32)[0])
