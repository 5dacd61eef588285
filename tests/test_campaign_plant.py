"""The plant's campaign dispersions (docs/model.md, "Campaign dispersions"), each against its closed form:
centre-of-mass offset, thrust scale, misalignment, engine-out (nominal and aware allocation),
actuator lag and delay, fuel depletion; and defaults that change nothing.

Settling checks fly the hover at 1000 Hz (the step-size error of the metrics is < 1e-5, bench_sim.py)
long enough that the slowest loop (the lateral PD, omega 0.4 rad/s, zeta 0.9) has settled to well
under 0.1% of its offset, and compare with a 2% tolerance: the closed forms are linearised about
hover (small angles, the trim thrust), which the flown vehicle meets to a few tenths of a percent.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.sim import RunParams, simulate
from pipeline.sim.flight import prepare, simulate_batch, timing
from pipeline.vocabulary import TOUCHDOWN_METRICS

CONTROLLERS = ("linear", "geometric", "weighted_geometric")
HOVER = dict(trajectory="hover", dynamics_hz=1000)
G, ISP, G0, M0 = 3.711, 220.0, 9.80665, 2000.0
THRUSTS = [f"thrust_{i}" for i in range(8)]


def msl_geometry(cant_deg: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    """The msl engine positions and directions, from the formulas of docs/model.md, "Engines"."""
    i = np.arange(8)
    alpha = np.radians(45.0 + 90.0 * (i // 2))
    a = alpha + np.where(i % 2 == 0, 1.0, -1.0) * np.radians(10.0)
    c = math.radians(cant_deg)
    p = np.column_stack([1.6 * np.cos(a), 1.6 * np.sin(a), np.full(8, 0.4)])
    d = np.column_stack([-math.sin(c) * np.cos(alpha), -math.sin(c) * np.sin(alpha), np.full(8, math.cos(c))])
    return p, d


def allocation(p: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The 4 x 8 allocation matrix of engines at p along d: column i = [d_i . b3 ; p_i x d_i]."""
    return np.vstack([d[:, 2], np.cross(p, d).T])


def lateral_force_per_moment() -> float:
    """k: the body force along b1 per unit pitch moment that the msl engines' thrusts B+ [0, 0, M2, 0]
    make, from the geometry alone (numpy's pinv)."""
    p, d = msl_geometry()
    return float((d.T @ np.linalg.pinv(allocation(p, d)) @ [0.0, 0.0, 1.0, 0.0])[0])


def aware_engine_out_offset() -> np.ndarray:
    """Where an aware hover without engine 0 settles: the seven engines' body force at u1 = m g
    (pinv of the allocation with column 0 zeroed), held off by the lateral PD: e = F / (m Kp_xy)."""
    p, d = msl_geometry()
    B = allocation(p, d)
    B[:, 0] = 0.0
    force = d.T @ np.linalg.pinv(B) @ [M0 * G, 0.0, 0.0, 0.0]
    return force[:2] / (M0 * 0.16)


def test_the_geometry_gives_the_lateral_force_and_the_engine_out_offset_the_docs_quote():
    """docs/model.md quotes k = 0.206 per metre and the aware engine-out offset (0.273, -0.197) m,
    0.336 m, derived here from the engine formulas alone."""
    assert lateral_force_per_moment() == pytest.approx(0.2061, abs=5e-5)
    np.testing.assert_allclose(aware_engine_out_offset(), [0.2727, -0.1969], atol=5e-5)


def rx(a: float) -> np.ndarray:
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def ry(a: float) -> np.ndarray:
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def final_offset(r) -> np.ndarray:
    row = r.trace.iloc[-1]
    return np.array([row.x - row.x_d, row.y - row.y_d, row.z - row.z_d])


# simulate(RunParams(controller=c, duration_s=20, sensor_snr_db=60, thruster_snr_db=60)), recorded
# from the code before any of the campaign's effects (commit 45331af): every effect at its default
# must leave them bit for bit
BEFORE = {
    "linear": {'mse_x': 0.11403856845633392, 'mse_y': 1.0673024390247452, 'mse_z': 0.011261428570573813,
               'max_tilt_deg': 21.238093794154942, 'sat_frac': 0.0, 'fuel_kg': 74.34383987224359,
               'max_err_m': 2.87328759059344, 'final_err_m': 0.5534416102517806, 'osc_tilt_deg': math.nan,
               't_end_s': 20.0},
    "geometric": {'mse_x': 0.1420060110492186, 'mse_y': 1.1592418870544172, 'mse_z': 0.0022629803797334907,
                  'max_tilt_deg': 20.411017955639014, 'sat_frac': 0.0, 'fuel_kg': 74.32236325753439,
                  'max_err_m': 2.9365002609919064, 'final_err_m': 0.5682614630247106, 'osc_tilt_deg': math.nan,
                  't_end_s': 20.0},
    "weighted_geometric": {'mse_x': 0.14182322264640362, 'mse_y': 1.1536021367868823,
                           'mse_z': 0.0015824117712028396, 'max_tilt_deg': 20.631724892664597, 'sat_frac': 0.0,
                           'fuel_kg': 74.32881482090082, 'max_err_m': 2.9344219937899982,
                           'final_err_m': 0.5681891358975869, 'osc_tilt_deg': math.nan, 't_end_s': 20.0},
}


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_defaults_give_the_metrics_of_the_code_before_bit_for_bit(controller):
    r = simulate(RunParams(controller=controller, duration_s=20, sensor_snr_db=60, thruster_snr_db=60))
    np.testing.assert_equal({k: r.metrics[k] for k in BEFORE[controller]}, BEFORE[controller])
    assert set(r.metrics) - set(BEFORE[controller]) == set(TOUCHDOWN_METRICS)  # added since, empty on a circle
    assert all(math.isnan(r.metrics[m]) for m in TOUCHDOWN_METRICS)


def test_a_run_in_a_batch_that_flies_the_per_step_engines_keeps_its_numbers_alone():
    """A lag or fuel burn in a batch switches the whole batch to the per-step engine loop; a lane
    without them gets the numbers it gets alone (in the default loop), and so does each other lane."""
    base = dict(duration_s=3.0, dynamics_hz=1000, sensor_snr_db=60.0, thruster_snr_db=60.0)
    runs = [RunParams(**base), RunParams(actuator_tau_s=0.03, **base), RunParams(fuel_depletion=True, **base),
            RunParams(engine_out=2, engine_out_s=1.23, allocation="aware", actuator_delay_s=0.02, **base),
            RunParams(controller="linear", noise_model="process", **base)]
    together = simulate_batch(runs)
    for p, r in zip(runs, together):
        np.testing.assert_equal(r.metrics, simulate(p).metrics)


def test_fuel_depletion_burns_the_rocket_equations_mass_in_a_100_s_hover():
    """m0 (1 - exp(-g t / (Isp g0))) = 316.1 kg with axial engines (constant mass: 344.0 kg). The
    msl engines are canted by c = 20 deg, so they burn sum T = m g / cos c: m0 (1 - exp(-g t /
    (Isp g0 cos c))) = 334.5 kg."""
    axial = simulate(RunParams(duration_s=100, fuel_depletion=True, engine_cant_deg=0.0, **HOVER))
    constant = simulate(RunParams(duration_s=100, engine_cant_deg=0.0, **HOVER))
    expected = M0 * (1 - math.exp(-G * 100 / (ISP * G0)))
    assert expected == pytest.approx(316.1, abs=0.05)
    assert axial.metrics["fuel_kg"] == pytest.approx(expected, rel=0.01)
    assert constant.metrics["fuel_kg"] == pytest.approx(M0 * G * 100 / (ISP * G0), rel=0.01)  # 344.0 kg
    msl = simulate(RunParams(duration_s=100, fuel_depletion=True, **HOVER))
    cos_c = math.cos(math.radians(20.0))
    assert msl.metrics["fuel_kg"] == pytest.approx(M0 * (1 - math.exp(-G * 100 / (ISP * G0 * cos_c))), rel=0.01)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_a_5_cm_centre_of_mass_offset_settles_1196_m_off(controller):
    """|theta_d| = dx (m g / (J_yy Kp_att) - k), k = 0.206 /m, lateral error g |theta_d| / Kp_xy."""
    theta = 0.05 * (M0 * G / (1500.0 * 4.0) - lateral_force_per_moment())
    expected = G * theta / 0.16
    assert expected == pytest.approx(1.196, abs=5e-4)
    r = simulate(RunParams(controller=controller, duration_s=60, cg_offset_m=(0.05, 0.0, 0.0), **HOVER),
                 trace_hz=1)
    off = final_offset(r)
    assert r.status == "ok"
    assert abs(off[0]) == pytest.approx(expected, rel=0.02)
    assert abs(off[1]) < 1e-6


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_an_engine_out_settles_0336_m_off_aware_and_more_than_10_m_nominal(controller):
    """Aware: the seven engines' lateral body force (87.3, -63.0) N at u1 = m g tilts the vehicle to
    (0.273, -0.197) m, 0.336 m from its point; the nominal allocation keeps commanding the dead
    engine and settles more than 10 m off."""
    aware = simulate(RunParams(controller=controller, duration_s=60, engine_out=0, allocation="aware", **HOVER),
                     trace_hz=1)
    off = final_offset(aware)
    assert aware.status == "ok"
    expected = aware_engine_out_offset()
    assert math.hypot(off[0], off[1]) == pytest.approx(math.hypot(*expected), rel=0.02)
    np.testing.assert_allclose(off[:2], expected, rtol=0.02)
    nominal = simulate(RunParams(controller=controller, duration_s=60, engine_out=0, **HOVER), trace_hz=1)
    assert math.hypot(*final_offset(nominal)[:2]) > 10.0


def test_an_engine_fails_at_its_step_and_the_aware_allocation_follows_from_the_next_update():
    r = simulate(RunParams(duration_s=0.3, engine_out=5, engine_out_s=0.0237, allocation="aware", **HOVER),
                 trace_hz=1000)
    thrust = r.trace["thrust_5"].to_numpy()
    assert np.all(thrust[:24] > 900.0) and np.all(thrust[24:] == 0.0)  # from step round(23.7) = 24 on
    others = r.trace[THRUSTS].to_numpy()
    assert np.all(others[24:100] == others[24])  # nominal commands held until the update at step 100
    assert not np.allclose(others[100], others[24])  # the seven-column allocation from there


def test_thrust_scale_0_on_an_engine_equals_that_engine_out_from_the_start():
    base = dict(duration_s=10, dynamics_hz=1000, thruster_snr_db=60.0, sensor_snr_db=60.0, seed=4)
    scaled = simulate(RunParams(thrust_scale=(1, 1, 1, 0, 1, 1, 1, 1), **base))
    out = simulate(RunParams(engine_out=3, engine_out_s=0.0, **base))
    np.testing.assert_equal(scaled.metrics, out.metrics)
    assert scaled.metrics["final_err_m"] > 1.0  # the lost engine moves the vehicle


def test_the_flown_force_and_torque_are_those_of_the_scaled_misaligned_offset_engines():
    """After one step from rest the displacement is a dt^2 / 2 and the small angles alpha dt^2 / 2, with
    a = sum s_i T_i d_i' / m - g a3 and J alpha = sum s_i T_i (p_i - cg) x d_i', d_i' = Ry(eps_i2)
    Rx(eps_i1) d_i (docs/model.md, "Misalignment", written here), T_i the realised thrusts."""
    rng = np.random.default_rng(1)
    eps = rng.uniform(-3.0, 3.0, (8, 2))
    scale = rng.uniform(0.9, 1.1, 8)
    cg = np.array([0.03, -0.02, 0.05])
    p = RunParams(duration_s=0.002, misalignment_deg=tuple(map(tuple, eps)), thrust_scale=tuple(scale),
                  cg_offset_m=tuple(cg), **HOVER)
    pos, d = msl_geometry()
    turned = np.array([ry(math.radians(b)) @ rx(math.radians(a)) @ d[i] for i, (a, b) in enumerate(eps)])
    lane = prepare(p, timing(p, 0.0))
    np.testing.assert_allclose(lane["directions"], turned, atol=1e-15)
    np.testing.assert_allclose(lane["arms"], np.cross(pos - cg, turned), atol=1e-15)
    r = simulate(p, trace_hz=1000)
    delivered = r.trace[THRUSTS].to_numpy()[0]
    nominal_pinv = np.linalg.pinv(np.vstack([d[:, 2], np.cross(pos, d).T]))
    np.testing.assert_allclose(delivered, scale * (nominal_pinv @ [M0 * G, 0, 0, 0]), rtol=1e-12)
    dt = 1e-3
    accel = delivered @ turned / M0 - [0.0, 0.0, G]
    alpha = (delivered @ np.cross(pos - cg, turned)) / np.array([1500.0, 1500.0, 2250.0])
    moved = r.trace[["x", "y", "z"]].to_numpy()[1] - r.trace[["x", "y", "z"]].to_numpy()[0]
    np.testing.assert_allclose(moved, 0.5 * accel * dt ** 2, rtol=1e-5, atol=1e-13)
    np.testing.assert_allclose(r.trace[["phi", "theta", "psi"]].to_numpy()[1], 0.5 * alpha * dt ** 2,
                               rtol=1e-5, atol=1e-13)


def test_a_first_order_lag_follows_its_exponential_step_response():
    """The command changes at the update of step 100; the lag's thrust from there is
    c1 + (c0 - c1) exp(-(k - 100) dt / tau) (the lag starts at the first command c0)."""
    base = dict(duration_s=0.2, dynamics_hz=1000)  # the circle: the second command differs from the first
    plain = simulate(RunParams(**base), trace_hz=1000).trace[THRUSTS].to_numpy()
    tau = 0.03
    lagged = simulate(RunParams(actuator_tau_s=tau, **base), trace_hz=1000).trace[THRUSTS].to_numpy()
    c0, c1 = plain[0], plain[100]
    assert np.max(np.abs(c1 - c0)) > 10.0
    np.testing.assert_allclose(lagged[:101], np.tile(c0, (101, 1)), rtol=1e-12)
    k = np.arange(100, 200)[:, None]
    np.testing.assert_allclose(lagged[100:], c1 + (c0 - c1) * np.exp(-(k - 100) * 1e-3 / tau), rtol=1e-10)


@pytest.mark.parametrize("delay_s, d", [(0.037, 37), (0.15, 150)])
def test_a_delay_of_d_steps_shifts_the_engines_response_by_d_steps(delay_s, d):
    """The engines hold the first command until the second arrives, d steps after its update (step
    100); the thrusts change only at steps 100 n + d."""
    base = dict(duration_s=0.5, dynamics_hz=1000)
    plain = simulate(RunParams(**base), trace_hz=1000).trace[THRUSTS].to_numpy()
    delayed = simulate(RunParams(actuator_delay_s=delay_s, **base), trace_hz=1000).trace[THRUSTS].to_numpy()
    np.testing.assert_array_equal(delayed[:100 + d], np.tile(plain[0], (100 + d, 1)))
    np.testing.assert_array_equal(delayed[100 + d], plain[100])
    changes = np.flatnonzero(np.any(np.diff(delayed, axis=0) != 0.0, axis=1)) + 1
    assert len(changes) >= 2 and set(changes) <= {100 * n + d for n in range(1, 6)}
