"""Margins against outcomes: what the linear margins say beside what the nonlinear runs did."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.inference.intervals import mean_interval, proportion_interval
from pipeline.vocabulary import ATTITUDE_AXES, MSE_METRICS, POSITION_AXES

LOOP_METRIC = {**dict(zip(POSITION_AXES, MSE_METRICS)), **dict.fromkeys(ATTITUDE_AXES, "max_tilt_deg")}
"""The metric each loop's margins are set beside: its axis's tracking error, the tilt for attitude."""
PM_BANDS = [-np.inf, 0.0, 15.0, 30.0, 45.0, 60.0, np.inf]
GM_BANDS = [-np.inf, 0.0, 3.0, 6.0, 10.0, 20.0, np.inf]


def by_band(runs: pd.DataFrame, margins: pd.DataFrame, column: str = "pm_deg",
            bands: list[float] = PM_BANDS) -> pd.DataFrame:
    """Per loop and margin band: runs, divergence rate (exact interval) and the loop's metric."""
    joined = margins.merge(runs[["run_id", "status", *set(LOOP_METRIC.values())]], on="run_id")
    joined["band"] = pd.cut(joined[column], bands, right=False)
    rows = []
    for (loop, band), g in joined.groupby(["loop", "band"], observed=True, sort=True):
        p, lo, hi = proportion_interval(int((g["status"] == "diverged").sum()), len(g))
        metric = LOOP_METRIC[loop]
        mean, mlo, mhi = mean_interval(g.loc[g["status"] == "ok", metric].to_numpy(float))
        rows.append({"loop": loop, f"{column}_band": str(band), "n": len(g), "unstable": int((~g["stable"]).sum()),
                     "p_diverge": p, "p_diverge_lo": lo, "p_diverge_hi": hi, "metric": metric,
                     "mean_ok": mean, "mean_ok_lo": mlo, "mean_ok_hi": mhi})
    return pd.DataFrame(rows)


def stability_boundary(runs: pd.DataFrame, margins: pd.DataFrame, x: str = "kp_xy", y: str = "kd_xy",
                       by: str = "controller", osc_limit: float = 3.0) -> pd.DataFrame:
    """Per (by, x, y) cell: is every loop predicted stable, what fraction of runs diverged, and
    what fraction ended ok but kept oscillating (osc_tilt_deg above ``osc_limit``)."""
    stable = margins.groupby("run_id")["stable"].all().rename("predicted_stable")
    meets = margins.groupby("run_id")["meets_requirement"].all().rename("meets_requirement")
    joined = runs.set_index("run_id").join(stable).join(meets).reset_index()
    keys = [k for k in (by, x, y) if k in joined]
    osc = joined["osc_tilt_deg"] if "osc_tilt_deg" in joined else pd.Series(0.0, index=joined.index)
    joined = joined.assign(_oscillates=(joined["status"] == "ok") & (osc > osc_limit))
    out = joined.groupby(keys, sort=True).agg(
        n=("run_id", "size"), predicted_stable=("predicted_stable", "all"),
        meets_requirement=("meets_requirement", "all"),
        diverged=("status", lambda s: float((s == "diverged").mean())),
        oscillating=("_oscillates", "mean"), mse_x=("mse_x", "mean")).reset_index()
    out["agrees"] = out["predicted_stable"] == (out["diverged"] < 0.5)
    # the linear verdict against the nonlinear one: unstable <=> most runs diverge or keep oscillating
    out["agrees_with_oscillation"] = out["predicted_stable"] == (out["diverged"] + out["oscillating"] < 0.5)
    return out
