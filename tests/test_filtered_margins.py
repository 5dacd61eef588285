"""The linearised loops of runs that fly the Kalman filter (analysis/margins/filtered.py):
exact sensors give the raw loops, each lifted loop reproduces a step-by-step flight of the compiled
filter with a linear plant, and the margins come out well-conditioned and as physics expects."""

import control
import numpy as np
import pytest
import scipy.linalg
from scipy import signal

from analysis.margins.compute import loop_margins
from analysis.margins.filtered import attitude, lateral, steady_gain, vertical, white_acceleration
from analysis.margins.hover import LateralPlant, lateral_plant
from analysis.margins.linearise import run_loops
from pipeline.sim import RunParams
from pipeline.sim.estimator import COV, EST, INPUT, SIZE, filter_measurement
from pipeline.store.row import parameter_values

T_ATT, T_POS, G = 0.1, 0.5, 3.711
NOMINAL = parameter_values(RunParams(inertia_scale=(1.0, 1.1, 0.9), mass_scale=1.1))


def test_exact_sensors_give_the_raw_loops():
    raw = run_loops(NOMINAL)
    for extra in ({"sensor_snr_db": float("inf")}, {"sensor_snr_db": 30.0, "noise_model": "process"}):
        for name, loop in run_loops({**NOMINAL, "estimator": "kalman", **extra}).items():
            assert np.array_equal(loop.A, raw[name].A) and np.array_equal(loop.K, raw[name].K), name
    # noisy positions only: the attitude loops keep the raw measurement, the others carry the filter
    mixed = run_loops({**NOMINAL, "estimator": "kalman", "sensor_snr_db": float("inf"), "position_sigma_m": 0.3})
    assert np.array_equal(mixed["roll"].A, raw["roll"].A) and mixed["z"].A.shape == (4, 4)


class Filter:
    """One axis of the compiled filter, started at its steady state (a fixed point of its Riccati
    recursion, so its gain is the steady one from the first step)."""

    def __init__(self, axis: int, q: float, r: tuple[float, float], estimate: np.ndarray) -> None:
        F, _, Q = white_acceleration(T_ATT, q)
        R = np.diag(r)
        prior = scipy.linalg.solve_discrete_are(F.T, np.eye(2), Q, R)
        post = prior - prior @ np.linalg.solve(prior + R, prior)
        self.axis, self.q, self.f = axis, q, np.zeros(SIZE)
        self.i, self.j = (axis, axis + 3) if axis < 3 else (axis + 3, axis + 6)
        self.variances = np.full(12, 1e-2)
        self.variances[[self.i, self.j]] = r
        self.f[COV + 3 * axis:COV + 3 * axis + 3] = post[0, 0], post[0, 1], post[1, 1]
        self.f[[EST + self.i, EST + self.j]] = estimate

    def fold(self, state: np.ndarray, u: float) -> np.ndarray:
        """Predict with the input held over the period just flown, update with the exact state."""
        self.f[INPUT + self.axis] = u
        meas = np.zeros(12)
        meas[[self.i, self.j]] = state
        filter_measurement(self.f, meas, self.variances, T_ATT, self.q, self.q, False)
        return self.f[[EST + self.i, EST + self.j]].copy()


def test_the_attitude_loop_with_the_filter_is_the_flight_of_the_compiled_filter():
    """The loop is broken at the command, which the plant and the filter both get: with a
    disturbance d added to it, s+ = (A - B K) s + B d checks A and B each."""
    gain, kp, kd, q, r = 1 / 1.1, 4.0, 3.6, 0.1, (4e-4, 1e-5)
    loop = attitude(gain, kp, kd, T_ATT, steady_gain(T_ATT, q, *r))
    x, est = np.array([0.1, -0.05]), np.array([0.08, 0.0])
    filt, d = Filter(3, q, r, est), np.random.default_rng(1).normal(size=30)
    s = np.concatenate([x, est])
    for k in range(30):
        u = -(kp * est[0] + kd * est[1]) + d[k]
        x = np.array([x[0] + T_ATT * x[1] + gain * u * T_ATT ** 2 / 2, x[1] + gain * u * T_ATT])
        est = filt.fold(x, u)
        s = loop.closed() @ s + loop.B[:, 0] * d[k]
        np.testing.assert_allclose(s, np.concatenate([x, est]), atol=1e-12)


@pytest.mark.parametrize("ki", [0.0, 0.2])
def test_the_vertical_loop_with_the_filter_is_the_flight_of_the_compiled_filter(ki):
    gain, kp, kd, q, r = 1 / 1.1, 0.64, 1.44, 0.1, (0.04, 1e-3)
    loop = vertical(gain, kp, kd, T_ATT, T_POS, steady_gain(T_ATT, q, *r), ki)
    x, est, integral = np.array([0.5, -0.1]), np.array([0.45, -0.08]), 0.3
    filt, d = Filter(2, q, r, est), np.random.default_rng(2).normal(scale=0.1, size=12)
    s = np.concatenate([x, est, [integral] if ki else []])
    for k in range(12):  # position updates
        integral -= T_POS * est[0]  # the error is -z at regulation (docs/model.md, "Integral action")
        u = -(kp * est[0] + kd * est[1]) + ki * integral + d[k]  # the command, for the plant and the filter
        for _ in range(5):  # attitude updates: the filter folds each, the command is held
            x = np.array([x[0] + T_ATT * x[1] + gain * u * T_ATT ** 2 / 2, x[1] + gain * u * T_ATT])
            est = filt.fold(x, u)
        s = loop.closed() @ s + loop.B[:, 0] * d[k]
        np.testing.assert_allclose(s, np.concatenate([x, est, [integral] if ki else []]), atol=1e-11)


@pytest.mark.parametrize("ki,exact_angles", [(0.0, False), (0.02, False), (0.02, True)])
def test_the_lateral_loop_with_the_filter_is_the_flight_of_both_compiled_filters(ki, exact_angles):
    # a geometric law's axis at 1.1 times the nominal mass: the commanded tilt carries 1 / 1.1, the
    # filter's input u1 / m_nom = 1.1 g times its tilt, the canted engines add cant alpha
    att_gain, cant, tilt, kp, kd, kp_xy, kd_xy = 1 / 1.1, 0.14, 1 / (1.1 * G), 4.0, 3.6, 0.16, 0.72
    q_pos, q_ang, r_pos = 0.1, 0.1, (0.04, 1e-3)
    r_ang = (0.0, 0.0) if exact_angles else (4e-4, 1e-5)
    loop = lateral(LateralPlant(att_gain, G, cant, tilt, 1.1 * G), kp, kd, kp_xy, kd_xy, T_ATT, T_POS,
                   steady_gain(T_ATT, q_pos, *r_pos), steady_gain(T_ATT, q_ang, *r_ang), ki)
    Ac = np.array([[0, 1, 0, 0], [0, 0, G, 0], [0, 0, 0, 1], [0, 0, 0, 0.0]])
    Ad, Bd, *_ = signal.cont2discrete((Ac, np.array([[0], [cant], [0], [att_gain]]), np.eye(4), np.zeros((4, 1))),
                                      T_ATT, method="zoh")
    x = np.array([1.0, 0.2, 0.03, -0.01])
    est_pos, est_ang, integral = np.array([0.9, 0.25]), x[2:4].copy() if exact_angles else np.array([0.02, 0.0]), 0.5
    position, angle = Filter(0, q_pos, r_pos, est_pos), Filter(4, q_ang, r_ang, est_ang)
    d = np.random.default_rng(3).normal(scale=0.01, size=10)

    def state() -> np.ndarray:
        return np.concatenate([x, est_pos, [] if exact_angles else est_ang, [integral] if ki else []])

    s = state()
    for k in range(10):
        integral -= T_POS * est_pos[0]
        theta_d = -(kp_xy * est_pos[0] + kd_xy * est_pos[1]) * tilt + ki * tilt * integral + d[k]  # the inner loop's
        for _ in range(5):
            alpha = kp * (theta_d - est_ang[0]) - kd * est_ang[1]
            accel_input = 1.1 * G * est_ang[0]  # u1 / m_nom along the estimated b3, about hover
            x = Ad @ x + Bd[:, 0] * alpha
            est_pos, est_ang = position.fold(x[0:2], accel_input), angle.fold(x[2:4], alpha)
        s = loop.closed() @ s + loop.B[:, 0] * d[k]
        np.testing.assert_allclose(s, state(), atol=1e-11)


def test_a_filter_that_trusts_its_sensors_gives_the_raw_loop_transfer():
    """The general formulas (not the exact-sensor shortcut) with K = I: the raw loops' L(z)."""
    almost = np.eye(2)
    almost[0, 1] = 1e-300  # not the identity, so the general formulas run; numerically it is
    raw = run_loops({**NOMINAL, "ki_z": 0.2, "ki_xy": 0.02})
    built = {"roll": attitude(1.0, 4.0, 3.6, T_ATT, almost),
             "z": vertical(1 / 1.1, 0.64, 1.44, T_ATT, T_POS, almost, 0.2),
             "y": lateral(lateral_plant(NOMINAL, "y"), 4.0, 3.6, 0.16, 0.72, T_ATT, T_POS, almost, almost, 0.02)}
    for name, loop in built.items():
        for w in (0.05, 0.4, 1.0, 3.0):
            z = np.exp(1j * w * loop.T)

            def L(l):
                return (l.K @ np.linalg.solve(z * np.eye(len(l.A)) - l.A, l.B))[0, 0]
            assert L(loop) == pytest.approx(L(raw[name]), rel=1e-9), (name, w)


@pytest.mark.parametrize("snr,ki", [(40.0, 0.2), (20.0, 0.0)])
def test_filtered_margins_agree_with_python_controls_own_frequency_response(snr, ki):
    loops = run_loops({**NOMINAL, "estimator": "kalman", "sensor_snr_db": snr, "ki_z": ki, "ki_xy": ki / 10})
    for name, loop in loops.items():
        ours = loop_margins(loop)
        w = np.geomspace(1e-3, np.pi / loop.T, 6000, endpoint=False)  # the library evaluates the system
        gm, pm, _, _, wgc, _ = control.stability_margins(control.frd(control.ss(loop.A, loop.B, loop.K, 0, dt=loop.T), w))
        assert ours["pm_deg"] == pytest.approx(pm, abs=0.01) and ours["wgc_rad_s"] == pytest.approx(wgc, rel=1e-3), name
    near_exact = run_loops({**NOMINAL, "estimator": "kalman", "sensor_snr_db": 120.0, "ki_z": ki, "ki_xy": ki / 10})
    for name, loop in run_loops({**NOMINAL, "ki_z": ki, "ki_xy": ki / 10}).items():
        assert loop_margins(near_exact[name])["pm_deg"] == pytest.approx(loop_margins(loop)["pm_deg"], abs=0.05), name


def test_the_filter_moves_the_vertical_loop_only_where_its_model_of_the_plant_is_off():
    """Broken at the command that the plant and the filter both get: at nominal mass the filter
    predicts with what the plant does, the estimation error is not driven by the command
    (separation), and the loop is the raw loop at any SNR; at 1.1 times the mass its prediction
    is off and the loop tolerates less gain at 20 dB."""
    nominal = parameter_values(RunParams())
    raw = loop_margins(run_loops(nominal)["z"])
    filtered = loop_margins(run_loops({**nominal, "estimator": "kalman", "sensor_snr_db": 20.0})["z"])
    assert filtered["gm_db"] == pytest.approx(raw["gm_db"], abs=1e-6)
    assert filtered["pm_deg"] == pytest.approx(raw["pm_deg"], abs=1e-6)
    heavy = loop_margins(run_loops(NOMINAL)["z"])  # true mass 1.1
    at = {snr: loop_margins(run_loops({**NOMINAL, "estimator": "kalman", "sensor_snr_db": snr})["z"])
          for snr in (100.0, 20.0)}
    assert at[100.0]["gm_db"] == pytest.approx(heavy["gm_db"], abs=1e-3)  # near-exact sensors: the raw loop
    assert at[100.0]["pm_deg"] == pytest.approx(heavy["pm_deg"], abs=0.05)
    assert at[20.0]["gm_db"] < heavy["gm_db"] - 0.5 and at[20.0]["stable"]
