"""The Kalman filter of docs/model.md, "State estimator", against a matrix transcription and scipy's
steady state, and what it does to whole runs."""

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import examples

import reference_model as ref
from pipeline.sim import RunParams, simulate
from pipeline.sim.estimator import COV, EST, INPUT, SIZE, axis_states, filter_measurement, set_inputs
from pipeline.sim.flight import prepare, timing
from pipeline.sim.sensors import measurement_variances

CONTROLLERS = ("linear", "geometric", "weighted_geometric")
T = 0.1  # the attitude period


def covariance(f: np.ndarray, axis: int) -> np.ndarray:
    """Axis ``axis``'s 2 x 2 covariance, from the three numbers the filter keeps."""
    p11, p12, p22 = f[COV + 3 * axis:COV + 3 * axis + 3]
    return np.array([[p11, p12], [p12, p22]])


@settings(max_examples=examples(40), deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.01, 2.0), st.floats(0.01, 2.0), st.booleans())
def test_the_filter_is_six_independent_two_state_kalman_filters(seed, q_accel, q_angular, exact_rates):
    rng = np.random.default_rng(seed)
    variances = rng.uniform(1e-6, 1e-1, 12)
    if exact_rates:
        variances[9:12] = 0.0  # one state exact, the other noisy: still a proper update
    f = np.zeros(SIZE)
    truth = rng.normal(size=12) * 3.0
    filter_measurement(f, truth.copy(), variances, T, q_accel, q_angular, True)
    states = [(truth[list(axis_states(a))], np.diag(variances[list(axis_states(a))])) for a in range(6)]
    for _ in range(15):
        inputs = rng.normal(size=6)
        f[INPUT:INPUT + 6] = inputs
        measured = rng.normal(size=12) * 3.0
        meas = measured.copy()
        filter_measurement(f, meas, variances, T, q_accel, q_angular, False)
        for a in range(6):
            i, j = axis_states(a)
            x, P = ref.kalman_axis(*states[a], inputs[a], np.array([measured[i], measured[j]]),
                                   np.diag([variances[i], variances[j]]), T,
                                   q_accel if a < 3 else q_angular, angle=a >= 3)
            states[a] = (x, P)
            np.testing.assert_allclose(f[[EST + i, EST + j]], x, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(covariance(f, a), P, rtol=1e-7, atol=1e-15)
        np.testing.assert_array_equal(meas, f[EST:EST + 12])  # the controllers read the estimate


def test_the_covariance_converges_to_scipys_steady_state():
    r_pos, r_vel, q = 0.04, 1e-3, 0.3
    F = np.array([[1.0, T], [0.0, 1.0]])
    Q = q * q * np.array([[T ** 4 / 3, T ** 3 / 2], [T ** 3 / 2, T * T]])
    R = np.diag([r_pos, r_vel])
    prior = scipy.linalg.solve_discrete_are(F.T, np.eye(2), Q, R)
    posterior = prior - prior @ np.linalg.solve(prior + R, prior)
    variances = np.array([r_pos] * 3 + [r_vel] * 3 + [1e-4] * 6)
    f = np.zeros(SIZE)
    filter_measurement(f, np.zeros(12), variances, T, q, q, True)
    for _ in range(3000):
        filter_measurement(f, np.zeros(12), variances, T, q, q, False)
    for axis in range(3):
        np.testing.assert_allclose(covariance(f, axis), posterior, rtol=1e-9)


@settings(max_examples=examples(40), deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=10, max_size=10), st.floats(1000.0, 30000.0))
def test_the_inputs_are_what_the_commanded_thrust_and_moments_do(v, u1):
    eta, w, moments = np.array(v[0:3]) * [1.2, 1.2, 3.0], np.array(v[3:6]), np.array(v[6:9]) * 500.0
    mass, gravity, inertia = 2000.0 * (1.0 + 0.2 * v[9]), 3.711, np.array([1500.0, 1600.0, 2250.0])
    f = np.zeros(SIZE)
    f[EST + 6:EST + 9], f[EST + 9:EST + 12] = eta, w
    set_inputs(f, u1, moments, mass, gravity, inertia)
    accel = u1 / mass * ref.rotation(eta)[:, 2] - np.array([0.0, 0.0, gravity])
    alpha = (moments - np.cross(w, inertia * w)) / inertia
    np.testing.assert_allclose(f[INPUT:INPUT + 6], np.concatenate([accel, alpha]), rtol=1e-12, atol=1e-12)


def test_the_measurement_variances_come_from_the_measured_groups_and_the_absolute_sigmas():
    meas = np.arange(1.0, 13.0)
    relative = np.array([1e-2, 1e-3, 0.0, 1e-1, 0.5])
    absolute = np.array([-1.0, -1.0, -1.0, 0.02, -1.0])  # the rates' absolute sigma overrides SNR
    out = measurement_variances(meas, relative, absolute, np.empty(12))
    rms = [np.sqrt(np.mean(meas[3 * g:3 * g + 3] ** 2)) for g in range(3)]
    expected = np.repeat([(1e-2 * rms[0]) ** 2, (1e-3 * rms[1]) ** 2, 0.0, 0.02 ** 2], 3)
    np.testing.assert_allclose(out, expected, rtol=1e-14)


def test_each_process_noise_reaches_its_own_filters():
    p = RunParams(estimator="kalman", kalman_accel_m_s2=0.3, kalman_ang_accel_rad_s2=0.05)
    assert list(prepare(p, timing(p, 0))["estimator"]) == [1.0, 0.3, 0.05]
    base = dict(controller="geometric", sensor_snr_db=30.0, thruster_snr_db=30.0, seed=1)
    raw = simulate(RunParams(**base)).metrics

    def flown(q_accel: float, q_angular: float) -> dict:
        return simulate(RunParams(**base, estimator="kalman", kalman_accel_m_s2=q_accel,
                                  kalman_ang_accel_rad_s2=q_angular)).metrics

    # a huge process noise trusts the sensors: the filters pass the measurement through
    assert flown(1e6, 1e6)["mse_z"] == pytest.approx(raw["mse_z"], rel=1e-3)
    assert flown(1e6, 0.1)["mse_z"] == pytest.approx(raw["mse_z"], rel=0.02)  # position filters off
    assert flown(0.1, 1e6)["mse_z"] <= 0.5 * raw["mse_z"]  # position filters on, attitude ones off


def test_the_filter_works_on_absolute_sensor_sigmas():
    noisy = RunParams(controller="geometric", position_sigma_m=0.3, seed=1)
    assert simulate(noisy.replace(estimator="kalman")).metrics["mse_z"] <= 0.5 * simulate(noisy).metrics["mse_z"]


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_filter_at_least_halves_mse_z_at_30_db_and_below(controller):
    for snr in (30.0, 20.0):
        def mse_z(estimator: str) -> float:
            return np.mean([simulate(RunParams(controller=controller, sensor_snr_db=snr, thruster_snr_db=snr,
                                               estimator=estimator, seed=s)).metrics["mse_z"] for s in range(4)])
        assert mse_z("kalman") <= 0.5 * mse_z("none"), snr


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_filter_lowers_the_lateral_error_and_the_oscillation_at_20_db(controller):
    def mean(estimator: str, metric: str) -> float:
        return np.mean([simulate(RunParams(controller=controller, sensor_snr_db=20.0, thruster_snr_db=20.0,
                                           estimator=estimator, seed=s)).metrics[metric] for s in range(4)])
    for metric in ("mse_x", "mse_y", "osc_tilt_deg", "fuel_kg"):
        assert mean("kalman", metric) < mean("none", metric), metric


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_filter_leaves_a_noise_free_run_and_changes_a_90_db_run_by_less_than_5_percent(controller):
    clean = simulate(RunParams(controller=controller)).metrics
    exact = simulate(RunParams(controller=controller, estimator="kalman")).metrics
    np.testing.assert_equal(exact, clean)  # exact sensors
    # at 90 dB the filter is at work (it weighs its model against the sensors) yet flies the clean run
    filtered = simulate(RunParams(controller=controller, estimator="kalman", sensor_snr_db=90.0,
                                  thruster_snr_db=90.0)).metrics
    raw = simulate(RunParams(controller=controller, sensor_snr_db=90.0, thruster_snr_db=90.0)).metrics
    assert filtered != raw
    for m in ("mse_x", "mse_y", "mse_z", "max_tilt_deg", "fuel_kg"):
        assert filtered[m] == pytest.approx(clean[m], rel=0.05), m
