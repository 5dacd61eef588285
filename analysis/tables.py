"""Every table of a store's analysis, computed from its runs and its frozen study."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from analysis.design_tables import adaptive_tables, not_a_sample, sequential_summary, stopping_table
from analysis.margins.outcomes import GM_BANDS, by_band, stability_boundary
from analysis.margins.table import margins_table
from analysis.stats.failed_vs_passed import COLUMNS as DRIVER_COLUMNS, by_quintile, failure_drivers
from analysis.stats.landing import landing_table
from analysis.stats.options import option_effects, paper_cases, snr_limits
from analysis.stats.paired import paired
from analysis.stats.rank_correlations import drivers
from analysis.stats.sensitivity import sobol_indices
from analysis.stats.summary import in_sweep_order, summary
from analysis.stats.table1 import flight_values, notes, table1
from analysis.stored import case_columns, dispersed_columns, load, study
from pipeline.expand.rare_event import in_failure_set
from pipeline.sim.params import stored_columns
from pipeline.spec.joint import column_names
from pipeline.spec.load import load_spec
from pipeline.spec.study import Spec
from pipeline.vocabulary import MSE_METRICS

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
    failure_drivers: pd.DataFrame = field(repr=False)
    quintiles: pd.DataFrame = field(repr=False)  # per case: failure rate per quintile of its strongest driver
    sensitivity: pd.DataFrame = field(repr=False)
    stopping: pd.DataFrame = field(repr=False)  # [stopping]: where each case closed, and why
    rare_event: pd.DataFrame = field(repr=False)  # [rare_event]: p_fail per case, and its levels
    worst_case: pd.DataFrame = field(repr=False)  # [worst_case]: the worst run per case
    options: pd.DataFrame = field(repr=False)  # what a swept estimator or integral action buys
    snr_limits: pd.DataFrame = field(repr=False)  # P(fail) per SNR, and down to which SNR none failed
    landing: pd.DataFrame = field(repr=False)  # a descent's footprint and P(safe landing) per case
    dispersed: list[str] = field(default_factory=list)  # the dispersed parameters' columns
    rare_metric: str = ""  # the metric of a [rare_event] failure

    def label(self, case: Mapping[str, Any]) -> str:
        """A case (a row with its swept values) as those values, or 'all runs' for a study that sweeps nothing."""
        return ", ".join(f"{c}={case[c]}" for c in self.case_cols) or "all runs"

    def of_case(self, table: pd.DataFrame, case: Mapping[str, Any]) -> pd.DataFrame:
        """The rows of ``table`` (runs or a per-case table) of the case whose swept values are ``case``'s."""
        keep = np.logical_and.reduce([table[c] == case[c] for c in self.case_cols]) if self.case_cols else slice(None)
        return table[keep]

    def files(self) -> dict[str, pd.DataFrame]:
        """The tables written to analysis/, by file name."""
        return {"summary.csv": self.summary, "paired.csv": self.paired, "table1.csv": self.table1,
                "drivers.csv": self.drivers, "margins_by_pm.csv": self.pm_bands,
                "margins_by_gm.csv": self.gm_bands, "stability_boundary.csv": self.boundary,
                "failure_drivers.csv": self.failure_drivers, "failure_by_quintile.csv": self.quintiles,
                "sensitivity.csv": self.sensitivity, "stopping.csv": self.stopping,
                "rare_event.csv": self.rare_event, "worst_case.csv": self.worst_case,
                "options.csv": self.options, "snr_limits.csv": self.snr_limits, "landing.csv": self.landing}


def analyze(store: str | Path, jobs: int = 2, runs: pd.DataFrame | None = None) -> Analysis:
    """Compute every table of the store at ``store`` (of its study's rows, ``load(store)``,
    unless they are given)."""
    doc = study(store)
    runs = load(store) if runs is None else runs
    spec = load_spec(Path(store) / "study.toml")
    if spec.rare_event:
        runs = runs.assign(in_failure_set=[in_failure_set(row, spec.rare_event)
                                           for row in runs.to_dict("records")])
    cases = case_columns(doc)
    req = dict(spec.requirements)
    summ = summary(runs, cases, req, doc.get("sweep"))
    stops = stopping_table(spec, runs) if spec.stopping else pd.DataFrame()
    sample = not (spec.adaptive or spec.sensitivity)  # their points are chosen, not drawn
    if not sample:
        summ = not_a_sample(summ)
    elif spec.stopping:
        summ = sequential_summary(summ, runs, stops)
    marg = margins_table(runs, req.get("gm_db_min"), req.get("pm_deg_min"), jobs)
    controllers = doc.get("sweep", {}).get("controller")
    pairs = in_sweep_order(pd.concat([paired(runs, cases, "controller", m, controllers)
                                      for m in MSE_METRICS], ignore_index=True),
                           doc.get("sweep")) if "controller" in cases else pd.DataFrame()
    t1 = table1(paper_cases(summ, runs), flight_values(runs))
    dispersed = dispersed_columns(doc, runs)
    varied = dispersed + [c for c in cases if c in NUMERIC_SWEEPS]
    grid = {"kp_xy", "kd_xy"} <= set(cases)
    fail = failure_drivers(runs, cases, dispersed, req, correlated_columns(spec)) if sample \
        else pd.DataFrame(columns=[*cases, *DRIVER_COLUMNS])
    return Analysis(
        name=doc["study"]["name"], case_cols=cases, requirements=req, runs=runs, summary=summ,
        margins=marg, paired=pairs, table1=t1, table1_notes=notes(t1) if not t1.empty else [],
        drivers=drivers(runs, varied, "controller" if "controller" in cases else None),
        pm_bands=by_band(runs, marg, "pm_deg"), gm_bands=by_band(runs, marg, "gm_db", GM_BANDS),
        boundary=stability_boundary(runs, marg, osc_limit=req.get("osc_tilt_deg_max", 3.0)) if grid
        else pd.DataFrame(),
        failure_drivers=fail,
        quintiles=quintiles_per_case(runs, cases, fail, req),
        sensitivity=sobol_indices(runs, cases, column_names(spec.dispersions), spec.replicates, spec.seed)
        if spec.sensitivity else pd.DataFrame(),
        stopping=stops,
        **adaptive_tables(spec, runs), dispersed=dispersed,
        options=option_effects(runs, summ, cases) if not spec.adaptive else pd.DataFrame(),
        snr_limits=snr_limits(summ, cases) if not spec.adaptive else pd.DataFrame(),
        landing=in_sweep_order(landing_table(runs, cases, req), doc.get("sweep")) if sample else pd.DataFrame(),
        rare_metric=spec.rare_event.conditions[0][0] if spec.rare_event else "")


def quintiles_per_case(runs: pd.DataFrame, case_cols: list[str], fail: pd.DataFrame,
                       requirements: dict[str, float]) -> pd.DataFrame:
    """failure_by_quintile.csv: within each case, the failure rate per quintile of that case's
    strongest driver (``failure_drivers`` gives it first): the cases a study compares are never
    pooled into one quintile."""
    parts = []
    groups = runs.groupby(case_cols, sort=False, dropna=False) if case_cols else [((), runs)]
    for key, g in groups:
        where = dict(zip(case_cols, key if isinstance(key, tuple) else (key,)))
        drivers_here = fail
        for column, value in where.items():
            drivers_here = drivers_here[(drivers_here[column] == value)
                                        | (drivers_here[column].isna() & pd.isna(value))]
        if not drivers_here.empty:
            q = by_quintile(g, drivers_here["parameter"].iloc[0], requirements)
            parts.append(q.assign(**where)[[*case_cols, *q.columns]])
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


def correlated_columns(spec: Spec) -> dict[str, list[str]]:
    """Each dispersed column's partners in the [[correlation]] copula (a vector's elements named
    by their columns)."""
    out: dict[str, list[str]] = {}
    for c in spec.correlations:
        for a, b in ((c.a, c.b), (c.b, c.a)):
            for col in stored_columns(a):
                out.setdefault(col, []).extend(stored_columns(b))
    return out
