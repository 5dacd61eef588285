"""What an option buys (paired per replicate) and down to which SNR a combination meets its
requirements: on synthetic stores whose answers are known, and end to end on a small study."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis.stats.options import option_effects, paper_cases, snr_limits
from analysis.stats.summary import summary
from pipeline.cli import main

REQ = {"mse_z_max": 1.0}


def option_runs() -> pd.DataFrame:
    """Estimator off and on, two controllers, 12 replicates; on lowers mse_z by a known 0.1 + 0.01 r
    and one 'on' run of controller b diverges (its replicate does not pair)."""
    rows = []
    for controller in ("a", "b"):
        for r in range(12):
            base = 0.3 + 0.05 * r
            for est, value in (("none", base), ("kalman", base - (0.1 + 0.01 * r))):
                diverged = controller == "b" and est == "kalman" and r == 3
                rows.append({"controller": controller, "estimator": est, "replicate": r, "random": True,
                             "status": "diverged" if diverged else "ok", "mse_x": 1.0, "mse_y": 1.0,
                             "mse_z": math.nan if diverged else value, "fuel_kg": 300.0 + r,
                             "max_tilt_deg": 20.0, "sat_frac": 0.0, "osc_tilt_deg": 0.0})
    return pd.DataFrame(rows).sample(frac=1.0, random_state=7)


def test_an_option_is_compared_with_the_papers_value_per_replicate():
    runs = option_runs()
    cases = ["controller", "estimator"]
    t = option_effects(runs, summary(runs, cases, REQ), cases).set_index("controller")
    assert set(t["option"]) == {"estimator"} and set(t["on"]) == {"kalman"} and set(t["off"]) == {"none"}
    d = -(0.1 + 0.01 * np.arange(12))
    lo, hi = stats.t.interval(0.95, 11, loc=d.mean(), scale=stats.sem(d))
    a = t.loc["a"]
    assert a["mse_z_change"] == pytest.approx(d.mean())
    assert (a["mse_z_change_lo"], a["mse_z_change_hi"]) == (pytest.approx(lo), pytest.approx(hi))
    assert a["fuel_kg_change"] == 0.0 and a["p_fail_on"] == 0.0 and a["p_fail_off"] == 0.0
    b = t.loc["b"]
    assert b["mse_z_change"] == pytest.approx(np.delete(d, 3).mean())  # the diverged replicate left out
    assert b["p_fail_on"] == pytest.approx(1 / 12) and b["p_fail_off"] == 0.0


def test_a_combination_where_no_replicate_pairs_keeps_its_row_with_empty_changes():
    runs = option_runs()
    lost = (runs["controller"] == "b") & (runs["estimator"] == "kalman")
    runs.loc[lost, "status"], runs.loc[lost, "mse_z"] = "diverged", math.nan
    cases = ["controller", "estimator"]
    t = option_effects(runs, summary(runs, cases, REQ), cases).set_index("controller")
    assert list(t.index) == ["a", "b"]
    assert math.isnan(t.loc["b", "mse_z_change"]) and t.loc["b", "p_fail_on"] == 1.0
    everything = runs.assign(status="diverged")  # nothing pairs anywhere: still a table, no crash
    t = option_effects(everything, summary(everything, cases, REQ), cases)
    assert len(t) == 2 and t["mse_z_change"].isna().all() and (t["p_fail_on"] == 1.0).all()


def test_the_values_of_an_option_come_in_sweep_order_and_alone_it_is_one_row_each():
    rows = [{"ki_z": ki, "replicate": r, "random": True, "status": "ok", "mse_x": 1.0, "mse_y": 1.0,
             "mse_z": 1.0 / (1.0 + 10 * ki) + 0.01 * r, "fuel_kg": 300.0, "max_tilt_deg": 20.0}
            for ki in (0.2, 0.0, 0.05) for r in range(5)]
    runs = pd.DataFrame(rows)
    s = summary(runs, ["ki_z"], REQ, {"ki_z": [0.0, 0.05, 0.2]})
    t = option_effects(runs, s, ["ki_z"])
    assert list(t["on"]) == [0.05, 0.2] and (t["off"] == 0.0).all()
    assert t["mse_z_change"].to_numpy() == pytest.approx([1 / 1.5 - 1, 1 / 3 - 1])


def test_table_1_takes_only_the_cases_flown_as_the_papers_controllers():
    runs = option_runs()
    cases = ["controller", "estimator"]
    s = summary(runs, cases, REQ)
    assert set(paper_cases(s, runs)["estimator"]) == {"none"} and len(paper_cases(s, runs)) == 2
    filtered = runs[runs["estimator"] == "kalman"]  # the filter fixed: no case is the paper's
    assert paper_cases(summary(filtered, ["controller"], REQ), filtered).empty
    plain = runs[runs["estimator"] == "none"]
    assert len(paper_cases(summary(plain, ["controller"], REQ), plain)) == 2


def test_no_option_swept_gives_no_table():
    runs = option_runs()
    runs = runs[runs["estimator"] == "none"]
    assert option_effects(runs, summary(runs, ["controller"], REQ), ["controller"]).empty


def summary_of(fails: dict[float, int]) -> pd.DataFrame:
    return pd.DataFrame([{"controller": "a", "snr_db": snr, "n": 30, "n_fail": k, "p_fail": k / 30,
                          "p_fail_lo": 0.0, "p_fail_hi": 1.0} for snr, k in fails.items()])


def test_the_snr_floor_is_the_lowest_level_before_the_first_failure_from_the_top():
    cases = ["controller", "snr_db"]
    floor = snr_limits(summary_of({math.inf: 0, 60.0: 0, 40.0: 0, 30.0: 2, 20.0: 0}), cases)
    assert (floor["no_failure_down_to_db"] == 40.0).all() and len(floor) == 5  # 20 dB passing after 30 failed counts not
    assert snr_limits(summary_of({80.0: 0, 40.0: 0}), cases)["no_failure_down_to_db"].iloc[0] == 40.0
    assert math.isnan(snr_limits(summary_of({80.0: 1, 40.0: 0}), cases)["no_failure_down_to_db"].iloc[0])
    assert snr_limits(summary_of({80.0: 0}), cases).empty  # one level: no limit to find


def test_a_filter_study_reports_its_snr_floors_and_what_the_filter_buys(write_spec, tmp_path):
    spec = write_spec("""
        [study]
        name = "filt"
        seed = 5
        replicates = 6
        [simulation]
        duration_s = 40.0
        dynamics_hz = 1000
        [sweep]
        controller = ["geometric"]
        estimator = ["none", "kalman"]
        snr_db = [40.0, 20.0]
        [requirements]
        mse_z_max = 0.1
    """)
    store = tmp_path / "filt"
    assert main(["run", str(spec), "--store", str(store), "--jobs", "1", "--quiet"]) == 0
    assert main(["report", str(store), "--jobs", "1"]) == 0
    options = pd.read_csv(store / "analysis" / "options.csv")
    assert list(options["snr_db"]) == [40.0, 20.0] and (options["on"] == "kalman").all()
    assert (options["mse_z_change_hi"] < 0).all()  # the filter lowers MSE z at both levels
    limits = pd.read_csv(store / "analysis" / "snr_limits.csv")
    assert len(limits) == 4 and set(limits["estimator"]) == {"none", "kalman"}
    report = (store / "analysis" / "report.md").read_text()
    for heading in ("## Down to which SNR no run failed", "## What each option buys",
                    "### `estimator = kalman` against `estimator = none`"):
        assert heading in report
    assert "carry the filter at its steady-state gain" in report
    margins = pd.read_parquet(store / "analysis" / "margins.parquet").merge(
        pd.read_parquet(store / "runs")[["run_id", "estimator", "snr_db"]], on="run_id")
    at20 = margins[margins["snr_db"] == 20.0].groupby(["loop", "estimator"])[["gm_db", "pm_deg"]].first()
    # at nominal mass the vertical filter predicts with the very command the plant gets: by separation, the
    # loop broken at that command is the raw loop; the lateral filter knows nothing of the canted engines' force
    for column in ("gm_db", "pm_deg"):
        assert at20.loc[("z", "kalman"), column] == pytest.approx(at20.loc[("z", "none"), column], abs=1e-6)
    assert at20.loc[("x", "kalman"), "gm_db"] < at20.loc[("x", "none"), "gm_db"] - 0.5


def test_the_report_gives_the_snr_floor_of_a_study_that_sweeps_only_the_snr():
    from types import SimpleNamespace

    from analysis.report import snr_limits_section

    s = summary_of({math.inf: 0, 40.0: 0, 20.0: 3}).drop(columns="controller")
    lines = snr_limits_section(SimpleNamespace(snr_limits=snr_limits(s, ["snr_db"]), case_cols=["snr_db"]))
    row = next(line for line in "\n".join(lines).splitlines() if line.startswith("| all"))
    assert [c.strip() for c in row.strip("|").split("|")][:2] == ["all", "40"]
