"""Margins of every run and loop: computed once per distinct plant and gain set, loops stacked
(batched.py), across cores for large stores."""

from __future__ import annotations

import numpy as np
import pandas as pd
from joblib import Parallel, delayed, parallel_config
from threadpoolctl import threadpool_limits

from analysis.margins.batched import many_margins
from analysis.margins.linearise import run_loops
from pipeline.vocabulary import INERTIA_AXES

# The run columns the linearised loops depend on: the controller by its law only (the geometric
# laws linearise alike), the nominal vehicle and the engines for the canted engines' lateral force
PLANT_COLUMNS = [*(f"inertia_scale_{a}" for a in INERTIA_AXES), "mass_scale", "attitude_hz", "position_hz",
                 "gravity_m_s2", "kp_att", "kd_att", "kp_yaw", "kd_yaw", "kp_z", "kd_z", "kp_xy", "kd_xy", "ki_xy",
                 "ki_z", "controller", "mass_kg", *(f"inertia_kg_m2_{a}" for a in INERTIA_AXES), "engine_geometry"]
# the engine geometry's own columns: the msl numbers, or a custom geometry's rows (empty for msl)
ENGINE_COLUMNS = ["engine_radius_m", "engine_height_m", "engine_spread_deg", "engine_cant_deg",
                  "engine_positions_m", "engine_directions"]
# and, for the runs that fly the Kalman filter, what sets its steady-state gain (filtered.py)
FILTER_COLUMNS = ["estimator", "kalman_accel_m_s2", "kalman_ang_accel_rad_s2", "noise_model", "sensor_snr_db",
                  "position_sigma_m", "velocity_sigma_m_s", "angle_sigma_rad", "rate_sigma_rad_s", "trajectory",
                  "radius_m", "period_s", "altitude_m"]
PLANTS_PER_PROCESS = 2000  # fewer plants take under a second in this process: no worker start-up to pay
FILTERED_PER_PROCESS = 25  # a plant that flies the filter costs ~0.1 s (its lateral loops' frequency response)
MARGIN_COLUMNS = ["run_id", "loop", "gm_db", "gm_low_db", "gm_db_control", "pm_deg", "wgc_rad_s", "wpc_rad_s",
                  "delay_margin_s", "disk_margin", "stable", "meets_requirement"]


def plant_margins(plants: list[dict]) -> list[dict]:
    """Margins of the six loops of each plant, all loops stacked (batched.py; one BLAS thread)."""
    with threadpool_limits(limits=1):
        keys = [(p["plant"], name, loop) for p in plants for name, loop in run_loops(p).items()]
        return [{"plant": plant, "loop": name, **m}
                for (plant, name, _), m in zip(keys, many_margins([k[2] for k in keys]))]


def plant_rows(runs: pd.DataFrame) -> pd.DataFrame:
    """run_id and the columns the loops depend on, the controller as its law; the filter's
    columns blank for the runs that do not fly it (a store of older code has no estimator
    column: none do), so their plants group as before."""
    valid = runs[["run_id", *PLANT_COLUMNS, *ENGINE_COLUMNS]].copy()
    valid["controller"] = valid["controller"].where(valid["controller"] == "linear", "geometric")
    filtered = runs["estimator"] == "kalman" if "estimator" in runs else pd.Series(False, index=runs.index)
    for c in FILTER_COLUMNS:
        column = runs[c] if c in runs else pd.Series(None, index=runs.index, dtype=object)
        valid[c] = column.astype(object).where(filtered, None)
    return valid


def margins_table(runs: pd.DataFrame, gm_min_db: float = 6.0, pm_min_deg: float = 30.0,
            jobs: int = 2) -> pd.DataFrame:
    """One row per run and loop (``MARGIN_COLUMNS``); a loop meets the requirement when it is
    stable with GM >= gm_min_db, a lower gain margin (where it has one) <= -gm_min_db and
    PM >= pm_min_deg. Runs without parameters are left out."""
    valid = plant_rows(runs.dropna(subset=PLANT_COLUMNS))
    if valid.empty:
        return pd.DataFrame(columns=MARGIN_COLUMNS)
    valid["plant"] = valid.groupby(PLANT_COLUMNS + ENGINE_COLUMNS + FILTER_COLUMNS, sort=False,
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
    out = valid[["run_id", "plant"]].merge(per_plant, on="plant").drop(columns="plant")
    out["meets_requirement"] = (out["stable"] & (out["gm_db"] >= gm_min_db) & (out["pm_deg"] >= pm_min_deg)
                                & ~(out["gm_low_db"] > -gm_min_db))  # NaN: no lower margin to meet
    return out[MARGIN_COLUMNS].sort_values(["run_id", "loop"], kind="stable").reset_index(drop=True)
