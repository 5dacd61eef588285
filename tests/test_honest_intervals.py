"""No zero-width interval for a random sample (issue 29, item 1): equal values do not make a mean
known. Ten zeros of a metric that is 1 in a fifth of runs come 11% of the time (scipy's exact
binomial), so an interval [0, 0] at 95% would be refuted by the data it came from."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis.stats.differences import mean_change_from, paired_mean_change, welch_mean_change
from analysis.stats.summary import case_summary
from pipeline.expand.stopping import judge
from pipeline.inference.intervals import mean_interval
from pipeline.spec.load import load_spec

STOPPING = """
[study]
name = "halfwidth"
seed = 1
[noise]
snr_db = 40.0
[stopping]
batch = 10
max_replicates = 50
mean_halfwidth = { sat_frac = 0.01 }
"""


def test_ten_equal_values_are_consistent_with_a_mean_far_from_them():
    """The reason: 0 of 10 is no rare outcome at a true mean of 0.2, so [0, 0] cannot be a 95% interval."""
    assert stats.binom.pmf(0, 10, 0.2) == pytest.approx(0.107, abs=1e-3)
    assert stats.binomtest(0, 10).proportion_ci(0.95, "exact").high > 0.3


@pytest.mark.parametrize("value, n", [(0.0, 10), (0.0, 40), (2.5, 3)])
def test_a_sample_of_equal_values_has_a_mean_and_no_interval(value, n):
    mean, lo, hi = mean_interval(np.full(n, value))
    assert mean == value and math.isnan(lo) and math.isnan(hi)


def test_changes_between_samples_that_do_not_vary_have_no_interval():
    zeros, ones = np.zeros(12), np.ones(12)
    for est, lo, hi in (welch_mean_change(zeros, ones), paired_mean_change(zeros, ones),
                        mean_change_from(0.5, ones, +1)):
        assert est in (0.5, 1.0) and math.isnan(lo) and math.isnan(hi)
    est, lo, hi = welch_mean_change(zeros, np.r_[ones[:-1], 0.0])  # one sample varies: Welch's interval
    assert math.isfinite(lo) and lo < est < hi


def test_a_summary_lists_the_metrics_whose_mean_has_no_interval():
    runs = pd.DataFrame({"status": ["ok"] * 40, "random": True, "sat_frac": 0.0,
                         "mse_z": np.linspace(0.1, 0.5, 40), "fuel_kg": 100.0})
    row = case_summary(runs, {})
    assert row["sat_frac_mean"] == 0.0 and math.isnan(row["sat_frac_mean_lo"]) and math.isnan(row["sat_frac_mean_hi"])
    assert set(row["mean_no_interval"].split(", ")) == {"sat_frac", "fuel_kg"}
    assert math.isfinite(row["mse_z_mean_lo"])
    one = case_summary(runs.iloc[:1].assign(random=False), {})  # one experiment: no interval, no note
    assert one["mean_no_interval"] == ""


def test_a_stopping_half_width_target_never_closes_on_equal_values(write_spec):
    spec = load_spec(write_spec(STOPPING))
    rows = pd.DataFrame({"status": ["ok"] * 10, "sat_frac": 0.0})
    j = judge(rows, np.zeros(10, bool), spec, "")
    assert not j.met and j.mean_halfwidths["sat_frac"] == math.inf
    varied = rows.assign(sat_frac=np.r_[np.zeros(9), 1e-3])  # a t half-width of 0.00023: met
    assert judge(varied, np.zeros(10, bool), spec, "").met
