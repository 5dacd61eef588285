"""Read a study spec (TOML) into a validated ``Spec``; every error names the file and the key.

The orchestration only: the file's tables are read by ``keys`` (the document, its keys and
their types), ``parameters`` (parameter tables, [sweep], [dispersions]), ``tables`` ([study],
[traces], [requirements], [verify]) and ``designs`` (the sampler, [[correlation]], the design
tables); what they make together is checked by ``checks``, in this order, so that a spec with
several faults is refused for the same one every time (docs/spec.md, "A study spec (TOML)").
"""

from __future__ import annotations

from pathlib import Path

from pipeline.errors import SpecError
from pipeline.spec.checks import (check_box, check_cases, check_descent_support, check_independent_inputs,
                                  check_measured, check_one_place, check_support)
from pipeline.spec.designs import (check_one_design, parse_correlations, parse_rare_event, parse_sampler,
                                   parse_sensitivity, parse_stopping, parse_worst_case)
from pipeline.spec.joint import columns
from pipeline.spec.keys import DESIGN_TABLES, PROVENANCE, read_toml, suggest
from pipeline.spec.parameters import (PARAM_TABLES, case_params, parse_dispersion, parse_parameter_tables,
                                      parse_sweep, resolve_snr)
from pipeline.spec.study import SPEC_METRICS, Spec, trajectory_kinds
from pipeline.spec.tables import parse_requirements, parse_study, parse_traces, parse_verify

TOP_TABLES = ["study", "sweep", "dispersions", "requirements", "traces", "correlation", *DESIGN_TABLES,
              "verify", PROVENANCE, *PARAM_TABLES]


def load_spec(path: str | Path) -> Spec:
    """Read and validate a study spec; raises SpecError naming the file and the key."""
    path = Path(path)
    doc = read_toml(path)
    for table in doc:
        if table not in TOP_TABLES:
            raise SpecError(path, table, "unknown table" + suggest(table, TOP_TABLES))
    name, description, seed, replicates = parse_study(path, doc)
    fixed = parse_parameter_tables(path, doc)
    sweep = parse_sweep(path, doc)
    dispersions = doc.get("dispersions", {})
    if not isinstance(dispersions, dict):
        raise SpecError(path, "dispersions", "must be a table")
    check_one_place(path, fixed, sweep, dispersions)
    resolve_snr(fixed)
    parsed = []
    for n, t in dispersions.items():
        parsed.append(parse_dispersion(path, n, t))
        check_support(path, f"dispersions.{n}", parsed[-1])
    parsed = tuple(parsed)
    trace_hz, trace_reps = parse_traces(path, doc)
    check_one_design(path, doc, doc["study"])
    stopping = parse_stopping(path, doc, SPEC_METRICS)
    sensitivity = parse_sensitivity(path, doc, parsed)
    rare = parse_rare_event(path, doc, parsed, SPEC_METRICS)
    worst = parse_worst_case(path, doc, parsed, SPEC_METRICS)
    if stopping:
        replicates = stopping.max_replicates
    elif sensitivity:
        replicates = sensitivity.n * (len(columns(parsed)) + 2)
    elif rare:
        replicates = rare.max_runs
    elif worst:
        replicates = worst.budget
    spec = Spec(path, name, description, seed, replicates, fixed, sweep, parsed,
                parse_requirements(path, doc, trajectory_kinds(fixed, sweep)), trace_hz, trace_reps,
                parse_sampler(path, doc["study"]),
                parse_correlations(path, doc, parsed), stopping, sensitivity, rare, worst,
                parse_verify(path, doc, stopping))
    check_independent_inputs(path, spec)
    check_cases(path, spec)
    check_descent_support(path, spec)
    check_measured(path, spec)
    for table in ("sensitivity", "rare_event"):  # a worst-case search just skips impossible vehicles
        if getattr(spec, table):
            check_box(path, table, parsed, [case_params(fixed, c) for c in spec.case_values()])
    return spec
