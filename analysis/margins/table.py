"""Margins of every run and loop: computed once per distinct plant and gain set, loops stacked
(batched.py), across cores for large stores. A run with ``fuel_depletion`` also gets its loops'
margins at its end mass (phases.py), in the same row: the columns ending in ``_end``, empty for the
other runs; the columns without the suffix are the margins at the start, as always."""

from __future__ import annotations

import numpy as np
import pandas as pd
from joblib import Parallel, delayed, parallel_config
from threadpoolctl import threadpool_limits

from analysis.margins.batched import many_margins
from analysis.margins.linearise import run_loops
from analysis.margins.phases import at_end, burns_fuel
from pipeline.sim.params import RunParams, stored_columns
from pipeline.spec.study import MARGIN_REQUIREMENTS
from pipeline.store.row import parameter_values

# The run columns the linearised loops depend on: the controller by its law only (the geometric
# laws linearise alike), the nominal vehicle and the engines for the canted engines' lateral force
PLANT_COLUMNS = [*stored_columns("inertia_scale"), "mass_scale", "attitude_hz", "position_hz",
                 "gravity_m_s2", "kp_att", "kd_att", "kp_yaw", "kd_yaw", "kp_z", "kd_z", "kp_xy", "kd_xy", "ki_xy",
                 "ki_z", "controller", "mass_kg", *stored_columns("inertia_kg_m2"), "engine_geometry"]
# the engine geometry's own columns: the msl numbers, or a custom geometry's rows (empty for msl)
ENGINE_COLUMNS = ["engine_radius_m", "engine_height_m", "engine_spread_deg", "engine_cant_deg",
                  "engine_positions_m", "engine_directions"]
# and, for the runs that fly the Kalman filter, what sets its steady-state gain (filtered.py)
FILTER_COLUMNS = ["estimator", "kalman_accel_m_s2", "kalman_ang_accel_rad_s2", "noise_model", "sensor_snr_db",
                  "position_sigma_m", "velocity_sigma_m_s", "angle_sigma_rad", "rate_sigma_rad_s", "trajectory",
                  "radius_m", "period_s", "altitude_m"]
TRAJECTORY_COLUMNS = ["trajectory", "radius_m", "period_s"]  # of those, what a fuel burn's end mass needs too
# the campaign's parameters that move the loops (the flown engines, lag, delay, latency, fuel burn), at
# their defaults in a store of older code that has no such column
CAMPAIGN_COLUMNS = ["dynamics_hz", "actuator_tau_s", "actuator_delay_s", "sensor_latency_s", "engine_out",
                    "engine_out_s", "allocation", "fuel_depletion", "duration_s", "isp_s",
                    *(c for name in ("thrust_scale", "misalignment_deg", "cg_offset_m") for c in stored_columns(name))]
CAMPAIGN_DEFAULTS = {c: parameter_values(RunParams())[c] for c in CAMPAIGN_COLUMNS}
PLANTS_PER_PROCESS = 2000  # fewer plants take under a second in this process: no worker start-up to pay
FILTERED_PER_PROCESS = 25  # a plant that flies the filter costs ~0.1 s (its lateral loops' frequency response)
PHASE_COLUMNS = ["gm_db", "gm_low_db", "gm_db_control", "pm_deg", "wgc_rad_s", "wpc_rad_s", "delay_margin_s",
                 "disk_margin", "stable", "meets_requirement"]
"""A loop's margins at one mass: at the start without a suffix, at the end mass with ``_end``."""
MARGIN_COLUMNS = ["run_id", "loop", *PHASE_COLUMNS, *(f"{c}_end" for c in PHASE_COLUMNS)]


def plant_margins(plants: list[dict]) -> list[dict]:
    """Margins of the six loops of each plant, all loops stacked (batched.py; one BLAS thread); a
    plant that burns fuel also at its end mass (its ``phase`` "end")."""
    with threadpool_limits(limits=1):
        vehicles = [(p, "start") for p in plants] + [(at_end(p), "end") for p in plants if burns_fuel(p)]
        keys = [(p["plant"], phase, name, loop) for p, phase in vehicles for name, loop in run_loops(p).items()]
        return [{"plant": plant, "phase": phase, "loop": name, **m}
                for (plant, phase, name, _), m in zip(keys, many_margins([k[3] for k in keys]))]


def meets(m: pd.DataFrame, gm_min_db: float | None, pm_min_deg: float | None) -> pd.Series:
    """Stable with GM >= gm_min_db, a lower gain margin (where there is one) <= -gm_min_db and PM >=
    pm_min_deg; a requirement the study does not have (None: ``defaults = false``) is not judged."""
    ok = m["stable"].astype(bool)
    if gm_min_db is not None:
        ok &= (m["gm_db"] >= gm_min_db) & ~(m["gm_low_db"] > -gm_min_db)  # NaN: no lower margin to meet
    if pm_min_deg is not None:
        ok &= m["pm_deg"] >= pm_min_deg
    return ok


def plant_rows(runs: pd.DataFrame) -> pd.DataFrame:
    """run_id and the columns the loops depend on, the controller as its law; the filter's
    columns blank for the runs that do not fly it (a store of older code has no estimator
    column: none do), so their plants group as before."""
    valid = runs[["run_id", *PLANT_COLUMNS, *ENGINE_COLUMNS]].copy()
    valid["controller"] = valid["controller"].where(valid["controller"] == "linear", "geometric")
    for c, default in CAMPAIGN_DEFAULTS.items():
        valid[c] = runs[c] if c in runs else default
    # the flight's length matters only for a failure within it and for the fuel burnt
    valid["duration_s"] = valid["duration_s"].where((valid["engine_out"] >= 0) | valid["fuel_depletion"].astype(bool))
    filtered = runs["estimator"] == "kalman" if "estimator" in runs else pd.Series(False, index=runs.index)
    burning = valid["fuel_depletion"].astype(bool)  # the trajectory sets the fuel burnt (phases.py)
    for c in FILTER_COLUMNS:
        column = runs[c] if c in runs else pd.Series(None, index=runs.index, dtype=object)
        valid[c] = column.astype(object).where(filtered | burning if c in TRAJECTORY_COLUMNS else filtered, None)
    return valid


def margins_table(runs: pd.DataFrame, gm_min_db: float | None = MARGIN_REQUIREMENTS["gm_db_min"],
                  pm_min_deg: float | None = MARGIN_REQUIREMENTS["pm_deg_min"],
                  jobs: int = 2) -> pd.DataFrame:
    """One row per run and loop (``MARGIN_COLUMNS``); a loop meets the requirement (``meets``) at
    the start mass, and with fuel burn at the end mass (``_end``). Runs without parameters are left out."""
    valid = plant_rows(runs.dropna(subset=PLANT_COLUMNS))
    if valid.empty:
        return pd.DataFrame(columns=MARGIN_COLUMNS)
    valid["plant"] = valid.groupby(PLANT_COLUMNS + ENGINE_COLUMNS + FILTER_COLUMNS + CAMPAIGN_COLUMNS, sort=False,
                                   dropna=False).ngroup()
    plants = valid.drop_duplicates("plant").drop(columns="run_id").to_dict("records")
    filtered = sum(p["estimator"] == "kalman" for p in plants)
    if jobs == 1 or (len(plants) < PLANTS_PER_PROCESS and filtered < FILTERED_PER_PROCESS):
        parts = [plant_margins(plants)]
    else:
        chunks = np.array_split(np.arange(len(plants)), jobs)
        with parallel_config(backend="loky", n_jobs=jobs, inner_max_num_threads=1):
            parts = Parallel()(delayed(plant_margins)([plants[i] for i in idx]) for idx in chunks)
    per_plant = pd.DataFrame([row for part in parts for row in part])
    per_plant["meets_requirement"] = meets(per_plant, gm_min_db, pm_min_deg)
    start = per_plant[per_plant["phase"] == "start"].drop(columns="phase")
    end = per_plant[per_plant["phase"] == "end"].drop(columns="phase").set_index(["plant", "loop"])
    both = start.join(end.add_suffix("_end"), on=["plant", "loop"])
    for c in ("stable_end", "meets_requirement_end"):  # empty for the runs without fuel burn
        both[c] = both[c].astype("boolean")
    out = valid[["run_id", "plant"]].merge(both, on="plant").drop(columns="plant")
    return out[MARGIN_COLUMNS].sort_values(["run_id", "loop"], kind="stable").reset_index(drop=True)
