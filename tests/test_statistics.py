"""Intervals, summaries and paired comparisons against known values."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pipeline.inference.intervals import (mean_interval, proportion_interval, spearman_interval,
                                      success_lower_bound, zero_failure_runs)
from analysis.stats.paired import paired
from analysis.stats.summary import summary


def test_zero_failures_in_2995_runs_bound_success_above_0999():
    assert success_lower_bound(0, 2995) >= 0.999
    assert success_lower_bound(0, 2995) == pytest.approx(0.05 ** (1 / 2995), rel=1e-9)
    assert zero_failure_runs(0.999, 0.95) == 2995
    assert zero_failure_runs(0.9973, 0.90) == 852


def test_clopper_pearson_known_values():
    p, lo, hi = proportion_interval(5, 10)
    assert (p, round(lo, 4), round(hi, 4)) == (0.5, 0.1871, 0.8129)
    p, lo, hi = proportion_interval(0, 20)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / 20), rel=1e-9)


def test_mean_interval_is_the_t_interval():
    x = np.array([1.0, 2.0, 3.0, 4.0])
    mean, lo, hi = mean_interval(x)
    half = 3.182446305284263 * np.std(x, ddof=1) / 2  # t_{0.975, 3} s / sqrt(4)
    assert mean == 2.5 and lo == pytest.approx(2.5 - half) and hi == pytest.approx(2.5 + half)
    assert mean_interval(np.full(5, 0.3))[0] == 0.3 and np.isnan(mean_interval(np.full(5, 0.3))[1:]).all()


def test_spearman_interval_has_its_coverage_where_the_plain_fisher_error_falls_short():
    """Bonett and Wright's standard error holds 95% coverage of a strong rank correlation at small n;
    the plain 1 / sqrt(n - 3) would cover about 89.5% here. Truth: rho_s = 6 / pi asin(r / 2) (normal)."""
    r, n, reps = 0.95, 20, 3000
    truth = 6 / math.pi * math.asin(r / 2)
    rng = np.random.default_rng(1)
    cov = [[1, r], [r, 1]]
    hits, plain_hits = 0, 0
    for _ in range(reps):
        x, y = rng.multivariate_normal([0, 0], cov, size=n).T
        rho, lo, hi, _ = spearman_interval(x, y)
        hits += lo <= truth <= hi
        half = 1.959963984540054 / math.sqrt(n - 3)
        plain_hits += math.tanh(math.atanh(rho) - half) <= truth <= math.tanh(math.atanh(rho) + half)
    assert 0.935 <= hits / reps <= 0.962
    assert plain_hits / reps < 0.915  # so the test fails with the plain error


def test_spearman_interval_of_a_constant_is_empty():
    x = np.random.default_rng(0).uniform(size=10)
    assert math.isnan(spearman_interval(np.ones(10), x)[0])


def synthetic_runs() -> pd.DataFrame:
    """Two cases of 10 runs with known metrics; case b has a diverged run and an error."""
    rows = []
    for case, offset in (("a", 0.0), ("b", 1.0)):
        for r in range(10):
            status = "diverged" if (case == "b" and r == 0) else "error" if (case == "b" and r == 1) else "ok"
            v = float(r) + offset if status == "ok" else math.nan
            rows.append({"run_id": f"{case}{r}", "case_id": case, "controller": case, "replicate": r,
                         "status": status, "mse_x": v, "mse_y": v, "mse_z": v / 10, "max_tilt_deg": 20.0,
                         "sat_frac": 0.0, "fuel_kg": 100.0})
    return pd.DataFrame(rows)


def test_summary_numbers_on_a_synthetic_store():
    s = summary(synthetic_runs(), ["controller"], {"mse_z_max": 0.85}).set_index("controller")
    a, b = s.loc["a"], s.loc["b"]
    assert (a["n"], a["n_ok"], b["n_ok"], b["n_diverged"], b["n_error"]) == (10, 10, 8, 1, 1)
    assert a["mse_x_mean"] == 4.5 and a["mse_x_median"] == 4.5 and a["mse_x_max"] == 9.0
    assert a["mse_x_p95"] == pytest.approx(np.percentile(np.arange(10.0), 95))
    assert b["mse_x_mean"] == pytest.approx(np.mean(np.arange(2, 10) + 1.0))
    # a fails only on mse_z > 0.85 (r = 9); b: the diverged and error runs and r = 8, 9 (0.9, 1.0)
    assert a["n_fail"] == 1 and b["n_fail"] == 4
    # Clopper-Pearson's upper end for 1 of 10, from scipy's beta quantile: beta.ppf(0.975, 2, 9) = 0.4450
    assert b["p_diverge"] == 0.1 and b["p_diverge_hi"] == pytest.approx(stats.beta.ppf(0.975, 2, 9), rel=1e-9)
    assert b["p_diverge_hi"] == pytest.approx(0.4450, abs=5e-5)
    assert a["runs_for_99.73_90"] == 852 and not a["claim_99.73_90"]


def test_percentiles_and_tolerance_bounds_count_diverged_runs_as_worse_than_any_value():
    # 100 runs: 89 ok with mse_x = 0..88, 11 diverged. The 95/95 bound is the 99th of 100
    # (binom.cdf(98, 100, 0.95) >= 0.95 first at k = 99): a diverged run, so +inf; without the
    # diverged runs it would be a finite number covering at most 89% of the case.
    rows = [{"case_id": "a", "controller": "a", "replicate": r, "status": "ok" if r < 89 else "diverged",
             "mse_x": float(r) if r < 89 else 1e6, "mse_y": 0.0, "mse_z": 0.0, "max_tilt_deg": 1.0,
             "sat_frac": 0.0, "fuel_kg": 1.0} for r in range(100)]
    a = summary(pd.DataFrame(rows), ["controller"], {}).iloc[0]
    k = next(k for k in range(1, 101) if stats.binom.cdf(k - 1, 100, 0.95) >= 0.95)
    assert k == 99 and a["mse_x_tol_95_95"] == math.inf
    assert a["mse_x_p95"] == math.inf and a["mse_x_max"] == math.inf and a["mse_x_p99"] == math.inf
    assert a["mse_x_median"] == pytest.approx(np.percentile(np.r_[np.arange(89.0), np.full(11, 1e9)], 50))
    assert a["mse_x_mean"] == pytest.approx(44.0) and a["mse_x_std"] == pytest.approx(np.std(np.arange(89.0), ddof=1))
    # all ok: the bound is that order statistic of the finite values
    ok = pd.DataFrame(rows).assign(status="ok", mse_x=np.arange(100.0))
    assert summary(ok, ["controller"], {}).iloc[0]["mse_x_tol_95_95"] == 98.0


def test_touchdown_statistics_are_empty_for_a_case_that_is_no_descent_even_with_a_diverged_run():
    rows = [{"case_id": kind, "trajectory": kind, "replicate": r, "status": "ok" if r else "diverged",
             "mse_x": 1.0, "td_vz_m_s": 0.5 + r / 10 if kind == "descent" and r else math.nan}
            for kind in ("circle", "hover", "descent") for r in range(4)]
    s = summary(pd.DataFrame(rows), ["trajectory"], {}).set_index("trajectory")
    stats_ = [c for c in s if c.startswith("td_vz_m_s_")]
    assert len(stats_) == 9 and s.loc[["circle", "hover"], stats_].isna().all().all()
    assert s.loc["circle", "mse_x_max"] == math.inf  # the diverged run still counts where it is measured
    assert s.loc["descent", "td_vz_m_s_max"] == math.inf and s.loc["descent", "td_vz_m_s_mean"] == pytest.approx(0.7)


def test_paired_differences_on_known_pairs_in_any_row_order():
    rows = []
    for r in range(11):
        base = 1.0 + r
        diff = -0.1 if r < 8 else 0.1  # A below B in 8 of the 10 replicates that pair
        rows += [{"controller": "A", "replicate": r, "status": "ok", "mse_z": base + diff, "snr_db": 80.0},
                 {"controller": "B", "replicate": r, "status": "diverged" if r == 10 else "ok",
                  "mse_z": 99.0 if r == 10 else base, "snr_db": 80.0}]
    shuffled = pd.DataFrame(rows).sample(frac=1.0, random_state=3)
    p = paired(shuffled, ["controller", "snr_db"], "controller", "mse_z").iloc[0]
    assert (p["a"], p["b"], p["n_pairs"]) == ("A", "B", 10)  # the diverged replicate does not pair
    assert p["a_beats_b"] == 0.8
    assert p["mean_diff"] == pytest.approx(-0.06)
    assert p["mean_diff_lo"] < -0.06 < p["mean_diff_hi"]
    d = [(1.0 + r + (-0.1 if r < 8 else 0.1)) - (1.0 + r) for r in range(10)]
    assert p["wilcoxon_p"] == pytest.approx(stats.wilcoxon(d).pvalue)


def one_experiment_and_a_random_case() -> pd.DataFrame:
    """Case F (no random input): one run, mse_z 2.0; cases R and S: replicates 0..5, random."""
    rows = [{"controller": "F", "replicate": 0, "status": "ok", "mse_z": 2.0, "random": False},
            {"controller": "G", "replicate": 0, "status": "ok", "mse_z": 2.5, "random": False}]
    rows += [{"controller": "R", "replicate": r, "status": "ok", "mse_z": 1.0 + 0.5 * r, "random": True}
             for r in range(6)]
    metrics = {m: 1.0 for m in ("mse_x", "mse_y", "max_tilt_deg", "sat_frac", "fuel_kg")}
    return pd.DataFrame(rows).assign(**metrics).sample(frac=1.0, random_state=0)


def test_two_cases_without_random_input_give_their_difference_and_no_p_value():
    p = paired(one_experiment_and_a_random_case(), ["controller"], "controller", "mse_z",
               levels=["F", "G", "R"]).set_index(["a", "b"])
    fg = p.loc[("F", "G")]
    assert fg["n_pairs"] == 1 and not fg["random"] and fg["mean_diff"] == -0.5
    assert math.isnan(fg["wilcoxon_p"]) and math.isnan(fg["mean_diff_lo"]) and math.isnan(fg["a_beats_b_lo"])
    # one experiment against a random case pairs with each of its replicates
    fr = p.loc[("F", "R")]
    d = 2.0 - (1.0 + 0.5 * np.arange(6))
    assert fr["n_pairs"] == 6 and fr["random"] and fr["mean_diff"] == pytest.approx(d.mean())
    assert fr["wilcoxon_p"] == pytest.approx(stats.wilcoxon(d).pvalue)
    # the t interval's lower end, written out: mean - t_{0.975, 5} s / sqrt(6)
    t_interval_lo = d.mean() - stats.t.ppf(0.975, 5) * np.std(d, ddof=1) / math.sqrt(6)
    assert fr["mean_diff_lo"] == pytest.approx(t_interval_lo, rel=1e-12)


def test_a_case_without_random_input_is_summarised_as_n_1_with_no_interval():
    s = summary(one_experiment_and_a_random_case(), ["controller"], {"mse_z_max": 2.2}).set_index("controller")
    f, r = s.loc["F"], s.loc["R"]
    assert (f["n"], f["random"], f["mse_z_mean"], f["p_fail"], f["n_fail"]) == (1, False, 2.0, 0.0, 0)
    for col in ("mse_z_mean_lo", "mse_z_mean_hi", "p_fail_lo", "p_fail_hi", "p_diverge_lo", "success_lower_95"):
        assert math.isnan(f[col]), col
    assert s.loc["G", "p_fail"] == 1.0 and math.isnan(s.loc["G", "p_fail_hi"])
    # 3 of 6 fail (mse_z 2.5, 3.0, 3.5 > 2.2): Clopper-Pearson's upper end beta.ppf(0.975, 4, 3) = 0.8819
    assert r["random"] and r["n"] == 6 and r["n_fail"] == 3
    assert r["p_fail_hi"] == pytest.approx(stats.beta.ppf(0.975, 4, 3), rel=1e-9)
    assert r["p_fail_hi"] == pytest.approx(0.8819, abs=5e-5)
