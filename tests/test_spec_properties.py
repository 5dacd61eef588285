"""Property-based: every valid spec expands, runs, counts, analyzes and reports; every broken one is
refused with exit 2, the key named and nothing written.

Specs are drawn from the spec schema: any sweepable parameter, scalar or vector (inertia_scale as one
number or three), fixed, swept or dispersed (never two of these), with short runs at 500-1000 Hz.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import tempfile
from pathlib import Path

import pandas as pd
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import examples

import analysis
from pipeline.cli import main
from pipeline.commands.run import run_study
from pipeline.commands.status import store_status
from pipeline.expand.cases import cases
from pipeline.spec import load_spec
from pipeline.spec.parameters import PARAMS, table_key

QUIET = {"quiet": True, "say": lambda s: None}


def grid(lo: float, hi: float):
    """A float in [lo, hi] on a 1e-3 grid (distinct sweep values stay distinct)."""
    return st.integers(round(lo * 1000), round(hi * 1000)).map(lambda k: k / 1000)


VALUES = {  # parameter: strategy of one valid value
    "controller": st.sampled_from(["linear", "geometric", "weighted_geometric"]),
    "trajectory": st.sampled_from(["circle", "hover"]),
    "kp_xy": grid(0.05, 0.4), "kd_xy": grid(0.3, 1.5), "kp_z": grid(0.3, 1.0), "kd_z": grid(0.8, 2.0),
    "kp_att": grid(2.0, 6.0), "kd_att": grid(2.0, 5.0), "kp_yaw": grid(0.5, 2.0), "kd_yaw": grid(1.0, 3.0),
    "weight": grid(0.0, 10.0), "mass_scale": grid(0.85, 1.15),
    "inertia_scale": st.one_of(grid(0.8, 1.2), st.lists(grid(0.9, 1.1), min_size=3, max_size=3)),
    "snr_db": st.sampled_from([math.inf, 60.0, 30.0]), "sensor_snr_db": st.sampled_from([math.inf, 50.0]),
    "thruster_snr_db": st.sampled_from([math.inf, 40.0]), "position_sigma_m": grid(0.0, 0.05),
    "radius_m": grid(5.0, 15.0), "period_s": grid(20.0, 40.0), "altitude_m": grid(10.0, 30.0),
    "thrust_max_n": grid(2500.0, 3500.0), "engine_cant_deg": grid(10.0, 30.0),
    "gravity_m_s2": grid(3.0, 4.0), "dynamics_hz": st.sampled_from([500, 1000]),
    "estimator": st.sampled_from(["none", "kalman"]), "kalman_accel_m_s2": grid(0.01, 1.0),
    "kalman_ang_accel_rad_s2": grid(0.01, 1.0),
}
DISPERSIONS = {  # parameter: its valid distributions
    "mass_scale": st.sampled_from([{"dist": "uniform", "low": 0.9, "high": 1.1},
                                   {"dist": "normal", "mean": 1.0, "std": 0.03}]),
    "kp_z": st.just({"dist": "normal", "mean": 0.64, "std": 0.02}),
    "inertia_scale": st.sampled_from([
        {"dist": "truncnorm", "mean": 1.0, "std": 0.1, "low": 0.8, "high": 1.2, "per_axis": True},
        {"dist": "uniform", "low": 0.9, "high": 1.1}]),
    "radius_m": st.just({"dist": "uniform", "low": 8.0, "high": 12.0}),
    "thruster_snr_db": st.just({"dist": "uniform", "low": 40.0, "high": 80.0}),
}


def claims(name: str) -> set[str]:
    return {"sensor_snr_db", "thruster_snr_db"} if name == "snr_db" else {name}


def put_fixed(doc: dict, name: str, value) -> None:
    table, key = table_key(name).split(".")
    doc.setdefault(table, {})[key] = value


@st.composite
def valid_specs(draw) -> dict:
    """A spec document that load_spec accepts: each parameter in one place at most."""
    doc = {"study": {"name": "prop", "seed": draw(st.integers(0, 10**6)), "replicates": draw(st.integers(1, 3))},
           "simulation": {"duration_s": draw(st.sampled_from([0.2, 0.6, 1.0]))}}
    used: set[str] = set()
    names = draw(st.permutations(sorted(VALUES)))
    n_sweep, n_disp, n_fixed = draw(st.integers(0, 2)), draw(st.integers(0, 2)), draw(st.integers(0, 3))

    def free(name: str) -> bool:
        return not claims(name) & used

    for name in [n for n in names if free(n)][:n_sweep]:
        if free(name):
            doc.setdefault("sweep", {})[name] = draw(st.lists(VALUES[name], min_size=1, max_size=2,
                                                              unique_by=repr))
            used.update(claims(name))
    for name in [n for n in draw(st.permutations(sorted(DISPERSIONS))) if free(n)][:n_disp]:
        doc.setdefault("dispersions", {})[name] = draw(DISPERSIONS[name])
        used.update(claims(name))
    for name in [n for n in names if free(n)][:n_fixed]:
        if free(name):
            put_fixed(doc, name, draw(VALUES[name]))
            used.update(claims(name))
    if "dynamics_hz" not in used:
        doc["simulation"]["dynamics_hz"] = 500
    if "dispersions" in doc and draw(st.booleans()):
        doc["study"]["sampler"] = draw(st.sampled_from(["lhs", "sobol"]))
    if draw(st.booleans()):
        doc["traces"] = {"hz": 10, "replicates": 1}
    if draw(st.booleans()):
        doc["requirements"] = {"mse_z_max": draw(grid(0.001, 1.0))}
    return doc


def distinct_inertia(doc: dict) -> bool:
    """A sweep that lists inertia_scale as 1.0 and [1.0, 1.0, 1.0] is refused as one case twice."""
    values = doc.get("sweep", {}).get("inertia_scale", [])
    expanded = {tuple(v) if isinstance(v, list) else (v, v, v) for v in values}
    return len(expanded) == len(values)


@contextlib.contextmanager
def inside(folder: Path):
    old = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(old)


@settings(max_examples=examples(25), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(valid_specs().filter(distinct_inertia))
def test_every_valid_spec_runs_counts_analyzes_and_reports(doc):
    with tempfile.TemporaryDirectory() as tmp, inside(Path(tmp)):
        path = Path(tmp) / "spec.toml"
        path.write_text(tomli_w.dumps(doc))
        spec = load_spec(path)
        n_runs = sum(c.replicates for c in cases(spec))
        assert main(["expand", str(path)]) == 0
        store = Path(tmp) / "store"
        run_study(path, store, jobs=1, **QUIET)
        counts = store_status(store, say=lambda s: None)
        assert counts["expected"] == counts["done"] == n_runs and counts["missing"] == 0
        assert counts["ok"] + counts["diverged"] + counts["error"] == n_runs
        assert main(["report", str(store), "--jobs", "1"]) == 0
        runs = analysis.load(store)
        assert len(runs) == n_runs
        summary = pd.read_csv(store / "analysis" / "summary.csv")
        assert summary["n"].sum() == n_runs and len(summary) == len(cases(spec))
        margins = pd.read_parquet(store / "analysis" / "margins.parquet")
        assert len(margins) == 6 * int(runs["mass_scale"].notna().sum())
        assert (store / "analysis" / "report.md").stat().st_size > 0


def break_spec(doc: dict, how: str, target: str) -> tuple[dict, str]:
    """The document broken one way; returns it and the key its error must name."""
    doc = {k: (dict(v) if isinstance(v, dict) else v) for k, v in doc.items()}
    if how == "unknown key":
        doc.setdefault("vehicle", {})["mas_kg"] = 2000.0
        return doc, "vehicle.mas_kg"
    if how == "wrong type":
        put_fixed(doc, "mass_kg", "heavy")
        return doc, "vehicle.mass_kg"
    if how == "out of range":
        doc.setdefault("vehicle", {})["thrust_max_n"] = -1.0
        return doc, "vehicle.thrust_max_n"
    if how == "rates":
        doc["simulation"] = {**doc["simulation"], "attitude_hz": 7}
        doc.get("sweep", {}).pop("dynamics_hz", None)
        return doc, "simulation.attitude_hz"
    if how == "replicates":
        doc["study"] = {**doc["study"], "replicates": 0}
        return doc, "study.replicates"
    if how == "empty sweep":
        doc.setdefault("sweep", {})[target] = []
        return doc, f"sweep.{target}"
    if how == "dispersion":
        for table in doc.values():
            if isinstance(table, dict):
                table.pop("mass_scale", None)
        doc["dispersions"] = {"mass_scale": {"dist": "normal", "mean": 1.0, "std": -0.1}}
        return doc, "dispersions.mass_scale.std"
    # fixed and swept: the sweep is read after the tables, so the sweep's key is the one named
    value = doc.get("sweep", {}).get(target)
    put_fixed(doc, target, value[0] if value else VALUES_DEFAULT.get(target, 1.0))
    doc.setdefault("sweep", {})[target] = value or [VALUES_DEFAULT.get(target, 1.0)]
    return doc, f"sweep.{target}"


VALUES_DEFAULT = {n: f.default for n, f in PARAMS.items() if isinstance(f.default, (int, float, str))}


@settings(max_examples=examples(60), deadline=None)
@given(valid_specs(), st.sampled_from(["unknown key", "wrong type", "out of range", "rates", "replicates",
                                       "empty sweep", "dispersion", "fixed and swept"]),
       st.sampled_from(["kp_xy", "mass_scale", "controller", "sensor_snr_db", "radius_m"]))
def test_every_broken_spec_exits_2_naming_the_key_and_writes_nothing(doc, how, target):
    broken, key = break_spec(doc, how, target)
    with tempfile.TemporaryDirectory() as tmp, inside(Path(tmp)):
        path = Path(tmp) / "spec.toml"
        path.write_text(tomli_w.dumps(broken))
        with contextlib.redirect_stderr(io.StringIO()) as err:
            code = main(["run", str(path)])
        message = err.getvalue()
        assert code == 2, message
        assert key in message or (how == "fixed and swept" and table_key(target) in message), message
        assert "Traceback" not in message
        assert [p.name for p in Path(tmp).iterdir()] == ["spec.toml"]  # no data/ folder, nothing
