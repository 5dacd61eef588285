"""Sensor biases and latency, initial errors, wind, gusts and drag (docs/model.md, "Campaign dispersions")
against closed forms and independent computations; at their defaults they change nothing."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.sim import RunParams, simulate
from pipeline.sim.flight import simulate_batch
from pipeline.sim.gusts import gust_step
from pipeline.sim.initial import euler_quaternion
from reference_model import rotation

CONTROLLERS = ["linear", "geometric", "weighted_geometric"]
G, M, KP_XY, KD_XY, KP_Z, KP_ATT, KD_ATT = 3.711, 2000.0, 0.16, 0.72, 0.64, 4.0, 3.6
# a hover's lateral loop (kp 0.16, kd 0.72) has its slowest pole at -zeta w_n = -0.36 1/s: 40 s leave
# exp(-14.4) = 6e-7 of the transient; the small-angle terms the closed forms drop are below 1e-5 of
# the offsets here (tilts of a few mrad), so they must hold to 1e-4 relative
SETTLE_S, REL = 40.0, 1e-4
NO_CONTROL = dict(controller="linear", trajectory="hover", kp_xy=0.0, kd_xy=0.0, kp_z=0.0, kd_z=0.0,
                  kp_att=0.0, kd_att=0.0, kp_yaw=0.0, kd_yaw=0.0)  # u1 = m g, no moments: a free flight


def settled(controller: str, **changes) -> np.ndarray:
    """Where a hover at (0, 0, 20) ends after SETTLE_S, relative to its point."""
    p = RunParams(controller=controller, trajectory="hover", duration_s=SETTLE_S, dynamics_hz=1000, **changes)
    last = simulate(p, trace_hz=10).trace.iloc[-1]
    return np.array([last.x, last.y, last.z - 20.0])


def test_a_still_lane_flies_its_own_numbers_beside_windy_gusty_late_and_biased_ones():
    """A batch with any lane in moving air flies the drag variant of the step and keeps a ring of
    snapshots; a lane in still air, unbiased and without latency, still gets its numbers alone."""
    base = RunParams(duration_s=5.0, dynamics_hz=1000, sensor_snr_db=50.0, thruster_snr_db=50.0, seed=2)
    others = [base.replace(wind_m_s=(5.0, 0.0, 0.0)), base.replace(gust_sigma_m_s=2.0),
              base.replace(sensor_latency_s=0.03), base.replace(angle_bias_rad=(0.0, 0.002, 0.0)),
              base.replace(noise_model="process")]
    flown = simulate_batch([base] + others)
    for p, r in zip([base] + others, flown):
        np.testing.assert_equal(r.metrics, simulate(p).metrics)
    assert all(r.metrics["mse_x"] != flown[0].metrics["mse_x"] for r in flown[1:])  # each effect acts


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_a_position_bias_leaves_the_hover_that_far_off(controller):
    """docs/model.md, "Sensor biases": a hover with position bias (0.5, 0, 0) m settles 0.5 m from its point (the loop
    holds the measured position, so the true one at -0.5 m in x)."""
    np.testing.assert_allclose(settled(controller, position_bias_m=(0.5, 0.0, 0.0)), [-0.5, 0.0, 0.0],
                               rtol=0, atol=0.5 * REL)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_velocity_angle_and_rate_biases_settle_where_the_loops_balance_them(controller):
    """At rest the position loop's command kp (x_d - x) - kd b_v is zero: x = -kd b_v / kp; the
    attitude loop holds the measured pitch, the true one b lower, and the hover needs it level:
    theta_d = b, x = -g b / kp; a rate bias b_p balances kp_att (phi_d - phi) = kd_att b_p, and
    phi = 0 needs phi_d = -a_y / g = kd_att b_p / kp_att: y = g kd_att b_p / (kp_att kp)."""
    b = 0.002
    cases = [(dict(velocity_bias_m_s=(0.0, 0.05, 0.0)), [0.0, -KD_XY * 0.05 / KP_XY, 0.0]),
             (dict(angle_bias_rad=(0.0, b, 0.0)), [-G * b / KP_XY, 0.0, 0.0]),
             (dict(rate_bias_rad_s=(b, 0.0, 0.0)), [0.0, G * KD_ATT * b / (KP_ATT * KP_XY), 0.0])]
    for changes, expected in cases:
        offset = settled(controller, **changes)
        scale = np.abs(expected).max()
        np.testing.assert_allclose(offset[:2], expected[:2], rtol=0, atol=scale * REL, err_msg=str(changes))
        assert abs(offset[2]) < 1e-4  # the tilt's vertical sag (1 - cos) of a few mrad at most


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_a_20_m_s_wind_puts_the_hover_0_125_m_downwind(controller):
    """docs/model.md, "Wind, gusts and drag": F = 1/2 rho C_d A |w|^2 = 0.5 * 0.020 * 10 * 400 = 40 N
    at rest, held by the tilt the position loop asks for: F / (m kp_xy) = 0.125 m downwind (the linear law's check; the
    geometric laws tilt their thrust to the same lateral force). The linear law keeps u1 = m g, so
    the tilt theta = F / (m g) sags it g (1 - cos theta) / kp_z = 84 um; the geometric laws do not."""
    force = 0.5 * 0.020 * 10.0 * 20.0 ** 2
    sag = G * (1.0 - math.cos(force / (M * G))) / KP_Z if controller == "linear" else 0.0
    np.testing.assert_allclose(settled(controller, wind_m_s=(0.0, 20.0, 0.0)),
                               [0.0, force / (M * KP_XY), -sag], rtol=0, atol=0.125 * REL)


def test_drag_needs_moving_air_and_a_density_set_in_still_air_is_refused():
    """Still air is the paper's vehicle, without drag: a density or drag area set there would have
    no effect, so it is refused naming the key; with a wind it acts."""
    from pipeline.sim.params import ParamError

    p = RunParams(duration_s=5.0, dynamics_hz=1000, sensor_snr_db=50.0)
    for key in ("air_density_kg_m3", "drag_area_m2"):
        with pytest.raises(ParamError, match=f"{key}: acts only through drag"):
            p.replace(**{key: 1.2})
    windy = p.replace(wind_m_s=(0.0, 5.0, 0.0))
    assert simulate(windy.replace(air_density_kg_m3=0.04)).metrics != simulate(windy).metrics


def test_the_gust_has_its_stationary_variance_and_correlation_time():
    """w+ = a w + sigma sqrt(1 - a^2) n with a = exp(-h / tau): a stationary first-order Gauss-Markov
    process has variance sigma^2 and autocorrelation exp(-lag / tau), 1/e at lag tau. 400 000
    samples (h = 0.1 s, tau = 2 s) estimate the variance with a standard error of 1% (the test
    allows 4), the lag-1 correlation with 0.0005 (allowed 0.002) and the lag-tau one with ~0.007
    (allowed 0.01); the draw is seeded, so the test is deterministic."""
    sigma, tau, h, n = 2.0, 2.0, 0.1, 400_000
    a = math.exp(-h / tau)
    z = np.random.default_rng(7).standard_normal(n)
    w = np.empty(n)
    w[0] = sigma * z[0]
    for i in range(1, n):
        w[i] = gust_step(w[i - 1], a, sigma, z[i])
    assert w.var() == pytest.approx(sigma ** 2, rel=0.04)

    def correlation(lag: int) -> float:
        return float(np.corrcoef(w[:-lag], w[lag:])[0, 1])

    assert correlation(1) == pytest.approx(math.exp(-h / tau), abs=0.002)
    assert correlation(round(tau / h)) == pytest.approx(math.exp(-1.0), abs=0.01)


def test_the_flown_gust_is_the_runs_stream_and_pushes_by_its_drag():
    """A flight with no control (level, u1 = m g) in a wind plus gust moves only by the drag:
    v' = (rho C_d A / 2m) |w - v| (w - v) with w held over each attitude period, w_0 = sigma n_0,
    w_u = a w_(u-1) + sigma sqrt(1 - a^2) n_u, the normals 3 per update after the sensor and thruster
    blocks of default_rng(seed). Integrated here independently, finely, over 1 s."""
    sigma, tau, wind, seed = 8.0, 0.5, np.array([3.0, 0.0, 0.0]), 4
    p = RunParams(duration_s=1.0, dynamics_hz=1000, wind_m_s=tuple(wind), gust_sigma_m_s=sigma,
                  gust_tau_s=tau, seed=seed, **NO_CONTROL)
    trace = simulate(p, trace_hz=10).trace  # rows at 0, 0.1, ..., 0.9 s
    rng = np.random.default_rng(seed)
    rng.standard_normal((10, 12)), rng.standard_normal((10, 8))  # the 10 updates' sensor, thruster normals
    a, k, h = math.exp(-0.1 / tau), 0.5 * 0.020 * 10.0 / M, 1e-5
    x, v, gust = np.array([0.0, 0.0, 20.0]), np.zeros(3), sigma * rng.standard_normal(3)
    for u in range(9):  # to the last row, 0.9 s
        if u:
            gust = a * gust + sigma * math.sqrt(1 - a * a) * rng.standard_normal(3)
        for _ in range(10_000):  # Heun's method at 10 us: error ~ h^2 |v''| t, far below 1e-9 m
            rel = wind + gust - v
            v1 = v + h * k * np.linalg.norm(rel) * rel
            rel1 = wind + gust - v1
            v_next = v + 0.5 * h * k * (np.linalg.norm(rel) * rel + np.linalg.norm(rel1) * rel1)
            x = x + 0.5 * h * (v + v_next)
            v = v_next
    flown = trace[["x", "y", "z"]].to_numpy()[-1]
    assert trace.t.iloc[-1] == pytest.approx(0.9) and np.abs(x - [0.0, 0.0, 20.0]).max() > 1e-3  # it moved
    np.testing.assert_allclose(flown, x, rtol=0, atol=1e-10)


@pytest.mark.parametrize("latency_s, d", [(0.0234, 23), (0.1, 100), (0.235, 235)])
def test_an_update_reads_the_state_latency_steps_earlier(latency_s, d):
    """With kd_xy = 0 the linear law's desired pitch and roll are kp (x_d - x_meas) / g and
    -kp (y_d - y_meas) / g: the trace (a row every step) must give them from the position flown
    d steps before each position update (the start state before t = 0). Latencies below, at and
    beyond an attitude period (100 steps) exercise the ring of snapshots."""
    p = RunParams(controller="linear", trajectory="hover", duration_s=3.0, dynamics_hz=1000, kd_xy=0.0,
                  sensor_latency_s=latency_s, position_error_m=(1.0, -0.5, 0.0),
                  velocity_error_m_s=(0.8, 0.4, 0.0))
    trace = simulate(p, trace_hz=1000).trace
    x, y = trace.x.to_numpy(), trace.y.to_numpy()
    for k in range(0, 3000, 500):  # the position updates (2 Hz)
        j = max(k - d, 0)
        assert trace.theta_d[k] == pytest.approx(-KP_XY * x[j] / G, rel=1e-12, abs=1e-15)
        assert trace.phi_d[k] == pytest.approx(KP_XY * y[j] / G, rel=1e-12, abs=1e-15)
        if k - d > 0:  # one step either side reads another state
            assert abs(trace.theta_d[k] + KP_XY * x[j + 1] / G) > 1e-6
            assert abs(trace.theta_d[k] + KP_XY * x[j - 1] / G) > 1e-6


def test_the_start_quaternion_is_the_zxy_rotation():
    """The start attitude against R = Rz(psi) Rx(phi) Ry(theta) built from elementary rotations."""
    for eta in ([0.3, -0.2, 1.1], [0.0, 0.0, 0.0], [-0.05, 0.4, -2.5]):
        w, x, y, z = euler_quaternion(*eta)
        np.testing.assert_allclose(Rotation.from_quat([x, y, z, w]).as_matrix(), rotation(np.array(eta)),
                                   atol=1e-14)
    assert euler_quaternion(0.0, 0.0, 0.0) == (1.0, 0.0, 0.0, 0.0)


def test_the_first_trace_row_is_the_trajectorys_start_plus_the_errors():
    p = RunParams(duration_s=1.0, position_error_m=(0.3, -0.4, 0.5), attitude_error_deg=(2.0, -1.0, 5.0))
    first = simulate(p, trace_hz=10).trace.iloc[0]
    np.testing.assert_allclose([first.x, first.y, first.z], [10.3, -0.4, 20.5], rtol=0, atol=1e-14)
    np.testing.assert_allclose([first.phi, first.theta, first.psi], np.radians([2.0, -1.0, 5.0]), rtol=0,
                               atol=1e-14)


def test_the_initial_velocity_carries_a_free_flight():
    """No control: level with u1 = m g, the vehicle coasts at its initial velocity."""
    v0 = np.array([0.3, -0.2, 0.1])
    p = RunParams(duration_s=1.0, dynamics_hz=1000, velocity_error_m_s=tuple(v0), **NO_CONTROL)
    trace = simulate(p, trace_hz=10).trace
    t = trace.t.to_numpy()
    np.testing.assert_allclose(trace[["x", "y", "z"]].to_numpy(), [0.0, 0.0, 20.0] + np.outer(t, v0),
                               rtol=0, atol=1e-9)


@pytest.mark.parametrize("axis, angle", [(0, "phi"), (1, "theta"), (2, "psi")])
def test_the_initial_body_rate_turns_a_free_flight(axis, angle):
    """No moments: a rate about one body axis is a torque-free steady rotation, and from level the
    ZXY angle of that axis grows as rate * t."""
    rate = [0.0, 0.0, 0.0]
    rate[axis] = 3.0
    p = RunParams(duration_s=1.0, dynamics_hz=1000, rate_error_deg_s=tuple(rate), **NO_CONTROL)
    trace = simulate(p, trace_hz=10).trace
    np.testing.assert_allclose(trace[angle], np.radians(3.0) * trace.t, rtol=0, atol=1e-12)
    others = [a for a in ("phi", "theta", "psi") if a != angle]
    assert np.abs(trace[others].to_numpy()).max() < 1e-12


def test_the_campaign_step_loop_vectorises():
    """The campaign variant of the lane loop (lag, fuel burn, drag) compiles to SIMD code too, like
    ``advance`` (the process noise variants did not before the campaign came either)."""
    from pipeline.sim import lanes as ln
    from pipeline.sim.kernel import advance_campaign as loop

    A, N = np.zeros(ln.ROWS * ln.W), np.zeros(ln.NOISE * ln.W)
    loop(A, N, 0, 0, 1, ln.W, 2e-4)
    assert re.search(r"<\d+ x double>", loop.inspect_llvm(loop.signatures[0]))
