"""Three numbers that said more than they showed (issue 29, item 7): drivers.csv's n is the pairs
rho is of, the SNR floor is an observation with its exact bound beside it, and the sequential
spending is described for what it spends."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import pipeline.inference.sequential as sequential
from analysis.stats.options import snr_limits
from analysis.stats.rank_correlations import drivers
from pipeline.inference.sequential import claim_design, spent


def test_a_rank_correlation_counts_the_pairs_it_is_of():
    rng = np.random.default_rng(3)
    x = rng.normal(size=50)
    y = x + rng.normal(size=50)
    y[:20] = np.nan  # osc_tilt_deg of short flights: not measured
    runs = pd.DataFrame({"status": "ok", "mass_scale": x, "osc_tilt_deg": y})
    row = drivers(runs, ["mass_scale"], group=None, metrics=("osc_tilt_deg",)).iloc[0]
    assert row["n"] == 30
    assert row["rho"] == pytest.approx(stats.spearmanr(x[20:], y[20:]).statistic)


def test_no_failure_down_to_an_snr_is_a_floor_with_its_exact_bound_not_a_pass():
    summary = pd.DataFrame([{"controller": "a", "snr_db": snr, "n": 100, "n_fail": k, "p_fail": k / 100,
                             "p_fail_lo": 0.0, "p_fail_hi": 1.0} for snr, k in ((60.0, 0), (40.0, 0), (20.0, 4))])
    t = snr_limits(summary, ["controller", "snr_db"])
    assert "meets_down_to_db" not in t and (t["no_failure_down_to_db"] == 40.0).all()
    clean = t[t["n_fail"] == 0]
    # 0 of 100: P(fail) < 1 - 0.05^(1/100) = 2.95%, scipy's exact one-sided binomial bound
    exact = stats.binomtest(0, 100, alternative="less").proportion_ci(0.95, "exact")
    assert clean["p_fail_upper_95"].to_numpy() == pytest.approx([1 - 0.05 ** 0.01] * 2)
    assert clean["p_fail_upper_95"].iloc[0] == pytest.approx(exact.high, rel=1e-9)
    assert round(clean["p_fail_upper_95"].iloc[0], 3) == 0.030
    four = stats.binomtest(4, 100, alternative="less").proportion_ci(0.95, "exact").high
    assert t.loc[t["n_fail"] == 4, "p_fail_upper_95"].iloc[0] == pytest.approx(four, rel=1e-9)


def test_the_spending_is_described_for_what_it_spends():
    first = spent(1, 60)
    pocock = math.log(1 + (math.e - 1) / 60)  # Lan and DeMets' Pocock-type spending at t = 1/60
    assert first == pytest.approx(math.log(2) / math.log(61)) and round(first, 3) == 0.169
    assert round(pocock, 3) == 0.028
    doc = sequential.__doc__
    assert "Pocock-like" not in doc and "16.9%" in doc and "2.8%" in doc
    # the design spends it: at the first of 60 looks (10 runs, a claim of 50% at 95%), the widest
    # boundary whose P(shown) at exactly the claim stays within 16.9% of alpha (scipy's binomial)
    design = claim_design(10, 600, 0.5, 0.95)
    assert len(design.looks) == 60
    a = design.lower[0]
    assert stats.binom.cdf(a, 10, 0.5) <= 0.05 * first < stats.binom.cdf(a + 1, 10, 0.5)
