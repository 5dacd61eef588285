"""The checks of a spec that compute: what its values make together (a valid vehicle for
every case and every draw's reach, one place per parameter, a metric measured where a design
reads it). Each raises a SpecError naming the key at fault; ``load_spec`` runs them in order.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import SpecError
from pipeline.sim.params import CAMPAIGN_VECTORS, ParamError, RunParams
from pipeline.spec.box import support_box
from pipeline.spec.dispersions import EDGE, Dispersion, as_parameters
from pipeline.spec.parameters import PARAMS, case_params, claims, spec_key, table_key
from pipeline.spec.study import MEASURED_FROM_S, Spec, trajectory_kinds
from pipeline.vocabulary import TOUCHDOWN_METRICS

DESCENT_KEYS = ("start_m", "approach_s", "terminal_altitude_m", "touchdown_speed_m_s", "leg_height_m", "duration_s")
"""The parameters of a descent's landing rules (params.descent_problems): linear in each, or the nominal
touchdown monotone in each, so the corners of their support box decide."""


def check_support(path: Path, key: str, d: Dispersion) -> None:
    """Refuse a distribution whose bulk (7 sigma, or its bounds) reaches invalid values."""
    lo, hi = d.ppf([EDGE, 1 - EDGE])
    for end in (lo, hi):
        try:
            RunParams(**{d.name: float(end)})
        except ParamError as err:
            raise SpecError(path, key, f"can draw {end:.4g}, where {err.message}; narrow it or use "
                                       "truncnorm with low/high") from None


def corner_problem(params: dict[str, Any], dispersions: tuple[Dispersion, ...]) -> str:
    """The first problem of a corner of the dispersions' support box on a case's parameters, or ''."""
    for corner in itertools.product(*support_box(dispersions)):
        drawn = as_parameters(np.array(corner), dispersions)
        try:
            RunParams(**{**params, **drawn})
        except ParamError as err:
            reach = ", ".join(f"{k} = {v!r}" for k, v in drawn.items())
            return f"can draw {reach}, where {err}"
    return ""


def check_descent_support(path: Path, spec: Spec) -> None:
    """A descent case must land at every reach of its dispersed descent keys: each alone, then all together
    (descent_problems is of a run's own parameters; plain Monte Carlo would redraw such draws silently)."""
    drawn = tuple(d for d in spec.dispersions if d.name in DESCENT_KEYS)
    for case in spec.case_values():
        params = case_params(spec.fixed, case)
        if not drawn or RunParams(**params).trajectory != "descent":
            continue
        groups = [(d,) for d in drawn] + ([drawn] if len(drawn) > 1 else [])
        for group in groups:
            problem = corner_problem(params, group)
            if problem:
                where = f" in case {case}" if case else ""
                raise SpecError(path, ", ".join(f"dispersions.{d.name}" for d in group),
                                f"{problem}{where}; a descent must touch down by duration_s from every draw: "
                                "narrow it or use truncnorm with low/high")


def check_one_place(path: Path, fixed: dict[str, Any], sweep: dict[str, list[Any]],
                    dispersions: dict[str, Any]) -> None:
    """A parameter is fixed, swept or dispersed, in one place only; anything else is ambiguous."""
    given = ([(table_key(n), n) for n in fixed] + [(f"sweep.{n}", n) for n in sweep]
             + [(f"dispersions.{n}", n) for n in dispersions])
    for i, (key, name) in enumerate(given):
        for earlier, other in given[:i]:
            if claims(name) & claims(other):
                raise SpecError(path, key, f"is ambiguous: it sets {', '.join(sorted(claims(name) & claims(other)))}"
                                           f", as {earlier} does; a parameter is fixed, swept or dispersed, "
                                           "in one place only (snr_db sets both SNRs)")


def check_independent_inputs(path: Path, spec: Spec) -> None:
    """[sensitivity]'s Saltelli estimator needs independent inputs: no [[correlation]] beside it."""
    if spec.sensitivity and spec.correlations:
        c = spec.correlations[0]
        raise SpecError(path, "correlation", f"correlates {c.a} and {c.b}, but [sensitivity]'s Saltelli estimator "
                                             "(SALib) needs independent inputs: it would give the indices of the "
                                             "copula's independent factors under the parameters' names; drop the "
                                             "[[correlation]] or the [sensitivity]")


def check_cases(path: Path, spec: Spec) -> None:
    """Every case must make valid run parameters, distinct from every other case's; the error
    names the swept or fixed key at fault."""
    seen: dict[RunParams, dict[str, Any]] = {}
    for case in spec.case_values():
        try:
            params = RunParams(**case_params(spec.fixed, case))
        except ParamError as err:
            raise SpecError(path, spec_key(err.name, case), err.message) from None
        if params in seen:
            raise SpecError(path, "sweep", f"cases {seen[params]} and {case} are the same run parameters "
                                           "(a value listed twice in another form?)")
        seen[params] = case
        hz = case.get("dynamics_hz", spec.fixed.get("dynamics_hz", PARAMS["dynamics_hz"].default))
        if spec.trace_replicates and hz % spec.trace_hz:
            raise SpecError(path, "traces.hz", f"must divide dynamics_hz = {hz}, got {spec.trace_hz}")


def flight_durations(spec: Spec) -> list[float]:
    """The duration_s of each case; a dispersed one as its least value (its EDGE quantile)."""
    drawn = [d for d in spec.dispersions if d.name == "duration_s"]
    if drawn:
        return [float(drawn[0].ppf([EDGE])[0])] * len(spec.case_values())
    return [RunParams(**case_params(spec.fixed, c)).duration_s for c in spec.case_values()]


def check_measured(path: Path, spec: Spec) -> None:
    """A design's metric must be measured on every run it reads: osc_tilt_deg is empty for a run
    that flies less than 40 s (docs/model.md, "Oscillation"), a touchdown metric for a run that is no
    descent, which a search or an estimate cannot use."""
    used = []
    if spec.worst_case:
        used.append((f"worst_case.{'maximize' if spec.worst_case.maximize else 'minimize'}", spec.worst_case.metric))
    if spec.rare_event:
        used += [("rare_event.failure", m) for m, _, _ in spec.rare_event.conditions]
    if spec.stopping:
        used += [(f"stopping.mean_halfwidth.{m}", m) for m, _ in spec.stopping.mean_halfwidth]
    shortest = min(flight_durations(spec))
    others = trajectory_kinds(spec.fixed, spec.sweep) - {"descent"}
    for key, metric in used:
        if metric in TOUCHDOWN_METRICS and others:
            raise SpecError(path, key, f"{metric} is empty for a run that is no descent, and some case here flies "
                                       f"{', '.join(sorted(others))} ([trajectory] kind): make every case a "
                                       "descent, or use another metric")
        if shortest < MEASURED_FROM_S.get(metric, 0.0):
            raise SpecError(path, key, f"{metric} is empty for a run that flies less than "
                                       f"{MEASURED_FROM_S[metric]:g} s, and some run here flies {shortest:g} s "
                                       "(simulation.duration_s): fly longer, or use another metric")


def check_box(path: Path, table: str, dispersions: tuple[Dispersion, ...], cases: list[dict[str, Any]]) -> None:
    """A design that cannot redraw (sensitivity, rare events, worst cases) needs a box of valid
    vehicles only: every corner of the dispersions' support box must be one (the validity rules
    are bounds on sums of the parameters, so the corners decide). A campaign vector's elements
    share one range and the same rule each (params.validate), so its corners are its two ends
    (2, not 2^8 per engine)."""
    ranges, widths = [], []  # a range per factor of the corners, and the columns it fills
    for d in dispersions:
        lo_hi = support_box((d,))[0]  # every element of a dispersion has the same range
        shared = d.name in CAMPAIGN_VECTORS
        ranges += [lo_hi] * (1 if shared else d.width)
        widths += [d.width] if shared else [1] * d.width
    for params in cases:  # each case's parameters
        for corner in itertools.product(*ranges):
            try:
                RunParams(**{**params, **as_parameters(np.repeat(corner, widths), dispersions)})
            except ParamError as err:
                raise SpecError(path, "dispersions", f"reach an impossible vehicle at a corner of their box "
                                f"({err}); [{table}] cannot redraw one: narrow them") from None
