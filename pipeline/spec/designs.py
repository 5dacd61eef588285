"""The tables that choose how a case's runs are drawn (docs/spec.md, "Beyond crude Monte Carlo"),
read and checked: ``[study] sampler`` (random, lhs, sobol), ``[[correlation]]`` (a Gaussian
copula between dispersed parameters), and at most one design table that decides how many runs
each case gets: ``[stopping]`` (sequential), ``[sensitivity]`` (a Saltelli design),
``[rare_event]`` or ``[worst_case]``. They change which runs exist, never how a run is flown.

Each parser returns its table's dataclass (``pipeline/spec/study.py``); the joint distribution
it names is ``pipeline/spec/joint.py``'s, the box a search spans ``pipeline/spec/box.py``'s.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import SpecError
from pipeline.sim.params import ELEMENTS
from pipeline.spec.box import vertex_count
from pipeline.spec.dispersions import Dispersion
from pipeline.spec.joint import cholesky_factor, columns
from pipeline.spec.keys import (CLAIM_KEYS, DESIGN_TABLES, IMPORTANCE_KEYS, RARE_EVENT_KEYS, RARE_EVENT_METHODS,
                                SAMPLERS, SENSITIVITY_KEYS, SENSITIVITY_METHODS, STOPPING_KEYS, SUBSET_KEYS,
                                WORST_CASE_KEYS, fraction, suggest, table_of, whole)
from pipeline.spec.study import Correlation, RareEvent, Sensitivity, Stopping, WorstCase

SMALLEST_FLOOR = 1e-150  # p0^max_levels may not go below it (OpenTURNS' smallest subset probability ~1.5e-154)
FIRST_GENERATION = 5  # differential evolution's smallest population
FAILURE = re.compile(r"^\s*([a-z_]+)\s*([<>])\s*([-+0-9.eE]+)\s*$")


def parse_sampler(path: Path, study: dict[str, Any]) -> str:
    """[study] sampler: random (default), lhs or sobol."""
    sampler = study.get("sampler", "random")
    if sampler not in SAMPLERS:
        raise SpecError(path, "study.sampler", f"must be one of {', '.join(SAMPLERS)}, got {sampler!r}")
    return sampler


def parse_correlations(path: Path, doc: dict[str, Any], dispersions: tuple[Dispersion, ...]
                       ) -> tuple[Correlation, ...]:
    """[[correlation]]: pairs of dispersed parameters and their rho; the matrix must be positive definite."""
    entries = doc.get("correlation", [])
    if not isinstance(entries, list):
        raise SpecError(path, "correlation", "must be an array of tables: [[correlation]]")
    dispersed = {d.name for d in dispersions}
    out: list[Correlation] = []
    for i, e in enumerate(entries):
        key = f"correlation[{i}]"
        if not isinstance(e, dict):
            raise SpecError(path, key, "must be a table with params and rho")
        for k in e:
            if k not in ("params", "rho"):
                raise SpecError(path, f"{key}.{k}", "unknown key; allowed: params, rho")
        params = e.get("params")
        if not (isinstance(params, list) and len(params) == 2 and all(isinstance(p, str) for p in params)
                and params[0] != params[1]):
            raise SpecError(path, f"{key}.params", f"must be two different parameter names, got {params!r}")
        for p in params:
            if p not in dispersed:
                raise SpecError(path, f"{key}.params", f"{p!r} is not dispersed; a correlation joins two "
                                                       f"[dispersions] ({', '.join(sorted(dispersed)) or 'none'})")
        rho = e.get("rho")
        if isinstance(rho, bool) or not isinstance(rho, (int, float)) or not -1 < rho < 1:
            raise SpecError(path, f"{key}.rho", f"must be a number in (-1, 1), got {rho!r}")
        if any({c.a, c.b} == set(params) for c in out):
            raise SpecError(path, f"{key}.params", f"{params} are correlated twice")
        vectors = {d.name for d in dispersions if d.width > 1}
        for p in set(params) & vectors:
            if any(p in (c.a, c.b) for c in out):
                raise SpecError(path, f"{key}.params", f"{p!r} is a vector drawn per element, correlated already; "
                                                       "it takes one correlation (its elements' own follow from it)")
        if set(params) <= vectors and ELEMENTS[params[0]] != ELEMENTS[params[1]]:
            raise SpecError(path, f"{key}.params", f"{params[0]} ({', '.join(ELEMENTS[params[0]])}) and {params[1]} "
                                                   f"({', '.join(ELEMENTS[params[1]])}): two vectors correlate "
                                                   "element by element, so they need the same elements")
        out.append(Correlation(params[0], params[1], float(rho)))
    if out:
        try:
            cholesky_factor(dispersions, tuple(out))
        except np.linalg.LinAlgError:
            pairs = ", ".join(f"({c.a}, {c.b}) = {c.rho:g}" for c in out)
            raise SpecError(path, "correlation", f"the correlations {pairs} give a matrix that is not "
                                                 "positive definite; no joint distribution has them") from None
    return tuple(out)


def parse_stopping(path: Path, doc: dict[str, Any], metrics: list[str]) -> Stopping | None:
    """[stopping]: batch, max_replicates and at least one target."""
    t = table_of(path, doc, "stopping", STOPPING_KEYS)
    if t is None:
        return None
    batch = whole(path, "stopping.batch", t.get("batch"))
    top = whole(path, "stopping.max_replicates", t.get("max_replicates"))
    if top < batch:
        raise SpecError(path, "stopping.max_replicates", f"must be at least batch = {batch}, got {top}")
    p_half = t.get("p_fail_halfwidth")
    p_half = None if p_half is None else fraction(path, "stopping.p_fail_halfwidth", p_half, 0.5)
    means = t.get("mean_halfwidth", {})
    if not isinstance(means, dict):
        raise SpecError(path, "stopping.mean_halfwidth", "must be a table such as { mse_z = 0.001 }")
    mean_half = []
    for m, hw in means.items():
        if m not in metrics:
            raise SpecError(path, f"stopping.mean_halfwidth.{m}", "unknown metric" + suggest(m, metrics))
        if isinstance(hw, bool) or not isinstance(hw, (int, float)) or not (math.isfinite(hw) and hw > 0):
            raise SpecError(path, f"stopping.mean_halfwidth.{m}", f"must be a number > 0, got {hw!r}")
        mean_half.append((m, float(hw)))
    claim = t.get("claim")
    if claim is not None:
        if not isinstance(claim, dict) or set(claim) != set(CLAIM_KEYS):
            raise SpecError(path, "stopping.claim", "must be { reliability = R, confidence = C }")
        claim = (fraction(path, "stopping.claim.reliability", claim["reliability"]),
                 fraction(path, "stopping.claim.confidence", claim["confidence"]))
        if claim[1] <= 0.5:
            raise SpecError(path, "stopping.claim.confidence", f"must be above 0.5, got {claim[1]:g}: below it "
                                                               "the same runs would show and refute the claim")
    if p_half is None and not mean_half and claim is None:
        raise SpecError(path, "stopping", "needs a target: p_fail_halfwidth, mean_halfwidth or claim")
    return Stopping(batch, top, p_half, tuple(mean_half), claim)


def parse_sensitivity(path: Path, doc: dict[str, Any], dispersions: tuple[Dispersion, ...]) -> Sensitivity | None:
    """[sensitivity]: method = "sobol" and n base samples, over at least one dispersion."""
    t = table_of(path, doc, "sensitivity", SENSITIVITY_KEYS)
    if t is None:
        return None
    method = t.get("method", "sobol")
    if method not in SENSITIVITY_METHODS:
        raise SpecError(path, "sensitivity.method", f"must be one of {', '.join(SENSITIVITY_METHODS)}, "
                                                    f"got {method!r}")
    n = whole(path, "sensitivity.n", t.get("n"))
    if not dispersions:
        raise SpecError(path, "sensitivity", "needs [dispersions]: the parameters whose influence it measures")
    if len(columns(dispersions)) < 2:
        raise SpecError(path, "sensitivity", "needs two dispersed columns at least (one parameter explains all "
                                             "of its own variance)")
    return Sensitivity(method, n)


def parse_rare_event(path: Path, doc: dict[str, Any], dispersions: tuple[Dispersion, ...],
                     metrics: list[str]) -> RareEvent | None:
    """[rare_event]: method, failure = "metric > threshold", and for subset simulation
    samples_per_level, p0, max_levels conditional levels after the first at the most (an
    estimate no smaller than p0^max_levels) and the independent replications (2 at least:
    their spread is the interval); for importance sampling, samples and the search_budget of
    the design points' search."""
    t = table_of(path, doc, "rare_event", RARE_EVENT_KEYS)
    if t is None:
        return None
    method = t.get("method", "subset")
    if method not in RARE_EVENT_METHODS:
        raise SpecError(path, "rare_event.method", f"must be one of {', '.join(RARE_EVENT_METHODS)}, got {method!r}")
    failure = t.get("failure")
    texts = failure if isinstance(failure, list) else [failure]
    conditions = []
    for text in texts:
        m = FAILURE.match(text) if isinstance(text, str) else None
        if not m:
            raise SpecError(path, "rare_event.failure", f'must be "<metric> > <number>" or "<metric> < <number>" '
                                                        f"(or a list of them), got {text!r}")
        if m.group(1) not in metrics:
            raise SpecError(path, "rare_event.failure", f"{m.group(1)!r} is no metric" + suggest(m.group(1), metrics))
        try:
            threshold = float(m.group(3))
        except ValueError:
            raise SpecError(path, "rare_event.failure", f"{m.group(3)!r} is not a number") from None
        if len(texts) > 1 and threshold == 0:
            raise SpecError(path, "rare_event.failure", f"{text!r}: a threshold of a list must not be 0 "
                                                        "(the conditions are joined by their relative margins)")
        conditions.append((m.group(1), m.group(2) == ">", threshold))
    other = IMPORTANCE_KEYS if method == "subset" else SUBSET_KEYS
    for k in other:
        if k in t:
            raise SpecError(path, f"rare_event.{k}", f"belongs to method = "
                                                     f"{'importance' if method == 'subset' else 'subset'}, "
                                                     f"not {method!r}")
    if not dispersions:
        raise SpecError(path, "rare_event", "needs [dispersions]: the inputs whose rare values it explores")
    if method == "importance":
        samples = whole(path, "rare_event.samples", t.get("samples", 1000), 10)
        if samples % 10:
            raise SpecError(path, "rare_event.samples", f"must be a multiple of 10 (flown in ten batches), got {samples}")
        budget = whole(path, "rare_event.search_budget", t.get("search_budget", 100), 10)
        return RareEvent(method, tuple(conditions), samples=samples, search_budget=budget)
    n = whole(path, "rare_event.samples_per_level", t.get("samples_per_level", 1000), 10)
    p0 = fraction(path, "rare_event.p0", t.get("p0", 0.1), 0.5 + 1e-12)
    chains = n * p0
    if abs(chains - round(chains)) > 1e-9 or n % round(chains):
        raise SpecError(path, "rare_event.p0", f"must split samples_per_level = {n} into whole chains: "
                                               f"samples_per_level x p0 = {chains:g} must divide {n}")
    levels = whole(path, "rare_event.max_levels", t.get("max_levels", 10))
    if p0 ** levels < SMALLEST_FLOOR:
        raise SpecError(path, "rare_event.max_levels", f"must keep p0^max_levels >= {SMALLEST_FLOOR:g}, the "
                                                       f"smallest probability it can estimate; p0 = {p0:g} allows "
                                                       f"{math.floor(math.log(SMALLEST_FLOOR) / math.log(p0))} at most")
    replications = whole(path, "rare_event.replications", t.get("replications", 4), 2)
    return RareEvent(method, tuple(conditions), n, p0, levels, replications=replications)


def parse_worst_case(path: Path, doc: dict[str, Any], dispersions: tuple[Dispersion, ...],
                     metrics: list[str]) -> WorstCase | None:
    """[worst_case]: maximize = "<metric>" or minimize = "<metric>", and a budget of runs per case."""
    t = table_of(path, doc, "worst_case", WORST_CASE_KEYS)
    if t is None:
        return None
    goals = [k for k in ("maximize", "minimize") if k in t]
    if len(goals) == 2:
        raise SpecError(path, "worst_case.minimize", "is given beside maximize: a search has one goal, keep "
                                                     "one of them")
    if not goals:
        raise SpecError(path, "worst_case", "needs one of maximize = \"<metric>\" or minimize = \"<metric>\"")
    metric = t[goals[0]]
    if metric not in metrics:
        raise SpecError(path, f"worst_case.{goals[0]}", f"{metric!r} is no metric" + suggest(str(metric), metrics))
    budget = whole(path, "worst_case.budget", t.get("budget"), 10)
    if not dispersions:
        raise SpecError(path, "worst_case", "needs [dispersions]: the box it searches")
    corners = vertex_count(len(columns(dispersions)))
    if budget < corners + FIRST_GENERATION:
        raise SpecError(path, "worst_case.budget", f"must cover the box's {corners} vertices and a first "
                                                   f"generation of {FIRST_GENERATION}: at least "
                                                   f"{corners + FIRST_GENERATION}, got {budget}")
    return WorstCase(metric, goals[0] == "maximize", budget)


def check_one_design(path: Path, doc: dict[str, Any], study: dict[str, Any]) -> None:
    """At most one design table, with no replicates given and the default sampler (a Latin hypercube
    or Sobol' design is balanced only whole, which a [stopping] case that closes early never is)."""
    given = [t for t in DESIGN_TABLES if t in doc]
    if len(given) > 1:
        raise SpecError(path, given[1], f"is a second design beside [{given[0]}]; a spec uses one")
    if given and "replicates" in study:
        raise SpecError(path, "study.replicates", f"is not given with [{given[0]}]: the design decides how "
                                                  "many runs each case gets")
    if given and given[0] == "stopping" and study.get("sampler", "random") != "random":
        raise SpecError(path, "study.sampler", f"{study['sampler']!r} cannot go with [stopping]: a case that "
                                               "closes early would use only part of its design, which is "
                                               "balanced only whole; use the default sampler = \"random\"")
    if given and study.get("sampler", "random") != "random":
        raise SpecError(path, "study.sampler", f"is a second design beside [{given[0]}], which chooses "
                                               "the points itself")
