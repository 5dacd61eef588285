"""The report's landing section: per descent case, in words and in a table, what share landed safely,
where (the footprint of landing.csv), how hard, and what drives hard (td_vz_m_s) and long (td_miss_m)
landings (rank correlations within each case, as drivers.csv's)."""

from __future__ import annotations

import math

import pandas as pd

from analysis.cells import fmt, md, with_interval
from analysis.stats.rank_correlations import drivers
from analysis.tables import Analysis

DRIVEN = ("td_vz_m_s", "td_miss_m")  # hard and long landings


def speeds(runs: pd.DataFrame) -> str:
    """How hard the case's runs that touched down landed: mean and largest speeds, mean tilt."""
    t = runs[(runs["status"] == "ok") & runs["td_vz_m_s"].notna()]
    if t.empty:
        return ""
    return (f" Those that touched down came down at {fmt(t['td_vz_m_s'].mean())} m/s on average (at most "
            f"{fmt(t['td_vz_m_s'].max())}) and {fmt(t['td_vh_m_s'].mean())} m/s sideways (at most "
            f"{fmt(t['td_vh_m_s'].max())}), tilted {fmt(t['td_tilt_deg'].mean())} deg on average.")


def drivers_text(a: Analysis, runs: pd.DataFrame) -> str:
    """The dispersed parameter that ranks most strongly with each of ``DRIVEN`` within the case."""
    d = drivers(runs, a.dispersed, None, DRIVEN)
    parts = []
    for metric in DRIVEN:
        top = d[d["metric"] == metric].head(1) if not d.empty else d
        if not top.empty and not math.isnan(top["rho"].iloc[0]):
            t = top.iloc[0]
            parts.append(f"{metric} ranks most with {t['parameter']} (Spearman rho {fmt(t['rho'])} "
                         f"[{fmt(t['rho_lo'])}, {fmt(t['rho_hi'])}], over the {int(t['n'])} runs that landed)")
    return (" Within the case, " + "; ".join(parts) + ".") if parts else ""


def share(case: pd.Series, key: str) -> str:
    """A share with its 95% exact interval; alone for a case with no random input (no interval)."""
    lo, hi = case[f"{key}_lo"], case[f"{key}_hi"]
    if math.isnan(lo) and math.isnan(hi):
        return fmt(case[key])
    return f"{fmt(case[key])} [{fmt(lo)}, {fmt(hi)}] (95% exact)"


def paragraph(a: Analysis, case: pd.Series) -> str:
    """One case's landing in words."""
    n, landed = int(case["n"]), int(case["n_touched"])
    text = (f"**{a.label(case)}**: {landed} of {n} runs touched down; P(safe landing) (ok and every requirement "
            f"met) is {share(case, 'p_safe')}.")
    if landed:
        text += (f" They landed on average ({fmt(case['td_x_mean'])}, {fmt(case['td_y_mean'])}) m from the target; "
                 f"{share(case, 'p_within')} of all runs within {fmt(case['landing_radius_m'])} m of it.")
    if not math.isnan(case["ellipse_a_m"]):
        text += (f" The next touchdown lies, with 99% probability, in an ellipse of semi-axes "
                 f"{fmt(case['ellipse_a_m'])} by {fmt(case['ellipse_b_m'])} m (major axis at "
                 f"{fmt(case['ellipse_angle_deg'])} deg from +x), which holds {fmt(case['ellipse_inside'])} of "
                 f"these touchdowns.")
    if math.isinf(case["miss_p99"]):
        text += " The 99th percentile miss is a run that did not land (counted as +inf)."
    elif not math.isnan(case["miss_p99"]):
        bound = (f" (95% upper bound {fmt(case['miss_p99_hi'])} m)" if not math.isnan(case["miss_p99_hi"])
                 else " (too few runs for its 95% upper bound)")
        text += f" The 99th percentile miss is {fmt(case['miss_p99'])} m{bound}."
    runs = a.of_case(a.runs[a.runs["trajectory"] == "descent"], case)
    return text + speeds(runs) + drivers_text(a, runs)


def landing_section(a: Analysis) -> list[str]:
    """The landing section: a paragraph per case and landing.csv's main columns."""
    t = a.landing
    if t.empty:
        return []
    table = t[a.case_cols].copy() if a.case_cols else pd.DataFrame(index=t.index)
    table["n"], table["touched"] = t["n"], t["n_touched"]
    table["P(safe landing) [95% exact]"] = with_interval(t, "p_safe", "p_safe_lo", "p_safe_hi", "p_safe")
    table["P(within radius) [95% exact]"] = with_interval(t, "p_within", "p_within_lo", "p_within_hi", "p_within")
    for column in ("ellipse_a_m", "ellipse_b_m", "ellipse_angle_deg", "miss_p99", "miss_p99_hi"):
        table[column] = t[column]
    return ["## Landings", "",
            "Each descent is judged at touchdown (its centre of mass at the leg height): where it landed and "
            "how hard, against the requirements. P(within radius) and P(safe landing) count every run, one "
            "that did not touch down as outside and unsafe; the 99% prediction ellipse (Hotelling's, with "
            "the mean and covariance estimated) is of the runs that touched down. Figures: footprint.png, "
            "touchdown.png.", "", *[paragraph(a, case) + "\n" for _, case in t.iterrows()], md(table), ""]
