"""analysis/report.md: the tables and figures of a store, readable on its own."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from analysis.cells import fmt, md, with_interval
from analysis.landing_report import landing_section
from analysis.tables import Analysis
from pipeline.inference.rare_coverage import MEASURED
from pipeline.store.store import atomic_write_bytes
from pipeline.vocabulary import POSITION_AXES


SUMMARY_METRICS = ("mse_x", "mse_z", "max_tilt_deg")
"""The metrics the report's outcome table shows (summary.csv has them all): a chosen subset."""
OPTION_METRICS = ("mse_x", "mse_z", "fuel_kg", "max_tilt_deg")
"""The metrics the report's options section shows (options.csv has BOUGHT): a chosen subset."""


def summary_section(a: Analysis) -> list[str]:
    """Outcomes and errors per case, failure probabilities with exact intervals."""
    s = a.summary
    t = s[a.case_cols or ["case_id"]].copy()
    t["random"], t["n"], t["ok"], t["diverged"] = s["random"], s["n"], s["n_ok"], s["n_diverged"]
    if s["n_no_touchdown"].sum():
        t["no touchdown"] = s["n_no_touchdown"]
    for m in SUMMARY_METRICS:
        t[f"{m} mean [95% t CI]"] = with_interval(s, f"{m}_mean", f"{m}_mean_lo", f"{m}_mean_hi", m, s["random"])
    t["mse_z 95/95 upper bound"] = s["mse_z_tol_95_95"].map(fmt)
    t["P(fail) [95% exact]"] = with_interval(s, "p_fail", "p_fail_lo", "p_fail_hi", "p_fail")
    t["success >= (95%, one-sided)"] = s["success_lower_95"].map(fmt)
    unjudged = [c.removeprefix("n_not_judged_") for c in s if c.startswith("n_not_judged_") and s[c].sum() > 0]
    if unjudged:
        t["not judged"] = s["n_not_judged"]
    req = ", ".join(f"{k} = {v:g}" for k, v in a.requirements.items() if not k.startswith(("gm_", "pm_")))
    need = int(s["runs_for_99.73_90"].iloc[0]) if "runs_for_99.73_90" in s else 0
    claims = int(s["claim_99.73_90"].sum()) if "claim_99.73_90" in s else 0
    sample = ("" if s.get("random_sample", pd.Series([True])).all() else
              " These runs are an adaptive design's levels or search points, not a random sample: the "
              "table gives their counts and values; the estimate is in the section below.")
    return ["## Outcomes per case", "",
            f"A run fails when it does not end `ok` or breaks a requirement ({req}). Metric means (and "
            "their 95% Student-t intervals) are over the runs that ended ok; percentiles, maxima and "
            "95/95 bounds count every run, one that did not end ok as worse than any value (+inf). "
            "Probabilities carry exact "
            f"Clopper-Pearson intervals. A zero-failure claim of 99.73% success at 90% confidence needs "
            f"{need} runs without a failure; {claims} of {len(s)} cases make it. A case with no random "
            "input (random = False: no dispersion, no noise) is one experiment: it is run once and its "
            "values carry no interval. A metric whose runs in a random case all gave the same value has its "
            "mean and [no interval] (`mean_no_interval` in summary.csv): equal values of a random sample do not "
            "make its mean known, and a t interval of zero width would claim they do. The 95/95 upper bound "
            "is the order statistic that covers 95% of runs with 95% confidence (Wilks; empty below 59 runs, inf when it falls on a run that did not "
            "end ok; `<metric>_tol_95_95` in summary.csv)."
            + (f" Not judged: the ok runs on which {', '.join(unjudged)} could not be judged, their metric "
               "being empty (osc_tilt_deg below 40 s of flight); they count as neither passes nor failures of "
               "it, and are judged on the other requirements." if unjudged else "")
            + sample, "", md(t), ""]


def failure_section(a: Analysis) -> list[str]:
    """Which dispersed parameters separate failed runs from passed ones, and the strongest one's
    failure rate by quintile."""
    f = a.failure_drivers
    if f.empty:
        return []
    top = f.sort_values("ks_stat", ascending=False).head(12)
    lines = ["## Failure drivers (two-sample Kolmogorov-Smirnov, failed against passed runs)", "",
             "p_holm is each test's p-value Holm-adjusted over its case's parameters (a case asks one question "
             "per dispersed parameter; the unadjusted p_value is in failure_drivers.csv): a parameter separates "
             "failed from passed runs at family-wise level a where p_holm <= a.", "",
             md(top[[*a.case_cols, "parameter", "ks_stat", "p_holm", "n_fail", "n_pass"]]), ""]
    q = a.quintiles
    if not q.empty:
        t = q[[*a.case_cols, "parameter", "quintile", "n"]].copy()
        t["P(fail) [95% exact]"] = with_interval(q, "p_fail", "p_fail_lo", "p_fail_hi", "p_fail")
        lines += ["### Failure rate per quintile of each case's strongest driver", "",
                  "Within each case apart (failure_by_quintile.csv): the quintiles of one case's runs.", "",
                  md(t), ""]
    return lines


def stopping_section(a: Analysis) -> list[str]:
    """Where each case of a sequential study closed, and why."""
    if a.stopping.empty:
        return []
    t = a.stopping.drop(columns=["case_id"])
    claim = "" if t["error_rate"].isna().all() else (
        f" The claim's boundaries form a group-sequential design whose error over the whole sequence of "
        f"looks is exact: with a true reliability of exactly the one claimed it is shown with probability "
        f"{t['error_rate'].iloc[0]:.4f} and refuted with {t['refute_error_rate'].iloc[0]:.4f}.")
    return ["## Sequential stopping", "",
            "Each open case got another batch of replicates until all its targets held at a batch "
            "boundary (judged on replicates 0..n-1 only), or it reached max_replicates." + claim
            + " P(fail)'s interval is the one its `interval` column names.", "", md(t), ""]


def rare_event_section(a: Analysis) -> list[str]:
    """The failure probability per case, with the levels' thresholds (subset simulation) or the
    design point (importance sampling)."""
    t = a.rare_event
    if t.empty:
        return []
    shown = t.copy()
    shown["P(fail) [approximate 95%]"] = with_interval(t, "p_fail", "ci_lo", "ci_hi", "p")
    method = t["method"].iloc[0]
    measured = (f" The interval is approximate, not exact: it held the truth in {MEASURED[method]}; "
                "`pipeline verify` states that coverage instead of a confidence, and `--strict` does not pass a "
                "verdict on it unless `[verify] accept_approximate = true`.")
    cases = [c for c in a.case_cols if c in shown]
    if t["method"].iloc[0] == "importance":
        cols = cases + ["failure", "P(fail) [approximate 95%]", "cov", "n_independent", "n_runs", "design_point",
                        "beta", "note"]
        return ["## Rare event (importance sampling around every design point, OpenTURNS)", "",
                "Level 0 searches the failure set's most likely points (MultiFORM: Cobyla in the standard space, "
                "noise fixed), a point per region it finds, until a search finds no new one; level 1 draws runs "
                "from unit normals around all of them and a tenth from the nominal density, each with its own "
                "noise, and weighs them by the true density. beta is a design point's distance from the nominal "
                "in standard deviations. The interval is the normal one of the weighted mean over the "
                "n_independent samples. A search that runs out of its budget before it has looked for every "
                "region gives no estimate: a region it missed would make the interval too tight." + measured, "",
                md(shown[cols]), ""]
    cols = cases + ["failure", "P(fail) [approximate 95%]", "cov", "n_independent", "levels", "n_runs", "thresholds",
                    "note"]
    return ["## Rare event (subset simulation, OpenTURNS)", "",
            "n_independent independent subset simulations per case: each level keeps the p0 fraction of runs "
            "nearest to failure and grows Markov chains from them, and the thresholds (each replication's, "
            "between bars) are the metric values each level conditioned on, ending at the failure threshold. "
            "The estimate is the replications' mean, and its interval comes from their spread (lognormal, "
            "Student t): the replications are independent, where a subset simulation's levels and chains are "
            "not. An empty P(fail) is no estimate, and its note says why; where every replication's levels fell "
            "below p0^max_levels first, that is where they stopped, no confidence bound on P(fail)." + measured, "",
            md(shown[cols]), ""]


def worst_case_section(a: Analysis) -> list[str]:
    """The worst run each case's search found, replayable by its run id."""
    t = a.worst_case
    if t.empty:
        return []
    return ["## Worst case (box vertices, then differential evolution)", "",
            "The worst run found within the budget, noise held fixed; `pipeline replay STORE RUN_ID` "
            "flies it again.", "", md(t), ""]


def sensitivity_section(a: Analysis) -> list[str]:
    """Sobol' indices of each dispersed parameter for each metric, with their bootstrap intervals."""
    t = a.sensitivity
    if t.empty:
        return []
    t = t.copy()
    t["S1 [95%]"] = [f"{fmt(v)} +- {fmt(c)}" for v, c in zip(t["S1"], t["S1_conf"])]
    t["ST [95%]"] = [f"{fmt(v)} +- {fmt(c)}" for v, c in zip(t["ST"], t["ST_conf"])]
    return ["## Sensitivity (Sobol' indices, SALib; Saltelli design)", "",
            "S1: the share of a metric's variance that one parameter explains alone; ST: with all its "
            "interactions. Intervals are SALib's bootstrap 95%.", "",
            md(t[[*a.case_cols, "metric", "parameter", "S1 [95%]", "ST [95%]"]]), ""]


def table1_section(a: Analysis) -> list[str]:
    """The paper's Table 1 beside ours, with the generated notes."""
    if a.table1.empty:
        return []
    t1 = a.table1
    t = t1[["controller", "noise", *(c for c in ("noise_model", "duration_s") if c in t1), "n"]].copy()
    for axis in POSITION_AXES:
        m = f"mse_{axis}"
        t[f"MSE {axis} [95% CI]"] = with_interval(t1, m, f"{m}_lo", f"{m}_hi", m)
        t[f"paper {axis}"] = t1[f"paper_{m}"]
    t["MSE z / noise-free [95% CI]"] = with_interval(t1, "ratio_z", "ratio_z_lo", "ratio_z_hi", "ratio")
    t["paper ratio"] = t1["paper_ratio_z"]
    return ["## Table 1 reproduction (MSE, m^2)", "", md(t), "", *[f"- {n}" for n in a.table1_notes], ""]


def paired_section(a: Analysis) -> list[str]:
    """Controller against controller, paired per replicate (common random numbers)."""
    p = a.paired
    if p.empty:
        return []
    p = p[p["metric"] == "mse_z"]
    lines = ["## Paired comparisons (MSE z, same replicate = same draw and noise)", ""]
    others = [c for c in a.case_cols if c != "controller"]
    t = p[others + ["a", "b", "n_pairs"]].copy()
    t["A beats B [95% exact]"] = with_interval(p, "a_beats_b", "a_beats_b_lo", "a_beats_b_hi", "beats")
    t["mean A - B [95% t]"] = with_interval(p, "mean_diff", "mean_diff_lo", "mean_diff_hi", "diff")
    t["Wilcoxon p"] = p["wilcoxon_p"]
    return lines + [md(t), ""]


def drivers_section(a: Analysis) -> list[str]:
    """What drives each metric: the strongest rank correlations."""
    d = a.drivers
    if d.empty:
        return []
    top = d.head(15).copy()
    top["rho [95% CI]"] = with_interval(top, "rho", "rho_lo", "rho_hi", "rho")
    return ["## Driving parameters (Spearman rank correlation, strongest 15)", "",
            md(top[["group", "parameter", "metric", "n", "rho [95% CI]", "p_value"]]), ""]


def margins_section(a: Analysis) -> list[str]:
    """The nominal loops' margins and margins against outcomes."""
    m = a.margins
    if m.empty:
        return []
    gm_min, pm_min = a.requirements.get("gm_db_min"), a.requirements.get("pm_deg_min")
    required = ", ".join(["stable"] + ([f"GM >= {gm_min:g} dB, a lower gain margin (integral action) <= "
                                        f"-{gm_min:g} dB where there is one"] if gm_min is not None else [])
                         + ([f"PM >= {pm_min:g} deg"] if pm_min is not None else []))
    per_loop = m.groupby("loop").agg(
        runs=("run_id", "size"), stable=("stable", "mean"), meets=("meets_requirement", "mean"),
        gm_db_median=("gm_db", "median"), gm_db_min=("gm_db", "min"), gm_low_db_max=("gm_low_db", "max"),
        pm_deg_median=("pm_deg", "median"),
        pm_deg_min=("pm_deg", "min"), disk_margin_median=("disk_margin", "median"),
        delay_margin_s_median=("delay_margin_s", "median"), gm_db_control_median=("gm_db_control", "median"),
    ).reset_index()
    if "meets_requirement_end" in m and m["meets_requirement_end"].notna().any():  # fuel_depletion's end mass
        burning = m[m["meets_requirement_end"].notna()].astype({"meets_requirement_end": bool})
        end = burning.groupby("loop").agg(
            meets_end=("meets_requirement_end", "mean"), gm_db_min_end=("gm_db_end", "min"),
            pm_deg_min_end=("pm_deg_end", "min"), delay_margin_s_min_end=("delay_margin_s_end", "min"))
        per_loop = per_loop.merge(end.reset_index(), on="loop", how="left")
    lines = ["## Linearised stability margins", "",
             f"Each run's loops about hover (roll, pitch, yaw, z; x and y per law, with the canted engines' "
             f"lateral force and the 10 Hz attitude loop lifted exactly to 2 Hz), sampled with a zero-order "
             f"hold and broken at the plant input. Requirement (`meets`): {required}. The gain "
             "margins reported (gm_db, and gm_low_db below gain 1) are the gain factors at which the closed "
             "loop's spectral radius reaches 1 (bisection); python-control's `stability_margins` value is "
             "shown beside it (gm_db_control): for the loops whose phase crosses -180 deg at the Nyquist "
             "frequency it returns ~1e-10, a known pitfall. `pipeline check-margins` flies them to the edge. "
             "Phase margins come from the roots of the loop's polynomials, as python-control's, except on the loops "
             "where python-control finds those roots numerically inaccurate (high order, sampled fast, lightly "
             "damped): those get python-control's own route, its frequency response."
             + (" The loops of runs with `estimator = kalman` carry the filter at its steady-state gain for the "
                "run's noise levels on the nominal trajectory, broken at the command that the plant and the "
                "filter both get; their phase margins come from their frequency response (their transfers "
                "have nearly cancelling pole-zero pairs)."
                if "estimator" in a.runs and (a.runs["estimator"] == "kalman").any() else "")
             + (" Runs with `fuel_depletion` also have their loops at the end mass (the `_end` columns: "
                "m0 exp(-g t / (Isp g0)), the inertia with it); the requirement must hold at both."
                if "meets_end" in per_loop else ""), "",
             md(per_loop), "",
             "### Margins against outcomes (phase-margin bands)", "", md(a.pm_bands), "",
             "### Margins against outcomes (gain-margin bands)", "", md(a.gm_bands), ""]
    if not a.boundary.empty:
        b = a.boundary
        agree = b.groupby("controller")["agrees"].mean()
        agree_osc = b.groupby("controller")["agrees_with_oscillation"].mean()
        cycling = b[b["predicted_stable"] == False]  # noqa: E712 (a column of bools)
        cycling = cycling[(cycling["diverged"] < 0.5) & (cycling["oscillating"] >= 0.5)]
        lines += ["### Stability boundary: margins' prediction against the runs", "",
                  "Per gain cell: all loops predicted stable, the fraction of runs that diverged, and the "
                  "fraction that ended ok but kept oscillating (osc_tilt_deg above its requirement). "
                  "Agreement of 'predicted stable' with 'fewer than half diverged': "
                  + ", ".join(f"{c} {v:.0%}" for c, v in agree.items()) + "; with 'fewer than half diverged "
                  "or oscillate': " + ", ".join(f"{c} {v:.0%}" for c, v in agree_osc.items()) + ". "
                  f"{len(cycling)} cells are predicted unstable yet end ok in a bounded limit cycle (below); "
                  "only the oscillation metric and the margins flag them.", "",
                  md(cycling) if not cycling.empty else "(none)", "",
                  "Cells where the margins and the runs still disagree:", "",
                  md(b[~b["agrees_with_oscillation"]]) if (~b["agrees_with_oscillation"]).any()
                  else "(every cell agrees)", ""]
    return lines


def options_section(a: Analysis) -> list[str]:
    """What each swept option beyond the paper (estimator, integral action) buys on the study's
    flight, paired per replicate."""
    o = a.options
    if o.empty:
        return []
    lines = ["## What each option buys (on minus off, paired per replicate)", "",
             "Each swept option against the paper's value (estimator none, ki 0): the mean change of each "
             "metric over the replicates where both runs ended ok, with its 95% t interval (negative: the "
             "option lowers it), and P(fail) with and without the option (exact 95%).", ""]
    for (option, on, off), g in o.groupby(["option", "on", "off"], sort=False):
        t = g[[c for c in a.case_cols if c in g and c != option]].copy()
        for m in OPTION_METRICS:
            t[f"{m} change [95% t]"] = with_interval(g, f"{m}_change", f"{m}_change_lo", f"{m}_change_hi", m)
        t["P(fail) on"] = with_interval(g, "p_fail_on", "p_fail_on_lo", "p_fail_on_hi", "on")
        t["P(fail) off"] = with_interval(g, "p_fail_off", "p_fail_off_lo", "p_fail_off_hi", "off")
        lines += [f"### `{option} = {fmt(on)}` against `{option} = {fmt(off)}`", "", md(t), ""]
    return lines


def snr_limits_section(a: Analysis) -> list[str]:
    """P(fail) per SNR for each combination, and the lowest SNR down to which none failed."""
    t = a.snr_limits
    if t.empty:
        return []
    keys = [c for c in a.case_cols if c != "snr_db"] or ["cases"]
    cells = t.assign(cell=with_interval(t, "p_fail", "p_fail_lo", "p_fail_hi", "p"), cases="all")
    wide = cells.pivot_table(index=keys, columns="snr_db", values="cell", aggfunc="first", sort=False)
    wide = wide[sorted(wide.columns, reverse=True)]
    wide.columns = [f"{fmt(c)} dB" for c in wide.columns]
    floor = cells.groupby(keys, sort=False)["no_failure_down_to_db"].first().reindex(wide.index)
    clean = cells[cells["snr_db"] >= cells["no_failure_down_to_db"]]
    bound = clean.groupby(keys, sort=False)["p_fail_upper_95"].max().reindex(wide.index)
    wide.insert(0, "P(fail) below (one-sided 95%, each of those levels)", bound.map(fmt).to_numpy())
    wide.insert(0, "no failure down to (dB)", floor.map(fmt).to_numpy())
    return ["## Down to which SNR no run failed", "",
            "P(fail) [exact 95%] per SNR; 'no failure down to' is the lowest SNR down to which no run failed "
            "at any level (empty: one failed at the highest). That is what was seen, not that P(fail) is 0: no "
            "failure in n runs bounds it only below 1 - 0.05^(1/n) (3.0% for 100 runs; exact one-sided 95%, "
            "`p_fail_upper_95` in snr_limits.csv), and the next column gives the largest such bound over those "
            "levels.", "", md(wide.reset_index()), ""]


def write_report(a: Analysis, folder: Path, figures: list[Path]) -> Path:
    """Write report.md into ``folder`` (the store's analysis/) and return its path."""
    s = a.summary
    missed = f"{int(s['n_no_touchdown'].sum())} did not touch down, " if s["n_no_touchdown"].sum() else ""
    lines = [f"# Study `{a.name}`", "",
             f"{len(a.runs)} runs in {len(s)} cases; {int(s['n_ok'].sum())} ok, {int(s['n_diverged'].sum())} "
             f"diverged, {missed}{int(s['n_error'].sum())} errors. Swept: {', '.join(a.case_cols) or 'nothing'}. "
             f"Tables are also in this folder: {', '.join(sorted(f.name for f in folder.glob('*.csv')))} "
             "and margins.parquet.", ""]
    for section in (summary_section, landing_section, stopping_section, table1_section, paired_section, drivers_section,
                    failure_section, sensitivity_section, rare_event_section, worst_case_section, snr_limits_section,
                    options_section, margins_section):
        lines += section(a)
    if figures:
        lines += ["## Figures", ""] + [f"![{p.stem}]({p.name})\n" for p in figures]
    path = folder / "report.md"
    atomic_write_bytes(path, "\n".join(lines).encode())
    return path
