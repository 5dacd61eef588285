"""The landing footprint (analysis/landing.csv; docs/model.md, "Descent and touchdown"): the 99% prediction
ellipse against its coverage on synthetic Gaussian samples, and a footprint known in closed form flown."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis.landing_report import share
from analysis.stats.landing import chi2_r2, hotelling_r2, landing_table, prediction_ellipse
from pipeline.sim import RunParams
from pipeline.sim.flight import simulate_batch


def mean_coverage(r2: float | None, samples: int = 1000, n: int = 30, fresh: int = 1000) -> float:
    """The mean fraction of fresh points inside the ellipse of each of ``samples`` Gaussian samples of n."""
    rng = np.random.default_rng(30)
    cov = np.array([[4.0, 1.5], [1.5, 1.0]])  # correlated, unequal axes: the ellipse must turn and stretch
    covered = []
    for _ in range(samples):
        e = prediction_ellipse(rng.multivariate_normal([3.0, -1.0], cov, n), r2)
        covered.append(e.inside(rng.multivariate_normal([3.0, -1.0], cov, fresh)).mean())
    return float(np.mean(covered))


def test_hotellings_ellipse_covers_the_next_touchdown_99_percent_of_the_time():
    assert mean_coverage(None) == pytest.approx(0.99, abs=0.003)


def test_the_chi_square_radius_falls_short_at_small_n():
    assert chi2_r2() < hotelling_r2(30)
    assert mean_coverage(chi2_r2()) == pytest.approx(0.977, abs=0.004)  # well below 0.99


def test_the_hotelling_radius_is_its_closed_form():
    n = 30
    assert hotelling_r2(n) == pytest.approx(2 * 31 * 29 / (30 * 28) * stats.f.ppf(0.99, 2, 28))
    assert hotelling_r2(100_000) == pytest.approx(chi2_r2(), rel=1e-3)  # known parameters in the limit


def test_the_ellipse_axes_and_angle_are_the_covariances_eigen_decomposition():
    e = prediction_ellipse(np.zeros(2), 9.0)._replace(cov=np.array([[1.0, 0.0], [0.0, 4.0]]))
    a, b, angle = e.axes()
    assert (a, b, angle) == pytest.approx((6.0, 3.0, 90.0))  # major axis along +y
    e = e._replace(cov=np.array([[2.5, 1.5], [1.5, 2.5]]))  # eigenvalues 4 and 1 along the diagonals
    assert e.axes() == pytest.approx((6.0, 3.0, 45.0))
    e = e._replace(cov=np.array([[2.5, -1.5], [-1.5, 2.5]]))
    assert e.axes()[2] == pytest.approx(135.0)  # in [0, 180)


def runs_frame(rows: list[dict]) -> pd.DataFrame:
    """Stored-like rows of a descent case."""
    return pd.DataFrame(rows).assign(trajectory="descent", case_id="c")


def touchdown(x: float, y: float, vz: float = 0.8, status: str = "ok") -> dict:
    """A stored-like row of a run that touched down at (x, y)."""
    return {"status": status, "td_x_m": x, "td_y_m": y, "td_miss_m": math.hypot(x, y), "td_vz_m_s": vz}


NO_TOUCHDOWN = {"status": "no_touchdown", "td_x_m": math.nan, "td_y_m": math.nan, "td_miss_m": math.nan,
                "td_vz_m_s": math.nan}


def test_p_within_and_p_safe_count_every_run_a_run_that_did_not_land_outside():
    rows = ([touchdown(0.5, 0.0)] * 5 + [touchdown(0.5, 0.0, vz=2.0)] + [touchdown(3.0, 0.0)]
            + [touchdown(0.1, 0.1, vz=2.0)] + [NO_TOUCHDOWN] * 2)
    row = landing_table(runs_frame(rows).assign(landing_radius_m=2.0), [], {"td_vz_m_s_max": 1.5}).iloc[0]
    assert (row["n"], row["n_touched"]) == (10, 8)
    ci = stats.binomtest(7, 10).proportion_ci(method="exact")  # the two that did not land, and the one at 3 m
    assert (row["p_within"], row["p_within_lo"], row["p_within_hi"]) == pytest.approx((0.7, ci.low, ci.high))
    ci = stats.binomtest(6, 10).proportion_ci(method="exact")  # the two hard ones and the two that did not land
    assert (row["p_safe"], row["p_safe_lo"], row["p_safe_hi"]) == pytest.approx((0.6, ci.low, ci.high))
    assert row["miss_p99"] == math.inf and math.isnan(row["miss_p99_hi"])  # n too small for a 99/95 bound


def test_the_share_inside_the_ellipse_of_a_hand_made_footprint():
    """7 points at each of (+-1, 0), (0, +-1) and two at (+-10, 0): mean 0, covariance diag(214, 14) / 29, so
    d^2 = 29 x^2 / 214 + 29 y^2 / 14: 2.07 at (0, 1), 13.55 at (10, 0), either side of Hotelling's 11.7 at n = 30."""
    points = [(1, 0), (-1, 0), (0, 1), (0, -1)] * 7 + [(10, 0), (-10, 0)]
    row = landing_table(runs_frame([touchdown(x, y) for x, y in points]).assign(landing_radius_m=2.0), [], {}).iloc[0]
    assert 29 / 14 < hotelling_r2(30) < 2900 / 214
    assert row["ellipse_inside"] == 28 / 30
    assert (row["cov_xx"], row["cov_xy"], row["cov_yy"]) == pytest.approx((214 / 29, 0.0, 14 / 29))
    r2 = hotelling_r2(30)
    assert (row["ellipse_a_m"], row["ellipse_b_m"], row["ellipse_angle_deg"]) == pytest.approx(
        (math.sqrt(r2 * 214 / 29), math.sqrt(r2 * 14 / 29), 0.0))


@pytest.mark.parametrize("touched", [0, 1, 2])
def test_fewer_than_three_touchdowns_leave_the_ellipse_empty(touched):
    rows = [touchdown(1.0, 3.0), touchdown(3.0, 1.0)][:touched] + [NO_TOUCHDOWN] * 3
    row = landing_table(runs_frame(rows).assign(landing_radius_m=2.0), [], {}).iloc[0]
    assert (row["n"], row["n_touched"]) == (touched + 3, touched)
    empty = ["cov_xx", "cov_xy", "cov_yy", "ellipse_a_m", "ellipse_b_m", "ellipse_angle_deg", "ellipse_inside"]
    assert row[empty].isna().all()
    means = ((math.nan, math.nan), (1.0, 3.0), (2.0, 2.0))[touched]
    np.testing.assert_equal((row["td_x_mean"], row["td_y_mean"]), means)


def test_a_run_with_a_missing_touchdown_coordinate_is_no_touchdown_point():
    rows = [touchdown(1.0, 0.0), touchdown(-1.0, 0.0), touchdown(0.0, 1.0), touchdown(0.0, -1.0),
            {**touchdown(0.5, 0.5), "td_y_m": math.nan}]
    row = landing_table(runs_frame(rows).assign(landing_radius_m=2.0), [], {}).iloc[0]
    assert (row["n"], row["n_touched"]) == (5, 4)
    assert (row["td_x_mean"], row["td_y_mean"], row["ellipse_inside"]) == (0.0, 0.0, 1.0)
    assert (row["cov_xx"], row["cov_xy"], row["cov_yy"]) == pytest.approx((2 / 3, 0.0, 2 / 3))
    assert row["p_within"] == 0.8  # 4 of 5: the run without its point is not known within


def test_identical_touchdowns_give_a_point_ellipse_at_angle_zero():
    row = landing_table(runs_frame([touchdown(0.3, -0.2)] * 5).assign(landing_radius_m=2.0), [], {}).iloc[0]
    assert (row["cov_xx"], row["cov_xy"], row["cov_yy"]) == (0.0, 0.0, 0.0)
    assert (row["ellipse_a_m"], row["ellipse_b_m"], row["ellipse_angle_deg"]) == (0.0, 0.0, 0.0)
    assert row["ellipse_inside"] == 1.0 and row["p_within"] == 1.0


@pytest.mark.parametrize("random", [True, False])
def test_a_case_with_no_random_input_has_its_shares_without_intervals(random):
    """One noise-free run is a fact: summary.csv's rule (is_random) leaves its intervals empty."""
    runs = runs_frame([touchdown(0.5, 0.0)]).assign(landing_radius_m=2.0, random=random)
    row = landing_table(runs, [], {}).iloc[0]
    assert (row["p_within"], row["p_safe"]) == (1.0, 1.0)
    bounds = row[["p_within_lo", "p_within_hi", "p_safe_lo", "p_safe_hi"]].to_numpy(float)
    if random:
        low = stats.binomtest(1, 1).proportion_ci(method="exact").low  # 0.025
        np.testing.assert_allclose(bounds, [low, 1.0, low, 1.0])
        assert share(row, "p_safe") == "1 [0.025, 1] (95% exact)"
    else:
        assert np.isnan(bounds).all() and math.isnan(row["miss_p99_hi"])
        assert share(row, "p_safe") == "1"  # the report's words say no interval either


def test_the_miss_percentiles_upper_bound_is_its_order_statistic():
    rng = np.random.default_rng(1)
    miss = rng.rayleigh(1.0, 1000)
    rows = runs_frame([{"status": "ok", "td_x_m": m, "td_y_m": 0.0, "td_miss_m": m} for m in miss])
    row = landing_table(rows.assign(landing_radius_m=2.0), [], {}).iloc[0]
    k = int(stats.binom.ppf(0.95, 1000, 0.99))  # smallest k with P(Binomial(n, 0.99) <= k) >= 0.95
    assert row["miss_p99_hi"] == np.sort(miss)[k]
    assert row["miss_p99"] == pytest.approx(np.percentile(miss, 99))
    assert row["miss_p99"] < row["miss_p99_hi"]


@pytest.fixture(scope="module")
def biased_landings() -> pd.DataFrame:
    """40 noise-free descents, each with a position bias drawn N(0, 1 m) per horizontal axis (a vertical
    one would move the touchdown time, and with it the 4.5 mm the vehicle lags the approach by)."""
    rng = np.random.default_rng(2026)
    bias = np.column_stack([rng.normal(0.0, 1.0, (40, 2)), np.zeros(40)])
    params = [RunParams(trajectory="descent", duration_s=55.0, position_bias_m=tuple(b)) for b in bias]
    rows = [{"status": r.status, **r.metrics, "bias_x": b[0], "bias_y": b[1], "landing_radius_m": 2.0}
            for r, b in zip(simulate_batch(params), bias)]
    return runs_frame(rows)


def test_a_dispersed_position_bias_lands_the_vehicle_at_minus_the_bias(biased_landings):
    runs = biased_landings
    assert (runs["status"] == "ok").all()
    np.testing.assert_allclose(runs["td_x_m"], -runs["bias_x"], atol=0.01)
    np.testing.assert_allclose(runs["td_y_m"], -runs["bias_y"], atol=0.01)


def test_the_footprint_of_a_unit_gaussian_bias_is_its_closed_form(biased_landings):
    runs = biased_landings
    row = landing_table(runs, [], {}).iloc[0]
    n = len(runs)
    radius = math.sqrt(hotelling_r2(n))
    # the ellipse of the points, computed apart: the semi-axes are sqrt(r2 * eigenvalues of their covariance)
    values = np.linalg.eigvalsh(np.cov(-runs[["bias_x", "bias_y"]].to_numpy(), rowvar=False))
    assert (row["ellipse_a_m"], row["ellipse_b_m"]) == pytest.approx(tuple(radius * np.sqrt(values[::-1])), rel=0.02)
    # near the Hotelling radius times the bias' 1 m (a sample of 40 knows a sigma to about 11%)
    assert row["ellipse_b_m"] <= row["ellipse_a_m"]
    assert row["ellipse_a_m"] == pytest.approx(radius, rel=0.35)
    assert row["ellipse_b_m"] == pytest.approx(radius, rel=0.35)
    assert row["p_within_lo"] <= 1.0 - math.exp(-2.0) <= row["p_within_hi"]  # P(|N(0, I)| <= 2 m) = 0.8647
    assert row["ellipse_inside"] >= 0.9 and row["p_safe"] == 1.0  # every run ok, no requirement given
    assert 0.0 <= row["ellipse_angle_deg"] < 180.0
