"""What an option beyond the paper buys, and down to which SNR each combination meets its requirements.

An option (the estimator, integral action) swept against its paper value is
compared per replicate (common random numbers): the mean change of each metric
with its t interval, beside P(fail) with and without it. A swept SNR gives,
per combination of the other swept values, the lowest SNR down to which no
run failed.
"""

from __future__ import annotations

import pandas as pd

from analysis.stats.paired import paired

OPTIONS = {"estimator": "none", "ki_z": 0.0, "ki_xy": 0.0}  # option: its value in the paper's controllers
BOUGHT = ("mse_x", "mse_y", "mse_z", "fuel_kg", "max_tilt_deg")


def option_effects(runs: pd.DataFrame, summary: pd.DataFrame, case_cols: list[str]) -> pd.DataFrame:
    """Per swept option, value other than the paper's, and combination of the other swept values:
    the paired mean change (on - off) of each metric in BOUGHT with its 95% t interval, and P(fail)
    on and off with their exact intervals."""
    rows = []
    for option, off in OPTIONS.items():
        if option not in case_cols or off not in set(runs[option]):
            continue
        others = [c for c in case_cols if c != option]
        for on in (v for v in dict.fromkeys(runs[option]) if v != off):
            diffs = pd.concat([paired(runs, case_cols, option, m, [on, off]) for m in BOUGHT], ignore_index=True)
            for key, g in (diffs.groupby(others, sort=False) if others else [((), diffs)]):
                key = key if isinstance(key, tuple) else (key,)
                where = dict(zip(others, key))
                row = {**where, "option": option, "on": on, "off": off}
                for _, d in g.iterrows():
                    m = d["metric"]
                    row.update({f"{m}_change": d["mean_diff"], f"{m}_change_lo": d["mean_diff_lo"],
                                f"{m}_change_hi": d["mean_diff_hi"]})
                for side, value in (("on", on), ("off", off)):
                    s = summary[(summary[option] == value)]
                    for c, v in where.items():
                        s = s[s[c] == v]
                    row.update({f"p_fail_{side}": s["p_fail"].iloc[0], f"p_fail_{side}_lo": s["p_fail_lo"].iloc[0],
                                f"p_fail_{side}_hi": s["p_fail_hi"].iloc[0]})
                rows.append(row)
    return pd.DataFrame(rows)


def snr_limits(summary: pd.DataFrame, case_cols: list[str]) -> pd.DataFrame:
    """Per combination of the swept values other than ``snr_db`` and per SNR level: P(fail) with its
    exact interval, and the lowest SNR down to which every level, from the highest, had no failed
    run (empty when the highest already failed). Empty unless ``snr_db`` is swept."""
    if "snr_db" not in case_cols or summary["snr_db"].nunique() < 2:
        return pd.DataFrame()
    others = [c for c in case_cols if c != "snr_db"]
    parts = []
    for _, g in (summary.groupby(others, sort=False) if others else [((), summary)]):
        g = g.sort_values("snr_db", ascending=False)
        clean = (g["n_fail"] == 0).cummin()
        floor = g["snr_db"][clean].min() if clean.any() else float("nan")
        parts.append(g[[*others, "snr_db", "n", "n_fail", "p_fail", "p_fail_lo", "p_fail_hi"]]
                     .assign(meets_down_to_db=floor))
    return pd.concat(parts, ignore_index=True)
