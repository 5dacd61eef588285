"""Expand a spec into runs: full-factorial cases x replicates, seeds, dispersion draws and ids.

Replicate r of every case gets the same seed, from (study seed, r) through
``numpy.random.SeedSequence``, hence the same dispersion draw and the same
noise stream: comparisons between cases are paired (common random numbers).
A case with no random input (no dispersion, no noise) is one experiment and
gets replicate 0 only. A run's id hashes its resolved parameters and seed, so
it does not depend on the sweep's order, the worker count or the other runs.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any, Iterator

import numpy as np

from pipeline.expand.run import Run
from pipeline.sim.params import ParamError, RunParams
from pipeline.expand.draws import first_draws, later_draw
from pipeline.spec.dispersions import as_parameters
from pipeline.spec.parameters import case_params
from pipeline.spec.study import Spec

DRAW_TRIES = 100  # joint draws tried per replicate before a run is recorded as an error
STEP_SECONDS = 2.2e-8  # one core's time per dynamics step of a run in a full batch (benchmarks/bench_sim.py)


@dataclass(frozen=True)
class Case:
    """One combination of the sweep: its id, swept values, parameters before dispersion, runs."""

    case_id: str
    values: dict[str, Any]
    params: RunParams  # the case's parameters with seed 0 and no dispersion drawn
    random: bool  # some input is random: a dispersion or noise
    replicates: int  # the spec's replicates, or 1 for a case with no random input


def digest(values: dict[str, Any], n: int) -> str:
    """A stable hex hash of a dict of plain values (floats by repr, keys sorted)."""
    text = json.dumps(values, sort_keys=True, default=repr, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:n]


def replicate_seed(study_seed: int, replicate: int) -> int:
    """The seed shared by replicate r of every case (63 bits, so it fits int64 columns)."""
    ss = np.random.SeedSequence(study_seed, spawn_key=(replicate,))
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


def replicate_seeds(spec: Spec) -> list[int]:
    """The seed of each replicate; a [sensitivity] design holds the noise fixed (replicate 0's
    seed on every row), so that its indices share out the parameters' variance, not the noise's."""
    return [replicate_seed(spec.seed, 0 if spec.sensitivity else r) for r in range(spec.replicates)]


def resolve(case: Case, seed: int, first: np.ndarray, spec: Spec) -> tuple[RunParams | None, str]:
    """Run parameters of one (case, replicate): the first joint draw that gives a valid vehicle
    (``first`` is the replicate's design draw; later tries come from its streams, only if needed)."""
    if not spec.dispersions:
        return case.params.replace(seed=seed), ""
    last = ""
    for t in range(DRAW_TRIES):
        values = first if t == 0 else later_draw(spec, seed, t)
        try:
            return case.params.replace(**as_parameters(values, spec.dispersions), seed=seed), ""
        except ParamError as err:
            last = str(err)
    return None, f"no valid dispersion draw in {DRAW_TRIES} tries; last: {last}"


def cases(spec: Spec) -> list[Case]:
    """Every case of the study, in the spec's order."""
    out = []
    for values in spec.case_values():
        params = RunParams(**case_params(spec.fixed, values))
        random = bool(spec.dispersions) or not params.noise_free
        design = {"_dispersions": repr(spec.dispersions)}
        if spec.sampler != "random" or spec.correlations or spec.sensitivity:  # absent: ids as before
            design |= {"_sampler": spec.sampler, "_correlations": repr(spec.correlations),
                       "_sensitivity": repr(spec.sensitivity)}
        case_id = digest(params.identity(seed=False) | design, 12)
        out.append(Case(case_id, values, params, random, spec.replicates if random else 1))
    return out


def expand(spec: Spec, limits: dict[str, int] | None = None) -> Iterator[Run]:
    """Every run of the study, case by case, replicate by replicate, made as it is asked for;
    ``limits`` (case id -> replicates) keeps only the first replicates of each case."""
    seeds = replicate_seeds(spec)
    first = first_draws(spec, seeds)
    for case in cases(spec):
        yield from case_runs(spec, case, seeds, first, range(replicates_within(case, limits)))


def replicates_within(case: Case, limits: dict[str, int] | None) -> int:
    """How many of the case's first replicates ``limits`` keeps (None: all of them)."""
    return case.replicates if limits is None else min(case.replicates, limits.get(case.case_id, 0))


def case_runs(spec: Spec, case: Case, seeds: list[int], first: np.ndarray, replicates: range) -> Iterator[Run]:
    """The runs of one case's ``replicates`` (``seeds`` and ``first``: every replicate's seed and draw)."""
    for r in replicates:
        params, problem = resolve(case, seeds[r], first[r], spec)
        identity = (params.identity() if params
                    else {"case": case.case_id, "seed": seeds[r], "problem": problem})
        yield Run(digest(identity, 16), case.case_id, case.values, r, params, problem,
                  keep_trace=r < spec.trace_replicates, random=case.random,
                  base=None if params else case.params, drawn=None if params else {d.name: None for d in spec.dispersions})


class Expansion:
    """A study's runs, each made once and kept: the rounds of a [stopping] study ask for the same
    first replicates at every look, and a run's validation is most of a short run's cost."""

    def __init__(self, spec: Spec):
        self.spec, self.seeds = spec, replicate_seeds(spec)
        self.first = first_draws(spec, self.seeds)
        self.cases = cases(spec)
        self.made: dict[str, list[Run]] = {case.case_id: [] for case in self.cases}

    def within(self, limits: dict[str, int] | None = None) -> list[Run]:
        """What ``expand(spec, limits)`` yields, in its order."""
        out = []
        for case in self.cases:
            runs, n = self.made[case.case_id], replicates_within(case, limits)
            runs.extend(case_runs(self.spec, case, self.seeds, self.first, range(len(runs), n)))
            out.extend(runs[:n])
        return out


def run_ids(spec: Spec) -> set[str]:
    """The ids of every run of the study: what `run`, `status` and `analyze` count against."""
    return {r.run_id for r in expand(spec)}


def case_label(case: dict[str, Any]) -> str:
    """A short human label of a case's swept values."""
    return ", ".join(f"{k}={v}" for k, v in case.items()) or "(single case)"


def estimated_seconds(spec: Spec) -> float:
    """One core's compute time for the whole study, from the step count and the benchmark rate."""
    return sum(c.params.duration_s * c.params.dynamics_hz * STEP_SECONDS * c.replicates for c in cases(spec))
