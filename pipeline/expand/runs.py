"""Expand a spec into runs: full-factorial cases x replicates, seeds, dispersion draws and ids.

Replicate r of every case gets the same seed, from (study seed, r) through
``numpy.random.SeedSequence``, hence the same dispersion draw and the same
noise stream: comparisons between cases are paired (common random numbers).
A run's id hashes its resolved parameters and seed, so it does not depend on
the sweep's order, the worker count or the other runs.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import fields
from typing import Any, Iterator

import numpy as np

from pipeline.expand.run import Run
from pipeline.sim.params import ParamError, RunParams
from pipeline.spec.dispersions import draw_all
from pipeline.spec.load import Spec, case_params

DRAW_TRIES = 100  # joint draws tried per replicate before a run is recorded as an error
STEP_SECONDS = 1.45e-7  # one core's time per dynamics step (benchmarks/bench_sim.py)


def digest(values: dict[str, Any], n: int) -> str:
    """A stable hex hash of a dict of plain values (floats by repr, keys sorted)."""
    text = json.dumps(values, sort_keys=True, default=repr, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:n]


def replicate_seed(study_seed: int, replicate: int) -> int:
    """The seed shared by replicate r of every case (63 bits, so it fits int64 columns)."""
    ss = np.random.SeedSequence(study_seed, spawn_key=(replicate,))
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


def resolve(base: dict[str, Any], seed: int, spec: Spec) -> tuple[RunParams | None, str]:
    """Run parameters of one (case, replicate): the first joint draw that gives a valid vehicle."""
    if not spec.dispersions:
        return RunParams(**base, seed=seed), ""
    last = ""
    for draw in draw_all(spec.dispersions, seed, DRAW_TRIES):
        try:
            return RunParams(**{**base, **draw}, seed=seed), ""
        except ParamError as err:
            last = str(err)
    return None, f"no valid dispersion draw in {DRAW_TRIES} tries; last: {last}"


def cases(spec: Spec) -> list[tuple[str, dict[str, Any]]]:
    """(case id, swept values) of every case, in the spec's order."""
    out = []
    for case in spec.case_values():
        base = case_params(spec.fixed, case)
        out.append((digest(base | {"_dispersions": repr(spec.dispersions)}, 12), case))
    return out


def expand(spec: Spec) -> Iterator[Run]:
    """Every run of the study, case by case, replicate by replicate, made as it is asked for."""
    seeds = [replicate_seed(spec.seed, r) for r in range(spec.replicates)]
    for case_id, case in cases(spec):
        base = case_params(spec.fixed, case)
        for r, seed in enumerate(seeds):
            params, problem = resolve(base, seed, spec)
            identity = ({f.name: getattr(params, f.name) for f in fields(params)} if params
                        else {"case": case_id, "seed": seed, "problem": problem})
            yield Run(digest(identity, 16), case_id, case, r, params, problem,
                      keep_trace=r < spec.trace_replicates)


def case_label(case: dict[str, Any]) -> str:
    """A short human label of a case's swept values."""
    return ", ".join(f"{k}={v}" for k, v in case.items()) or "(single case)"


def estimated_seconds(spec: Spec) -> float:
    """One core's compute time for the whole study, from the step count and the benchmark rate."""
    total = 0.0
    for case in spec.case_values():
        p = RunParams(**case_params(spec.fixed, case))
        total += p.duration_s * p.dynamics_hz * STEP_SECONDS
    return total * spec.replicates

