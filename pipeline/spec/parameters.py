"""Where a run parameter stands in a spec: its table and key, its value's type, the [sweep]
and the [dispersions] entries, and how a case's values are put together.

Parameter names, defaults and validity rules come from ``RunParams``; this module only knows
where the file writes them (docs/spec.md, "The parameter tables").
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from pipeline.errors import SpecError
from pipeline.sim.params import CAMPAIGN_VECTORS, ELEMENTS, MATRIX_FIELDS, parameter_fields
from pipeline.spec.dispersions import DISTRIBUTIONS, Dispersion
from pipeline.spec.keys import suggest

PARAMS = parameter_fields()
PARAM_TABLES = sorted({f.metadata["table"] for f in PARAMS.values()})
# keys a table writes for a parameter of another name: [controller] kind = ..., [noise] model = ...
ALIASES = {"controller": ("kind", "controller"), "trajectory": ("kind", "trajectory"), "noise": ("model", "noise_model")}
SNR_DB = "snr_db"  # sets sensor_snr_db and thruster_snr_db


def spec_key_of(table: str, name: str) -> str:
    """The key under which a parameter stands in its table."""
    alias = ALIASES.get(table)
    return alias[0] if alias and alias[1] == name else name


def table_key(name: str) -> str:
    """The spec key of a parameter given in its table (``controller`` is ``controller.kind``)."""
    if name == SNR_DB:
        return f"noise.{SNR_DB}"
    table = PARAMS[name].metadata["table"]
    return f"{table}.{spec_key_of(table, name)}"


def spec_key(name: str, case: dict[str, Any]) -> str:
    """Where parameter ``name`` of a case was set: its sweep entry or its table key."""
    if name in case:
        return f"sweep.{name}"
    if name.endswith("_snr_db") and SNR_DB in case:
        return f"sweep.{SNR_DB}"
    return table_key(name)


def claims(name: str) -> set[str]:
    """The run parameters a spec name sets: snr_db sets both SNRs."""
    return {"sensor_snr_db", "thruster_snr_db"} if name == SNR_DB else {name}


def check_type(path: Path, key: str, name: str, value: Any) -> Any:
    """``value`` converted to the type of parameter ``name``, or a SpecError naming ``key``."""
    default = PARAMS[name].default if name in PARAMS else math.inf

    def number(v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise SpecError(path, key, f"must be a number, got {v!r}")
        if isinstance(v, float) and math.isnan(v):
            raise SpecError(path, key, "must be a number, got nan")
        return float(v)

    if name == "misalignment_deg":
        if not isinstance(value, list):
            return number(value)  # one angle for every element
        if not (len(value) == 8 and all(isinstance(r, list) and len(r) == 2 for r in value)):
            lengths = [len(r) if isinstance(r, list) else 1 for r in value]
            raise SpecError(path, key, f"must be one angle or 8 rows of 2 angles (about body x, then y), got "
                                       f"{len(value)} rows of lengths {lengths}")
        return tuple(tuple(number(v) for v in row) for row in value)
    if name in ELEMENTS:
        n = len(ELEMENTS[name])
        if isinstance(value, list):
            if len(value) != n:
                raise SpecError(path, key, f"must be one number or a list of {n}, got {len(value)} items")
            return tuple(number(v) for v in value)
        return number(value)
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise SpecError(path, key, f"must be true or false, got {value!r}")
        return value
    if name in MATRIX_FIELDS:
        if not (isinstance(value, list) and len(value) == 8 and all(
                isinstance(r, list) and len(r) == 3 for r in value)):
            raise SpecError(path, key, "must be 8 rows of [x, y, z]")
        return tuple(tuple(number(v) for v in row) for row in value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise SpecError(path, key, f"must be a string, got {value!r}")
        return value
    if isinstance(default, int) and not isinstance(default, bool):
        if isinstance(value, bool) or not isinstance(value, int):
            raise SpecError(path, key, f"must be a whole number, got {value!r}")
        return value
    return number(value)


def parse_parameter_tables(path: Path, doc: dict[str, Any]) -> dict[str, Any]:
    """Parameter values given in [simulation], [vehicle], ... [noise], checked for name and type."""
    fixed: dict[str, Any] = {}
    for table in PARAM_TABLES:
        section = doc.get(table, {})
        if not isinstance(section, dict):
            raise SpecError(path, table, "must be a table")
        allowed = [spec_key_of(table, n) for n, f in PARAMS.items() if f.metadata["table"] == table]
        if table == "noise":
            allowed.append(SNR_DB)
        for key, value in section.items():
            if key not in allowed:
                raise SpecError(path, f"{table}.{key}", "unknown key" + suggest(key, allowed))
            name = ALIASES[table][1] if table in ALIASES and key == ALIASES[table][0] else key
            fixed[name] = check_type(path, f"{table}.{key}", name, value)
    return fixed


def parse_sweep(path: Path, doc: dict[str, Any]) -> dict[str, list[Any]]:
    """The [sweep] table: parameter -> non-empty list of distinct values."""
    sweep: dict[str, list[Any]] = {}
    for name, values in doc.get("sweep", {}).items():
        key = f"sweep.{name}"
        if name not in PARAMS and name != SNR_DB:
            raise SpecError(path, key, "unknown parameter" + suggest(name, [*PARAMS, SNR_DB]))
        if not isinstance(values, list):
            raise SpecError(path, key, f"must be a list of values, got {values!r}")
        if not values:
            raise SpecError(path, key, "is empty: a sweep needs at least one value")
        checked = [check_type(path, key, name, v) for v in values]
        if len(set(map(repr, checked))) != len(checked):
            raise SpecError(path, key, "lists a value twice")
        sweep[name] = checked
    return sweep


def parse_dispersion(path: Path, name: str, table: Any) -> Dispersion:
    """One entry of [dispersions]: its distribution and arguments checked (its reach into
    invalid values is ``checks.check_support``'s)."""
    key = f"dispersions.{name}"
    if name not in PARAMS or not isinstance(PARAMS[name].default, (float, tuple)):
        floats = [n for n, f in PARAMS.items() if isinstance(f.default, (float, tuple))]
        raise SpecError(path, key, "is not a real-valued parameter" + suggest(name, floats))
    if not isinstance(table, dict):
        raise SpecError(path, key, 'must be a table such as { dist = "uniform", low = 0.9, high = 1.1 }')
    dist = table.get("dist")
    if dist not in DISTRIBUTIONS:
        raise SpecError(path, f"{key}.dist", f"must be one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
    allowed = [*DISTRIBUTIONS[dist], "dist", "per_axis"]
    for k in table:
        if k not in allowed:
            raise SpecError(path, f"{key}.{k}", f"unknown key for {dist}" + suggest(k, allowed))
    args = []
    for arg in DISTRIBUTIONS[dist]:
        if arg not in table:
            raise SpecError(path, f"{key}.{arg}", f"is missing: {dist} needs {', '.join(DISTRIBUTIONS[dist])}")
        v = table[arg]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise SpecError(path, f"{key}.{arg}", f"must be a finite number, got {v!r}")
        args.append((arg, float(v)))
    a = dict(args)
    if "std" in a and a["std"] <= 0:
        raise SpecError(path, f"{key}.std", f"must be > 0, got {a['std']}")
    if "low" in a and a["low"] >= a["high"]:
        raise SpecError(path, f"{key}.low", f"must be below high = {a['high']}, got {a['low']}")
    per_axis = table.get("per_axis", name in CAMPAIGN_VECTORS)
    if not isinstance(per_axis, bool):
        raise SpecError(path, f"{key}.per_axis", f"must be true or false, got {per_axis!r}")
    if per_axis and name not in ELEMENTS:
        raise SpecError(path, f"{key}.per_axis", f"only a vector parameter ({', '.join(ELEMENTS)}) has elements")
    if not per_axis and name in CAMPAIGN_VECTORS:
        raise SpecError(path, f"{key}.per_axis", f"must be true: {name} draws each of its "
                                                 f"{len(ELEMENTS[name])} elements apart (only inertia takes one "
                                                 "draw for all its axes)")
    return Dispersion(name, dist, tuple(args), per_axis)


def resolve_snr(fixed: dict[str, Any]) -> None:
    """snr_db sets both sensor_snr_db and thruster_snr_db unless they are given."""
    snr = fixed.pop(SNR_DB, None)
    if snr is not None:
        fixed.setdefault("sensor_snr_db", snr)
        fixed.setdefault("thruster_snr_db", snr)


def case_params(spec_fixed: dict[str, Any], case: dict[str, Any]) -> dict[str, Any]:
    """Parameter values of one case: the fixed values, then the swept ones (snr_db sets both SNRs)."""
    values = dict(spec_fixed)
    for name, v in case.items():
        if name == SNR_DB:
            values["sensor_snr_db"] = values["thruster_snr_db"] = v
        else:
            values[name] = v
    return values
