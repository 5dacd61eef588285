"""Margins of every run and loop: computed once per distinct plant and gain set, loops stacked
(batched.py), across cores for large stores."""

from __future__ import annotations

import numpy as np
import pandas as pd
from joblib import Parallel, delayed, parallel_config
from threadpoolctl import threadpool_limits

from analysis.margins.batched import many_margins
from analysis.margins.loops import run_loops

# The run columns the linearised loops depend on (the controller kind is not one of them)
PLANT_COLUMNS = ["inertia_scale_xx", "inertia_scale_yy", "inertia_scale_zz", "mass_scale", "attitude_hz",
                 "position_hz", "gravity_m_s2", "kp_att", "kd_att", "kp_yaw", "kd_yaw", "kp_z", "kd_z",
                 "kp_xy", "kd_xy", "ki_xy", "ki_z"]
PLANTS_PER_PROCESS = 2000  # fewer plants take under a second in this process: no worker start-up to pay
MARGIN_COLUMNS = ["run_id", "loop", "gm_db", "gm_db_control", "pm_deg", "wgc_rad_s", "wpc_rad_s",
                  "delay_margin_s", "disk_margin", "stable", "meets_requirement"]


def plant_margins(plants: list[dict]) -> list[dict]:
    """Margins of the six loops of each plant, all loops stacked (batched.py; one BLAS thread)."""
    with threadpool_limits(limits=1):
        keys = [(p["plant"], name, loop) for p in plants for name, loop in run_loops(p).items()]
        return [{"plant": plant, "loop": name, **m}
                for (plant, name, _), m in zip(keys, many_margins([k[2] for k in keys]))]


def margins_table(runs: pd.DataFrame, gm_min_db: float = 6.0, pm_min_deg: float = 30.0,
            jobs: int = 2) -> pd.DataFrame:
    """One row per run and loop (``MARGIN_COLUMNS``); a loop meets the requirement when it is
    stable with GM >= gm_min_db and PM >= pm_min_deg. Runs without parameters are left out."""
    valid = runs.dropna(subset=PLANT_COLUMNS)[["run_id", *PLANT_COLUMNS]].copy()
    if valid.empty:
        return pd.DataFrame(columns=MARGIN_COLUMNS)
    valid["plant"] = valid.groupby(PLANT_COLUMNS, sort=False).ngroup()
    plants = valid.drop_duplicates("plant").drop(columns="run_id").to_dict("records")
    if jobs == 1 or len(plants) < PLANTS_PER_PROCESS:
        parts = [plant_margins(plants)]
    else:
        chunks = np.array_split(np.arange(len(plants)), jobs)
        with parallel_config(backend="loky", n_jobs=jobs, inner_max_num_threads=1):
            parts = Parallel()(delayed(plant_margins)([plants[i] for i in idx]) for idx in chunks)
    per_plant = pd.DataFrame([row for part in parts for row in part])
    out = valid[["run_id", "plant"]].merge(per_plant, on="plant").drop(columns="plant")
    out["meets_requirement"] = out["stable"] & (out["gm_db"] >= gm_min_db) & (out["pm_deg"] >= pm_min_deg)
    return out[MARGIN_COLUMNS].sort_values(["run_id", "loop"], kind="stable").reset_index(drop=True)
