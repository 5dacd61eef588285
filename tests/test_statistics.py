"""Intervals, summaries and paired comparisons against known values."""

import math

import numpy as np
import pandas as pd
import pytest

from analysis.stats.intervals import (mean_interval, proportion_interval, spearman_interval,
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
    assert mean_interval(np.full(5, 0.3)) == (0.3, 0.3, 0.3)


def test_spearman_interval_covers_a_known_monotone_relation():
    rng = np.random.default_rng(0)
    x = rng.uniform(size=500)
    rho, lo, hi, p = spearman_interval(x, x + 0.3 * rng.normal(size=500))
    assert 0.6 < lo < rho < hi < 0.8 and p < 1e-20
    assert math.isnan(spearman_interval(np.ones(10), x[:10])[0])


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
    assert b["p_diverge"] == 0.1 and b["p_diverge_hi"] == pytest.approx(proportion_interval(1, 10)[2])
    assert a["runs_for_99.73_90"] == 852 and not a["claim_99.73_90"]


def test_paired_differences_on_known_pairs():
    rows = []
    for r in range(10):
        base = 1.0 + r
        diff = -0.1 if r < 8 else 0.1  # A below B in 8 of 10 replicates
        rows += [{"controller": "A", "replicate": r, "status": "ok", "mse_z": base + diff, "snr_db": 80.0},
                 {"controller": "B", "replicate": r, "status": "ok", "mse_z": base, "snr_db": 80.0}]
    p = paired(pd.DataFrame(rows), ["controller", "snr_db"], "controller", "mse_z").iloc[0]
    assert (p["a"], p["b"], p["n_pairs"]) == ("A", "B", 10)
    assert p["a_beats_b"] == 0.8
    assert p["mean_diff"] == pytest.approx(-0.06)
    assert p["mean_diff_lo"] < -0.06 < p["mean_diff_hi"]
