"""A validated spec written back as a document: what study.toml freezes at a study's first run."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

from pipeline.spec.keys import CLAIM_KEYS, DEFAULTS_KEY
from pipeline.spec.parameters import PARAMS, claims, spec_key_of
from pipeline.spec.study import Spec, default_requirements, trajectory_kinds


def resolved_document(spec: Spec) -> dict[str, Any]:
    """The spec with every default filled in (but for what is swept or dispersed): what
    study.toml freezes at the first run, itself a valid spec."""
    doc: dict[str, Any] = {"study": {"name": spec.name, "description": spec.description,
                                     "seed": spec.seed, "sampler": spec.sampler}}
    if not (spec.stopping or spec.sensitivity or spec.adaptive):
        doc["study"]["replicates"] = spec.replicates
    varied = set().union(*(claims(n) for n in [*spec.sweep, *(d.name for d in spec.dispersions)]))
    for name, f in PARAMS.items():
        value = spec.fixed.get(name, f.default)
        if value is None or name in varied:
            continue
        table = f.metadata["table"]
        doc.setdefault(table, {})[spec_key_of(table, name)] = plain(value)
    if spec.sweep:
        doc["sweep"] = {k: [plain(v) for v in vs] for k, vs in spec.sweep.items()}
    if spec.dispersions:
        doc["dispersions"] = {d.name: {"dist": d.dist, **dict(d.args), "per_axis": d.per_axis}
                              for d in spec.dispersions}
    if spec.correlations:
        doc["correlation"] = [{"params": [c.a, c.b], "rho": c.rho} for c in spec.correlations]
    if spec.stopping:
        st = spec.stopping
        doc["stopping"] = {"batch": st.batch, "max_replicates": st.max_replicates,
                           **({"p_fail_halfwidth": st.p_fail_halfwidth} if st.p_fail_halfwidth else {}),
                           **({"mean_halfwidth": dict(st.mean_halfwidth)} if st.mean_halfwidth else {}),
                           **({"claim": dict(zip(CLAIM_KEYS, st.claim))} if st.claim else {})}
    if spec.sensitivity:
        doc["sensitivity"] = {"method": spec.sensitivity.method, "n": spec.sensitivity.n}
    if spec.rare_event:
        r = spec.rare_event
        doc["rare_event"] = {"method": r.method, "failure": [f"{m} {'>' if above else '<'} {t!r}"
                                                             for m, above, t in r.conditions],
                             **r.settings()}
    if spec.worst_case:
        w = spec.worst_case
        doc["worst_case"] = {"maximize" if w.maximize else "minimize": w.metric, "budget": w.budget}
    defaults = default_requirements(trajectory_kinds(spec.fixed, spec.sweep))
    dropped = not set(defaults) <= set(spec.requirements)  # a default left out: defaults = false
    doc["requirements"] = {**({DEFAULTS_KEY: False} if dropped else {}), **spec.requirements}
    doc["verify"] = asdict(spec.verify)
    doc["traces"] = {"hz": spec.trace_hz, "replicates": spec.trace_replicates}
    return doc


def plain(value: Any) -> Any:
    """A parameter value as TOML can write it (tuples become lists)."""
    if isinstance(value, tuple):
        return [plain(v) for v in value]
    return value
