"""Every table of a store's analysis, computed from its runs and its frozen study."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from analysis.store import case_columns, dispersed_columns, load, study
from analysis.margins.outcomes import GM_BANDS, by_band, stability_boundary
from analysis.margins.table import margins_table
from analysis.stats.drivers import drivers
from analysis.stats.paired import paired
from analysis.stats.summary import in_sweep_order, summary
from analysis.stats.table1 import notes, table1

NUMERIC_SWEEPS = ("kp_xy", "kd_xy", "kp_z", "kd_z", "kp_att", "kd_att", "kp_yaw", "kd_yaw", "weight",
                  "snr_db", "mass_scale")


@dataclass
class Analysis:
    """The tables of one store (an empty DataFrame where a table does not apply)."""

    name: str
    case_cols: list[str]
    requirements: dict[str, float]
    runs: pd.DataFrame = field(repr=False)
    summary: pd.DataFrame = field(repr=False)
    margins: pd.DataFrame = field(repr=False)
    paired: pd.DataFrame = field(repr=False)
    table1: pd.DataFrame = field(repr=False)
    table1_notes: list[str] = field(repr=False)
    drivers: pd.DataFrame = field(repr=False)
    pm_bands: pd.DataFrame = field(repr=False)
    gm_bands: pd.DataFrame = field(repr=False)
    boundary: pd.DataFrame = field(repr=False)

    def files(self) -> dict[str, pd.DataFrame]:
        """The tables written to analysis/, by file name."""
        return {"summary.csv": self.summary, "paired.csv": self.paired, "table1.csv": self.table1,
                "drivers.csv": self.drivers, "margins_by_pm.csv": self.pm_bands,
                "margins_by_gm.csv": self.gm_bands, "stability_boundary.csv": self.boundary}


def analyze(store: str | Path, jobs: int = 2, runs: pd.DataFrame | None = None) -> Analysis:
    """Compute every table of the store at ``store`` (of its study's rows, ``load(store)``,
    unless they are given)."""
    doc = study(store)
    runs = load(store) if runs is None else runs
    cases = case_columns(doc)
    req = dict(doc.get("requirements", {}))
    summ = summary(runs, cases, req, doc.get("sweep"))
    marg = margins_table(runs, req.get("gm_db_min", 6.0), req.get("pm_deg_min", 30.0), jobs)
    controllers = doc.get("sweep", {}).get("controller")
    pairs = in_sweep_order(pd.concat([paired(runs, cases, "controller", m, controllers)
                                      for m in ("mse_x", "mse_y", "mse_z")], ignore_index=True),
                           doc.get("sweep")) if "controller" in cases else pd.DataFrame()
    t1 = table1(summ)
    varied = dispersed_columns(doc, runs) + [c for c in cases if c in NUMERIC_SWEEPS]
    grid = {"kp_xy", "kd_xy"} <= set(cases)
    return Analysis(
        name=doc["study"]["name"], case_cols=cases, requirements=req, runs=runs, summary=summ,
        margins=marg, paired=pairs, table1=t1, table1_notes=notes(t1) if not t1.empty else [],
        drivers=drivers(runs, varied, "controller" if "controller" in cases else None),
        pm_bands=by_band(runs, marg, "pm_deg"), gm_bands=by_band(runs, marg, "gm_db", GM_BANDS),
        boundary=stability_boundary(runs, marg) if grid else pd.DataFrame())
