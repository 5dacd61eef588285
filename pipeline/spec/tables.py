"""The tables of a spec that set the study itself: ``[study]``, ``[traces]``,
``[requirements]`` and ``[verify]``, read and checked, each error naming its key."""

from __future__ import annotations

import math
import re
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

from pipeline.errors import SpecError
from pipeline.spec.keys import CLAIM_KEYS, DEFAULTS_KEY, STUDY_KEYS, TRACE_KEYS, fraction, suggest, table_of
from pipeline.spec.study import MARGIN_REQUIREMENTS, SPEC_METRICS, Stopping, Verify, default_requirements

NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def parse_study(path: Path, doc: dict[str, Any]) -> tuple[str, str, int, int]:
    """[study]: name (a plain folder name), description, seed and replicates."""
    study = doc.get("study")
    if not isinstance(study, dict):
        raise SpecError(path, "study", "is missing: a spec needs a [study] table with name, seed and replicates")
    for k in study:
        if k not in STUDY_KEYS:
            raise SpecError(path, f"study.{k}", "unknown key" + suggest(k, sorted(STUDY_KEYS)))
    name = study.get("name")
    if not isinstance(name, str) or not NAME_PATTERN.match(name) or ".." in name:
        raise SpecError(path, "study.name", "must be a plain folder name (letters, digits, _ . -; no / "
                                            f"or ..), got {name!r}")
    seed = study.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SpecError(path, "study.seed", f"must be a whole number >= 0, got {seed!r}")
    replicates = study.get("replicates", 1)
    if isinstance(replicates, bool) or not isinstance(replicates, int) or replicates < 1:
        raise SpecError(path, "study.replicates", f"must be a whole number >= 1, got {replicates!r}")
    description = study.get("description", "")
    if not isinstance(description, str):
        raise SpecError(path, "study.description", "must be a string")
    return name, description, seed, replicates


def parse_traces(path: Path, doc: dict[str, Any]) -> tuple[int, int]:
    """[traces]: the rate (Hz) of kept time series and how many replicates per case keep one."""
    traces = doc.get("traces", {})
    for k in traces:
        if k not in TRACE_KEYS:
            raise SpecError(path, f"traces.{k}", "unknown key" + suggest(k, sorted(TRACE_KEYS)))
    hz, reps = traces.get("hz", 20), traces.get("replicates", 0)
    for k, v in (("hz", hz), ("replicates", reps)):
        if isinstance(v, bool) or not isinstance(v, int) or v < (1 if k == "hz" else 0):
            raise SpecError(path, f"traces.{k}", f"must be a whole number >= {1 if k == 'hz' else 0}, got {v!r}")
    return hz, reps


def parse_requirements(path: Path, doc: dict[str, Any], kinds: set[str]) -> dict[str, float]:
    """[requirements]: <metric>_max / <metric>_min bounds and the margin requirements, over the
    defaults of the trajectory ``kinds`` the cases fly unless ``defaults = false`` (then only those
    given: a run fails only when it does not end ok or breaks one of them)."""
    allowed = [f"{m}_{s}" for m in SPEC_METRICS for s in ("max", "min")] + list(MARGIN_REQUIREMENTS)
    given = dict(doc.get("requirements", {}))
    defaults = given.pop(DEFAULTS_KEY, True)
    if not isinstance(defaults, bool):
        raise SpecError(path, f"requirements.{DEFAULTS_KEY}", f"must be true or false, got {defaults!r}")
    out = default_requirements(kinds) if defaults else {}
    for k, v in given.items():
        if k not in allowed:
            raise SpecError(path, f"requirements.{k}", "unknown requirement" + suggest(k, [*allowed, DEFAULTS_KEY]))
        if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
            raise SpecError(path, f"requirements.{k}", f"must be a number, got {v!r}")
        out[k] = float(v)
    return out


def parse_verify(path: Path, doc: dict[str, Any], stopping: Stopping | None) -> Verify:
    """[verify]: reliability and confidence, each in (0, 1), and accept_approximate (true or false:
    may `verify --strict` pass a verdict on an approximate bound). A [stopping] claim is judged by
    its design at its own reliability and confidence: they are the default, and [verify] may not differ."""
    table = table_of(path, doc, "verify", tuple(f.name for f in fields(Verify))) or {}
    claim = dict(zip(CLAIM_KEYS, stopping.claim)) if stopping and stopping.claim else {}
    values = {**asdict(Verify()), **claim}
    for key, value in table.items():
        if key == "accept_approximate":
            if not isinstance(value, bool):
                raise SpecError(path, "verify.accept_approximate", f"must be true or false, got {value!r}")
            values[key] = value
            continue
        values[key] = fraction(path, f"verify.{key}", value)
        if key in claim and values[key] != claim[key]:
            raise SpecError(path, f"verify.{key}", f"is {value!r}, but the [stopping] claim, which its design "
                                                   f"judges, has {claim[key]!r}; give one value")
    return Verify(**values)
