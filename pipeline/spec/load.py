"""Read a study spec (TOML) into a validated ``Spec``; every error names the file and the key.

Parameter names, defaults and validity rules come from ``RunParams``; this
module only knows the layout of the file (STUDIES.md).
"""

from __future__ import annotations

import difflib
import itertools
import math
import re
import tomllib
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from pipeline.errors import SpecError
from pipeline.sim.codes import METRIC_NAMES, OSCILLATION_MIN_FLOWN_S
from pipeline.sim.params import MATRIX_FIELDS, VECTOR_FIELDS, ParamError, RunParams, parameter_fields
from pipeline.spec.designs import (CLAIM_KEYS, DESIGN_TABLES, Correlation, RareEvent, Sensitivity, Stopping,
                                   WorstCase, check_box, check_one_design, columns, fraction, parse_correlations,
                                   parse_rare_event, parse_sampler, parse_sensitivity, parse_stopping,
                                   parse_worst_case, table_of)
from pipeline.spec.dispersions import DISTRIBUTIONS, Dispersion

PARAMS = parameter_fields()
PARAM_TABLES = sorted({f.metadata["table"] for f in PARAMS.values()})
# keys a table writes for a parameter of another name: [controller] kind = ..., [noise] model = ...
ALIASES = {"controller": ("kind", "controller"), "trajectory": ("kind", "trajectory"), "noise": ("model", "noise_model")}


def spec_key_of(table: str, name: str) -> str:
    """The key under which a parameter stands in its table."""
    alias = ALIASES.get(table)
    return alias[0] if alias and alias[1] == name else name
SNR_DB = "snr_db"  # sets sensor_snr_db and thruster_snr_db
STUDY_KEYS = {"name", "description", "seed", "replicates", "sampler"}
TRACE_KEYS = {"hz", "replicates"}
PROVENANCE = "provenance"  # what a store records of the code (study.toml); ignored in a spec
TOP_TABLES = ["study", "sweep", "dispersions", "requirements", "traces", "correlation", *DESIGN_TABLES,
              "verify", PROVENANCE, *PARAM_TABLES]
METRICS = [m for m in METRIC_NAMES if m != "status_code"]
MARGIN_REQUIREMENTS = {"gm_db_min": 6.0, "pm_deg_min": 30.0}
DEFAULT_REQUIREMENTS = {"mse_z_max": 1.0, "max_tilt_deg_max": 30.0, "osc_tilt_deg_max": 3.0, **MARGIN_REQUIREMENTS}
MEASURED_FROM_S = {"osc_tilt_deg": OSCILLATION_MIN_FLOWN_S}  # empty (NaN) for a run that flew less
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class Verify:
    """[verify]: the reliability `pipeline verify` checks and the confidence of its statements."""

    reliability: float = 0.99
    confidence: float = 0.95


@dataclass(frozen=True)
class Spec:
    """A validated study: fixed parameters, the sweep, dispersions, requirements and traces."""

    path: Path
    name: str
    description: str
    seed: int
    replicates: int
    fixed: dict[str, Any]  # parameter -> value, from the parameter tables (snr_db resolved)
    sweep: dict[str, list[Any]]  # parameter -> values, in the spec's order
    dispersions: tuple[Dispersion, ...]
    requirements: dict[str, float]
    trace_hz: int
    trace_replicates: int
    sampler: str = "random"  # how replicate r's dispersion draw is made (designs.SAMPLERS)
    correlations: tuple[Correlation, ...] = ()
    stopping: Stopping | None = None  # then replicates = max_replicates, and each case stops early
    sensitivity: Sensitivity | None = None  # then replicates = n (d + 2), the Saltelli design's rows
    rare_event: RareEvent | None = None  # then replicates = its most runs per case
    worst_case: WorstCase | None = None  # then replicates = budget
    verify: Verify = Verify()  # what `pipeline verify` checks (a [stopping] claim's own, when it has one)

    @property
    def adaptive(self) -> bool:
        """A design whose next runs depend on the last ones' results (pipeline/expand/adaptive.py)."""
        return bool(self.rare_event or self.worst_case)

    def case_values(self) -> list[dict[str, Any]]:
        """Every combination of the sweep (full factorial), in the spec's order."""
        names = list(self.sweep)
        return [dict(zip(names, combo)) for combo in itertools.product(*self.sweep.values())]


def suggest(key: str, allowed: list[str]) -> str:
    """' (did you mean X?)' for a near spelling, or the list of what is allowed."""
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else f"; allowed: {', '.join(sorted(allowed))}"


def read_toml(path: Path) -> dict[str, Any]:
    """The parsed TOML document (a UTF-8 byte-order mark, as some editors write, is skipped),
    or a SpecError that says why it cannot be read."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise SpecError(path, None, "no such file") from None
    except IsADirectoryError:
        raise SpecError(path, None, "is a folder, not a spec file") from None
    except OSError as err:
        raise SpecError(path, None, f"cannot be read: {err.strerror}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise SpecError(path, None, f"is not UTF-8 text (byte {err.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SpecError(path, None, f"not valid TOML: {err}") from None


def check_type(path: Path, key: str, name: str, value: Any) -> Any:
    """``value`` converted to the type of parameter ``name``, or a SpecError naming ``key``."""
    default = PARAMS[name].default if name in PARAMS else math.inf

    def number(v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise SpecError(path, key, f"must be a number, got {v!r}")
        if isinstance(v, float) and math.isnan(v):
            raise SpecError(path, key, "must be a number, got nan")
        return float(v)

    if name in VECTOR_FIELDS:
        if isinstance(value, list):
            if len(value) != 3:
                raise SpecError(path, key, f"must be one number or a list of 3, got {len(value)} items")
            return tuple(number(v) for v in value)
        return number(value)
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
    """One entry of [dispersions]: its distribution, arguments and ranges checked."""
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
    per_axis = table.get("per_axis", False)
    if not isinstance(per_axis, bool):
        raise SpecError(path, f"{key}.per_axis", f"must be true or false, got {per_axis!r}")
    if per_axis and name not in VECTOR_FIELDS:
        raise SpecError(path, f"{key}.per_axis", f"only a per-axis parameter ({', '.join(VECTOR_FIELDS)}) has axes")
    d = Dispersion(name, dist, tuple(args), per_axis)
    check_support(path, key, d)
    return d


def check_support(path: Path, key: str, d: Dispersion) -> None:
    """Refuse a distribution whose bulk (7 sigma, or its bounds) reaches invalid values."""
    lo, hi = d.ppf([1e-12, 1 - 1e-12])
    for end in (lo, hi):
        try:
            RunParams(**{d.name: float(end)})
        except ParamError as err:
            raise SpecError(path, key, f"can draw {end:.4g}, where {err.message}; narrow it or use "
                                       "truncnorm with low/high") from None


def parse_requirements(path: Path, doc: dict[str, Any]) -> dict[str, float]:
    """[requirements]: <metric>_max / <metric>_min bounds and the margin requirements."""
    allowed = [f"{m}_{s}" for m in METRICS for s in ("max", "min")] + list(MARGIN_REQUIREMENTS)
    given = doc.get("requirements", {})
    out = dict(DEFAULT_REQUIREMENTS)
    for k, v in given.items():
        if k not in allowed:
            raise SpecError(path, f"requirements.{k}", "unknown requirement" + suggest(k, allowed))
        if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
            raise SpecError(path, f"requirements.{k}", f"must be a number, got {v!r}")
        out[k] = float(v)
    return out


def parse_verify(path: Path, doc: dict[str, Any], stopping: Stopping | None) -> Verify:
    """[verify]: reliability and confidence, each in (0, 1). A [stopping] claim is judged by its
    design at its own reliability and confidence: they are the default, and [verify] may not differ."""
    table = table_of(path, doc, "verify", tuple(f.name for f in fields(Verify))) or {}
    claim = dict(zip(CLAIM_KEYS, stopping.claim)) if stopping and stopping.claim else {}
    values = {**asdict(Verify()), **claim}
    for key, value in table.items():
        values[key] = fraction(path, f"verify.{key}", value)
        if key in claim and values[key] != claim[key]:
            raise SpecError(path, f"verify.{key}", f"is {value!r}, but the [stopping] claim, which its design "
                                                   f"judges, has {claim[key]!r}; give one value")
    return Verify(**values)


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


def claims(name: str) -> set[str]:
    """The run parameters a spec name sets: snr_db sets both SNRs."""
    return {"sensor_snr_db", "thruster_snr_db"} if name == SNR_DB else {name}


def table_key(name: str) -> str:
    """The spec key of a parameter given in its table (``controller`` is ``controller.kind``)."""
    if name == SNR_DB:
        return f"noise.{SNR_DB}"
    table = PARAMS[name].metadata["table"]
    return f"{table}.{spec_key_of(table, name)}"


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


def spec_key(name: str, case: dict[str, Any]) -> str:
    """Where parameter ``name`` of a case was set: its sweep entry or its table key."""
    if name in case:
        return f"sweep.{name}"
    if name.endswith("_snr_db") and SNR_DB in case:
        return f"sweep.{SNR_DB}"
    return table_key(name)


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
    """The duration_s of each case; a dispersed one as its least value (its 1e-12 quantile)."""
    drawn = [d for d in spec.dispersions if d.name == "duration_s"]
    if drawn:
        return [float(drawn[0].ppf([1e-12])[0])] * len(spec.case_values())
    return [RunParams(**case_params(spec.fixed, c)).duration_s for c in spec.case_values()]


def check_measured(path: Path, spec: Spec) -> None:
    """A design's metric must be measured on every run it reads: osc_tilt_deg is empty for a run
    that flies less than 40 s (MODEL.md, "Oscillation"), which a search or an estimate cannot use."""
    used = []
    if spec.worst_case:
        used.append((f"worst_case.{'maximize' if spec.worst_case.maximize else 'minimize'}", spec.worst_case.metric))
    if spec.rare_event:
        used += [("rare_event.failure", m) for m, _, _ in spec.rare_event.conditions]
    if spec.stopping:
        used += [(f"stopping.mean_halfwidth.{m}", m) for m, _ in spec.stopping.mean_halfwidth]
    shortest = min(flight_durations(spec))
    for key, metric in used:
        if shortest < MEASURED_FROM_S.get(metric, 0.0):
            raise SpecError(path, key, f"{metric} is empty for a run that flies less than "
                                       f"{MEASURED_FROM_S[metric]:g} s, and some run here flies {shortest:g} s "
                                       "(simulation.duration_s): fly longer, or use another metric")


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
    parsed = tuple(parse_dispersion(path, n, t) for n, t in dispersions.items())
    trace_hz, trace_reps = parse_traces(path, doc)
    check_one_design(path, doc, doc["study"])
    stopping = parse_stopping(path, doc, METRICS)
    sensitivity = parse_sensitivity(path, doc, parsed)
    rare = parse_rare_event(path, doc, parsed, METRICS)
    worst = parse_worst_case(path, doc, parsed, METRICS)
    if stopping:
        replicates = stopping.max_replicates
    elif sensitivity:
        replicates = sensitivity.n * (len(columns(parsed)) + 2)
    elif rare:
        replicates = rare.max_runs
    elif worst:
        replicates = worst.budget
    spec = Spec(path, name, description, seed, replicates, fixed, sweep, parsed,
                parse_requirements(path, doc), trace_hz, trace_reps, parse_sampler(path, doc["study"]),
                parse_correlations(path, doc, parsed), stopping, sensitivity, rare, worst,
                parse_verify(path, doc, stopping))
    if spec.sensitivity and spec.correlations:
        c = spec.correlations[0]
        raise SpecError(path, "correlation", f"correlates {c.a} and {c.b}, but [sensitivity]'s Saltelli estimator "
                                             "(SALib) needs independent inputs: it would give the indices of the "
                                             "copula's independent factors under the parameters' names; drop the "
                                             "[[correlation]] or the [sensitivity]")
    check_cases(path, spec)
    check_measured(path, spec)
    for table in ("sensitivity", "rare_event"):  # a worst-case search just skips impossible vehicles
        if getattr(spec, table):
            check_box(path, table, parsed, [case_params(fixed, c) for c in spec.case_values()])
    return spec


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
    doc["requirements"] = dict(spec.requirements)
    doc["verify"] = asdict(spec.verify)
    doc["traces"] = {"hz": spec.trace_hz, "replicates": spec.trace_replicates}
    return doc


def plain(value: Any) -> Any:
    """A parameter value as TOML can write it (tuples become lists)."""
    if isinstance(value, tuple):
        return [plain(v) for v in value]
    return value
