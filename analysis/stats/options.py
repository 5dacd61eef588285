"""What an option beyond the paper buys, and down to which SNR each combination meets its requirements.

An option (the estimator, integral action) swept against its paper value is
compared per replicate (common random numbers): the mean change of each metric
with its t interval, beside P(fail) with and without it. A swept SNR gives,
per combination of the other swept values, the lowest SNR down to which no
run failed: an observation, not a bound (no failure in 100 runs only bounds
P(fail) below 3.0% at one-sided 95%), so each level carries that bound too.
"""

from __future__ import annotations

import math

import pandas as pd

from analysis.stats.paired import paired
from pipeline.inference.intervals import success_lower_bound
from pipeline.vocabulary import MSE_METRICS

OPTIONS = {"estimator": "none", "ki_z": 0.0, "ki_xy": 0.0}  # option: its value in the paper's controllers
BOUGHT = MSE_METRICS + ("fuel_kg", "max_tilt_deg")
"""The metrics an option is judged on in options.csv: what a filter or integral action is bought for
(tracking, fuel, tilt), a chosen subset of the metrics."""


def paper_cases(summary: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """The summary rows of cases flown as the paper's controllers (no filter, no integral action),
    for its Table 1: a swept option at its paper value; no row when a fixed option is not."""
    for option, off in OPTIONS.items():
        if option in summary:
            summary = summary[summary[option] == off]
        elif option in runs and not (runs[option] == off).all():
            return summary.iloc[0:0]
    return summary


def option_effects(runs: pd.DataFrame, summary: pd.DataFrame, case_cols: list[str]) -> pd.DataFrame:
    """Per swept option, value other than the paper's (in sweep order) and combination of the other
    swept values: the paired mean change (on - off) of each metric in BOUGHT with its 95% t
    interval (empty where no replicate ended ok both ways), and P(fail) on and off with their exact
    intervals. ``summary`` is the per-case summary, in sweep order."""
    rows = []
    for option, off in OPTIONS.items():
        if option not in case_cols or off not in set(summary[option]):
            continue
        others = [c for c in case_cols if c != option]
        places = summary[others].drop_duplicates().to_dict("records") if others else [{}]
        for on in (v for v in dict.fromkeys(summary[option]) if v != off):
            changes = pd.concat([paired(runs, case_cols, option, m, [on, off]) for m in BOUGHT], ignore_index=True)
            for where in places:
                rows.append({**where, "option": option, "on": on, "off": off, **change_cells(changes, where),
                             **fail_cells(summary, option, on, off, where)})
    return pd.DataFrame(rows)


def matching(table: pd.DataFrame, where: dict) -> pd.DataFrame:
    """The rows of ``table`` with the given values in the given columns."""
    for column, value in where.items():
        table = table[table[column] == value]
    return table


def change_cells(changes: pd.DataFrame, where: dict) -> dict[str, float]:
    """<metric>_change, _lo, _hi of one combination, from ``paired``'s rows (NaN where none paired)."""
    cells = {}
    mine = matching(changes, where) if not changes.empty else changes
    for m in BOUGHT:
        row = mine[mine["metric"] == m] if not mine.empty else mine
        for suffix, column in (("", "mean_diff"), ("_lo", "mean_diff_lo"), ("_hi", "mean_diff_hi")):
            cells[f"{m}_change{suffix}"] = float(row[column].iloc[0]) if not row.empty else math.nan
    return cells


def fail_cells(summary: pd.DataFrame, option: str, on: object, off: object, where: dict) -> dict[str, float]:
    """P(fail) with its exact interval, with the option on and off, for one combination."""
    cells = {}
    for side, value in (("on", on), ("off", off)):
        s = matching(summary[summary[option] == value], where)
        for suffix in ("", "_lo", "_hi"):
            cells[f"p_fail_{side}{suffix}"] = float(s[f"p_fail{suffix}"].iloc[0])
    return cells


def snr_limits(summary: pd.DataFrame, case_cols: list[str]) -> pd.DataFrame:
    """Per combination of the swept values other than ``snr_db`` and per SNR level: P(fail) with its
    exact interval and its exact one-sided 95% upper bound (``p_fail_upper_95``: what the level's
    runs bound P(fail) below, 3.0% for 0 of 100), and ``no_failure_down_to_db``, the lowest SNR down
    to which every level, from the highest, had no failed run (empty when the highest already
    failed). Empty unless ``snr_db`` is swept."""
    if "snr_db" not in case_cols or summary["snr_db"].nunique() < 2:
        return pd.DataFrame()
    others = [c for c in case_cols if c != "snr_db"]
    parts = []
    for _, g in (summary.groupby(others, sort=False) if others else [((), summary)]):
        g = g.sort_values("snr_db", ascending=False)
        clean = (g["n_fail"] == 0).cummin()
        floor = g["snr_db"][clean].min() if clean.any() else float("nan")
        upper = [1.0 - success_lower_bound(int(k), int(n)) for k, n in zip(g["n_fail"], g["n"])]
        parts.append(g[[*others, "snr_db", "n", "n_fail", "p_fail", "p_fail_lo", "p_fail_hi"]]
                     .assign(p_fail_upper_95=upper, no_failure_down_to_db=floor))
    return pd.concat(parts, ignore_index=True)
