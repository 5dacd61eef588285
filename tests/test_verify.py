"""`pipeline verify`: verdicts against scipy.stats on the same counts, diverged runs in tolerance
bounds, the designs' own verdicts, the [verify] table and the --strict exit codes (a CI gate)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis.stored import load
from analysis.stats.verdicts import metric_verdict, quantile_lower_bound, reliability_verdict, search_verdict
from analysis.verification import verification
from conftest import assert_refused
from pipeline.cli import main
from pipeline.commands.run import run_study
from pipeline.expand import adaptive, stopping
from pipeline.spec.load import load_spec

QUIET = {"quiet": True, "say": lambda s: None}
HEAD = """
[study]
name = "{name}"
seed = 5
replicates = 60
[simulation]
duration_s = 40.0
[controller]
kind = "linear"
"""  # 40 s: the shortest flight that measures osc_tilt_deg (docs/model.md, "Oscillation")
LENIENT = """
[requirements]
mse_z_max = 1.0
max_tilt_deg_max = 30.0
osc_tilt_deg_max = 20.0
pm_deg_min = 20.0
"""
# 60 noisy runs of one plant, every requirement met: verified at 90% reliability, not at 99%
PASSING = HEAD + "[noise]\nsnr_db = 40.0\n" + LENIENT + "[verify]\nreliability = 0.9\nconfidence = 0.95\n"
# a divergence limit drawn below the tilt some runs reach: about a fifth of 80 diverge, 59 or more end ok
DIVERGING = (HEAD.replace("replicates = 60", "replicates = 80") + LENIENT
             + '[dispersions]\ntilt_limit_deg = { dist = "uniform", low = 19.5, high = 28.0 }\n')


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    root = tmp_path_factory.mktemp("verify")
    made = {}
    for name, text in (("passing", PASSING), ("diverging", DIVERGING)):
        (root / f"{name}.toml").write_text(text.replace("{name}", name))
        run_study(root / f"{name}.toml", root / name, **QUIET)
        made[name] = root / name
    return made


@pytest.mark.parametrize("failures, n", [(0, 30), (0, 300), (2, 300), (10, 60), (60, 60), (1, 5)])
@pytest.mark.parametrize("reliability, confidence", [(0.9, 0.95), (0.99, 0.9), (0.5, 0.99)])
def test_reliability_verdict_is_the_clopper_pearson_bound_of_scipy_beta(failures, n, reliability, confidence):
    s = n - failures
    lower = stats.beta.ppf(1 - confidence, s, n - s + 1) if s > 0 else 0.0
    upper = stats.beta.ppf(confidence, s + 1, n - s) if s < n else 1.0
    v = reliability_verdict(failures, n, reliability, confidence)
    assert v.confidence == confidence and v.n == n
    if lower >= reliability:
        assert v.verdict == "verified" and v.bound == pytest.approx(lower, rel=1e-9, abs=1e-12)
    elif upper < reliability:
        assert v.verdict == "refuted" and v.bound == pytest.approx(upper, rel=1e-9, abs=1e-12)
    else:
        assert v.verdict == "undecided" and v.bound == pytest.approx(lower, rel=1e-9, abs=1e-12)


def test_a_store_verdict_rests_on_its_own_counts(stores):
    rows = pd.read_parquet(stores["diverging"] / "runs")
    fails = int(((rows["status"] != "ok") | (rows["mse_z"] > 1.0) | (rows["max_tilt_deg"] > 30.0)
                 | (rows["osc_tilt_deg"] > 20.0)).sum())
    n = len(rows)
    assert 0 < fails < n
    for reliability in (0.3, 0.7, 0.95):
        table = verification(stores["diverging"], reliability, 0.9, jobs=1).table
        row = table.set_index("requirement").loc["reliability"]
        s = n - fails
        lower, upper = stats.beta.ppf(0.1, s, n - s + 1), stats.beta.ppf(0.9, s + 1, n - s)
        expected = "verified" if lower >= reliability else "refuted" if upper < reliability else "undecided"
        assert row["verdict"] == expected and row["n"] == n
        assert row["bound"] == pytest.approx(upper if expected == "refuted" else lower, rel=1e-9)


def test_diverged_runs_keep_a_tolerance_verdict_from_verified(stores):
    rows = pd.read_parquet(stores["diverging"] / "runs")
    ok = rows[rows["status"] == "ok"]
    assert len(ok) >= 59 and 8 <= (rows["status"] == "diverged").sum() <= 21
    table = verification(stores["diverging"], jobs=1).table.set_index("requirement")
    limits = {"mse_z_max": 1.0, "max_tilt_deg_max": 30.0, "osc_tilt_deg_max": 20.0}
    for req, limit in limits.items():
        metric = req.removesuffix("_max")
        assert metric_verdict(ok[metric].to_numpy(), limit, True, 0.95).verdict == "verified"  # the ok runs alone
        assert table.loc[req, "verdict"] in ("refuted", "undecided")
        assert table.loc[req, "bound"] == math.inf  # the order statistic falls on a diverged run


def test_quantile_lower_bound_is_the_largest_order_statistic_below_the_quantile_with_the_confidence():
    x = np.arange(1.0, 101.0)
    bound = quantile_lower_bound(x, 0.95, 0.95)
    j = int(bound)  # x_(j) = j
    assert stats.binom.sf(j - 1, 100, 0.95) >= 0.95 > stats.binom.sf(j, 100, 0.95)
    assert math.isnan(quantile_lower_bound(x[:1], 0.95, 0.99))


def test_strict_exits_0_when_all_are_verified_and_3_otherwise(stores, capsys):
    store = str(stores["passing"])
    assert main(["verify", store, "--strict", "--jobs", "1"]) == 0
    out = capsys.readouterr().out
    assert "reliability 0.9, confidence 0.95" in out and "0 refuted, 0 undecided" in out  # [verify], frozen
    table = pd.read_csv(stores["passing"] / "analysis" / "verification.csv")
    assert list(table.columns[:6]) == ["requirement", "verdict", "bound", "confidence", "n", "limit"]
    assert set(table["requirement"]) == {"reliability", "mse_z_max", "max_tilt_deg_max", "osc_tilt_deg_max",
                                         "gm_db_min", "pm_deg_min"} and (table["verdict"] == "verified").all()
    assert main(["verify", store, "--strict", "--reliability", "0.99", "--jobs", "1"]) == 3
    table = pd.read_csv(stores["passing"] / "analysis" / "verification.csv").set_index("requirement")
    assert (table.loc["reliability", "verdict"], table.loc["reliability", "limit"]) == ("undecided", 0.99)
    assert main(["verify", store, "--reliability", "0.99", "--jobs", "1"]) == 0  # a report, not a gate
    assert main(["verify", str(stores["diverging"]), "--strict", "--jobs", "1"]) == 3


def test_verify_table_freezes_into_study_toml(stores):
    frozen = load_spec(stores["passing"] / "study.toml")
    assert (frozen.verify.reliability, frozen.verify.confidence) == (0.9, 0.95)
    assert "[verify]" in (stores["passing"] / "study.toml").read_text()


@pytest.mark.parametrize("value", ["0.0", "1.0", "1.5", "-0.2", '"high"'])
def test_a_verify_reliability_outside_0_1_is_refused_naming_the_key(tmp_path, monkeypatch, value):
    monkeypatch.chdir(tmp_path)
    assert_refused(tmp_path, HEAD.replace("{name}", "bad") + f"[verify]\nreliability = {value}\n",
                   "verify.reliability", "(0, 1)")


def test_bad_options_or_a_missing_store_exit_2_and_write_nothing(stores, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["verify", str(stores["passing"]), "--confidence", "1"])
    assert exit_.value.code == 2 and "--confidence: must be in (0, 1)" in capsys.readouterr().err
    assert main(["verify", str(tmp_path / "nowhere")]) == 2
    assert "nowhere: is not a result store" in capsys.readouterr().err and not (tmp_path / "nowhere").exists()


@pytest.mark.parametrize("batch,most,requirements,expected", [
    (20, 60, LENIENT, "verified"), (30, 30, LENIENT, "verified"),
    (30, 30, LENIENT.replace("mse_z_max = 1.0", "mse_z_max = 1e-12"), "refuted")],
    ids=["three-looks", "one-look", "one-look-refuted"])
def test_a_stopping_claim_takes_its_designs_verdict(write_spec, tmp_path, capsys, batch, most, requirements,
                                                    expected):
    """verify takes the sequential design's verdict; with one look the design is a fixed-n test,
    whose exact bound is scipy's one-sided Clopper-Pearson at 1 - confidence: the lower bound on
    success of a claim shown, the upper bound of one refuted (every run breaking mse_z_max)."""
    head = HEAD.replace("{name}", "claim").replace("replicates = 60\n", "")
    spec = write_spec(head + "[noise]\nsnr_db = 40.0\n" + requirements
                      + f"[stopping]\nbatch = {batch}\nmax_replicates = {most}\n"
                      + "claim = { reliability = 0.9, confidence = 0.9 }\n")
    run_study(spec, tmp_path / "s", **QUIET)
    frozen = load_spec(tmp_path / "s" / "study.toml")
    state = stopping.case_states(frozen, load(tmp_path / "s"))
    claim = next(iter(state.values())).claim
    row = verification(tmp_path / "s", jobs=1).table.set_index("requirement").loc["reliability"]
    assert row["verdict"] == {"shown": "verified", "refuted": "refuted", "open": "undecided"}[claim] == expected
    assert (row["limit"], row["confidence"]) == (0.9, 0.9) and "sequential" in row["method"]
    s = next(iter(state.values()))
    assert math.isfinite(row["bound"]) == s.closed
    if most == batch:  # one look: it decides, on Clopper-Pearson's exact one-sided bound
        assert s.closed and s.judged == batch and (s.failures == batch) == (expected == "refuted")
        bound = stats.beta.ppf(0.1, batch - s.failures, s.failures + 1) if claim == "shown" else \
            stats.beta.ppf(0.9, batch - s.failures + 1, s.failures)
        assert row["bound"] == pytest.approx(bound, abs=1e-9)
    assert main(["verify", str(tmp_path / "s"), "--reliability", "0.95"]) == 2
    assert "stopping.claim" in capsys.readouterr().err


def test_a_rare_event_estimate_verifies_reliability_by_its_upper_bound(write_spec, tmp_path, capsys):
    spec = write_spec("""
        [study]
        name = "rare"
        seed = 3
        [simulation]
        duration_s = 10.0
        dynamics_hz = 100
        [trajectory]
        kind = "hover"
        [controller]
        kind = "linear"
        [dispersions]
        mass_scale = { dist = "normal", mean = 1.0, std = 0.05 }
        [rare_event]
        method = "subset"
        failure = "final_err_m > 0.5"
        samples_per_level = 100
        p0 = 0.1
        max_levels = 4
        """)
    run_study(spec, tmp_path / "s", **QUIET)
    frozen = load_spec(tmp_path / "s" / "study.toml")
    result = next(iter(adaptive.progress(frozen, adaptive.stored_rows(load(tmp_path / "s"))).results.values()))
    for reliability in (0.5, 1 - result.ci_hi / 2, 1 - (result.ci_lo + result.ci_hi) / 2):
        assert main(["verify", str(tmp_path / "s"), "--reliability", f"{reliability}", "--jobs", "1"]) == 0
        out = capsys.readouterr().out
        table = pd.read_csv(tmp_path / "s" / "analysis" / "verification.csv")
        assert list(table["requirement"]) == ["reliability"]  # the design judges what it estimates
        row = table.iloc[0]
        verdict = ("verified" if result.ci_hi <= 1 - reliability else
                   "refuted" if result.ci_lo > 1 - reliability else "undecided")
        assert row["verdict"] == verdict and math.isnan(row["confidence"]) and row["bound_kind"] == "approximate"
        assert row["bound"] == pytest.approx(result.ci_lo if verdict == "refuted" else result.ci_hi)
        assert "mse_z_max: not judged" in out


def test_a_worst_case_search_is_refuted_by_the_worst_run_it_found(write_spec, tmp_path, capsys):
    """Hovering with a mass error s, the height settles g |s - 1| / kp_z away: the box's corners
    (s = 1 +- 3 sigma) leave 0.87 m, beyond the 0.5 m required."""
    spec = write_spec("""
        [study]
        name = "worst"
        seed = 3
        [simulation]
        duration_s = 10.0
        dynamics_hz = 100
        [trajectory]
        kind = "hover"
        [controller]
        kind = "linear"
        [dispersions]
        mass_scale = { dist = "normal", mean = 1.0, std = 0.05 }
        [requirements]
        final_err_m_max = 0.5
        [worst_case]
        maximize = "final_err_m"
        budget = 12
        """)
    run_study(spec, tmp_path / "s", **QUIET)
    assert main(["verify", str(tmp_path / "s"), "--strict", "--jobs", "1"]) == 3
    out = capsys.readouterr().out
    row = pd.read_csv(tmp_path / "s" / "analysis" / "verification.csv").iloc[0]
    rows = load(tmp_path / "s")
    worst = rows.loc[rows["final_err_m"].idxmax()]
    assert (row["requirement"], row["verdict"], row["bound"]) == ("final_err_m_max", "refuted", worst["final_err_m"])
    assert worst["run_id"] in row["note"] and "mse_z_max: not judged" in out
    within = search_verdict(0.3, 0.5, True, 12)
    assert within.verdict == "verified" and math.isnan(within.confidence)  # a search, no probability


def test_a_requirement_no_run_measured_is_listed_apart_and_does_not_hold_the_gate(write_spec, tmp_path, capsys):
    # 10 s flights measure no osc_tilt_deg (docs/model.md, "Oscillation": not judged): the gate rests on the others
    spec = write_spec(PASSING.replace("{name}", "short").replace("duration_s = 40.0", "duration_s = 10.0"))
    run_study(spec, tmp_path / "s", **QUIET)
    result = verification(tmp_path / "s", jobs=1)
    assert "osc_tilt_deg_max" not in set(result.table["requirement"])
    assert any(line.startswith("osc_tilt_deg_max") and "not judged" in line for line in result.unjudged)
    assert result.all_verified, result.table[["requirement", "verdict", "note"]]
    assert main(["verify", str(tmp_path / "s"), "--strict"]) == 0
    assert "osc_tilt_deg_max" in capsys.readouterr().out


def test_a_rare_event_design_that_reached_no_failure_is_undecided_not_verified(write_spec, tmp_path):
    # no level reaches the failure set: the design says where its levels stopped (p0^max_levels),
    # which is no confidence bound, so reliability is undecided whatever is asked
    spec = write_spec("""
        [study]
        name = "unreached"
        seed = 1
        [simulation]
        duration_s = 10.0
        dynamics_hz = 100
        [trajectory]
        kind = "hover"
        [controller]
        kind = "linear"
        [dispersions]
        mass_scale = { dist = "normal", mean = 1.0, std = 0.05 }
        [rare_event]
        failure = "final_err_m > 1000.0"
        samples_per_level = 20
        p0 = 0.1
        max_levels = 2
        """)
    run_study(spec, tmp_path / "s", **QUIET)
    row = verification(tmp_path / "s", reliability=0.9, jobs=1).table.iloc[0]
    assert (row["requirement"], row["verdict"]) == ("reliability", "undecided") and "no estimate" in row["note"]
