"""The compiled control laws, measurement and allocation against tests/reference_model.py.

Inputs are drawn by hypothesis over random states with a desired yaw psi_d
that is not 0, so the sin/cos psi_d terms of the linear law, b1c of the
geometric laws and the yaw wrap are all exercised.
"""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import examples

import reference_model as ref
from pipeline.sim.codes import CONTROLLER_KINDS
from pipeline.sim.controllers import Gains, attitude_loop, position_loop
from pipeline.sim.dynamics import Body
from pipeline.sim.engines import msl_engines
from pipeline.sim.layouts import Limits
from pipeline.sim.rotations import euler_to_rotation
from pipeline.sim.sensors import measure
from pipeline.sim.thrusters import realised_thrusts

KINDS = list(CONTROLLER_KINDS)
MODEL = Body(2000.0, 1500.0, 1600.0, 2250.0, 3.711)
J = np.array([MODEL.jxx, MODEL.jyy, MODEL.jzz])

real = st.floats(-1.0, 1.0)


def vec(n: int, scale: float):
    return st.lists(real, min_size=n, max_size=n).map(lambda v: scale * np.array(v))


angles = st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), st.floats(-math.pi + 1e-6, math.pi - 1e-6))
yaw = st.floats(-math.pi + 1e-6, math.pi - 1e-6).filter(lambda a: abs(a) > 0.05)
gains = st.builds(Gains, *(st.floats(0.05, 5.0) for _ in range(8)), st.floats(0.0, 10.0),
                  st.floats(0.0, 0.5), st.floats(0.0, 0.5), st.floats(0.1, 2.0))


def measurement(pos, vel, eta, rates) -> np.ndarray:
    return np.concatenate([pos, vel, np.array(eta), rates])


def reference(pos, vel, acc, psi_d) -> np.ndarray:
    return np.concatenate([pos, vel, acc, [psi_d]])


@settings(max_examples=examples(300), deadline=None)
@given(st.sampled_from(KINDS), vec(3, 20.0), vec(3, 5.0), angles, vec(3, 1.0),
       vec(3, 20.0), vec(3, 5.0), vec(3, 1.0), yaw, gains, vec(3, 4.0))
def test_position_loop_is_model_md(kind, pos, vel, eta, rates, pos_d, vel_d, acc_d, psi_d, g, integral):
    meas = measurement(pos, vel, eta, rates)
    r = reference(pos_d + np.array([0, 0, 30.0]), vel_d, acc_d, psi_d)
    expected_integral = ref.integrated(integral, meas, r, g._asdict(), 0.5)
    state = integral.copy()
    u1, Rd, eta_d = position_loop(CONTROLLER_KINDS[kind], meas, r, MODEL, g, state, 0.5)
    np.testing.assert_allclose(state, expected_integral, rtol=1e-12, atol=1e-12)
    u1_ref, Rd_ref, eta_d_ref = ref.position_law(kind, meas, r, MODEL.mass, MODEL.gravity, g._asdict(),
                                                 expected_integral)
    assert math.isclose(u1, u1_ref, rel_tol=1e-10, abs_tol=1e-7)
    np.testing.assert_allclose(eta_d, eta_d_ref, rtol=0, atol=1e-10)
    np.testing.assert_allclose(Rd, Rd_ref, rtol=0, atol=1e-12)


@settings(max_examples=examples(300), deadline=None)
@given(st.sampled_from(KINDS), angles, vec(3, 1.0), angles, gains)
def test_attitude_loop_is_model_md(kind, eta, rates, eta_target, g):
    meas = measurement(np.zeros(3), np.zeros(3), eta, rates)
    eta_d = np.array(eta_target)
    Rd = ref.rotation(eta_d)
    M = attitude_loop(CONTROLLER_KINDS[kind], meas, Rd, eta_d, MODEL, g)
    np.testing.assert_allclose(M, ref.attitude_law(kind, meas, Rd, eta_d, J, g._asdict()), rtol=1e-10, atol=1e-8)


def test_the_linear_yaw_error_is_wrapped_across_the_seam():
    g = Gains(0.16, 0.72, 0.64, 1.44, 4.0, 3.6, 1.0, 2.0, 7.0, 0.0, 0.0, 1.0)
    meas = measurement(np.zeros(3), np.zeros(3), (0.0, 0.0, 3.0), np.zeros(3))
    eta_d = np.array([0.0, 0.0, -3.0])  # 6 rad apart one way, 2 pi - 6 = 0.283 rad the short way
    M = attitude_loop(CONTROLLER_KINDS["linear"], meas, euler_to_rotation(*eta_d), eta_d, MODEL, g)
    assert math.isclose(M[2], MODEL.jzz * (2 * math.pi - 6.0), rel_tol=1e-12)  # kp_yaw = 1, r = 0


def test_the_weighted_law_never_averages_yaw_across_the_seam():
    g = Gains(0.16, 0.72, 0.64, 1.44, 4.0, 3.6, 1.0, 2.0, 7.0, 0.0, 0.0, 1.0)
    # measured yaw just below +pi, the target (b1c at psi_d) just above -pi: 0.1 rad apart
    meas = measurement(np.array([0.0, 0.0, 20.0]), np.zeros(3), (0.2, 0.1, math.pi - 0.05), np.zeros(3))
    r = reference(np.array([1.0, 0.5, 20.0]), np.zeros(3), np.zeros(3), -math.pi + 0.05)
    u1, _, _ = position_loop(CONTROLLER_KINDS["weighted_geometric"], meas, r, MODEL, g, np.zeros(3), 0.5)
    assert math.isclose(u1, ref.position_law("weighted_geometric", meas, r, MODEL.mass, MODEL.gravity,
                                             g._asdict())[0], rel_tol=1e-12)
    # the literal average (w psi + psi_d) / (w + 1) would put b3w's yaw near 2.4 rad: another thrust
    eta_d = ref.euler(ref.position_law("geometric", meas, r, MODEL.mass, MODEL.gravity, g._asdict())[1])
    literal = (7.0 * meas[6:9] + eta_d) / 8.0
    F = MODEL.mass * (ref.commanded_acceleration(meas, r, g._asdict()) + MODEL.gravity * ref.A3)
    assert abs(F @ (ref.rotation(literal) @ ref.A3) - u1) > 1.0


def quaternion(eta) -> np.ndarray:
    return ref.quaternion(np.array(eta))


@settings(max_examples=examples(200), deadline=None)
@given(vec(3, 30.0), vec(3, 5.0), angles, vec(3, 1.0), st.sampled_from([math.inf, 80.0, 40.0, 10.0]),
       st.integers(0, 2**32 - 1))
def test_measure_is_model_md(pos, vel, eta, rates, snr, seed):
    y = np.concatenate([pos, vel, quaternion(eta), rates])
    z = np.random.default_rng(seed).standard_normal(12)
    rel = 0.0 if math.isinf(snr) else 10 ** (-snr / 20)
    out = np.empty(12)
    measure(y, np.full(4, rel), np.full(4, -1.0), z, out)
    np.testing.assert_allclose(out, ref.measurement(y, snr, z), rtol=1e-12, atol=1e-12)


def test_measure_takes_an_absolute_sigma_over_the_snr():
    y = np.concatenate([[1.0, 2.0, 20.0], [0.5, 0, 0], quaternion((0.1, 0.2, 0.3)), [0.01, 0, 0]])
    z = np.arange(12, dtype=float) / 10
    out = np.empty(12)
    measure(y, np.full(4, 1e-3), np.array([0.5, -1.0, 0.0, -1.0]), z, out)
    np.testing.assert_allclose(out[0:3], y[0:3] + 0.5 * z[0:3])  # absolute position sigma 0.5 m
    np.testing.assert_allclose(out[6:9], ref.measurement(y, math.inf, z)[6:9])  # absolute 0: exact angles
    np.testing.assert_allclose(out[3:6], ref.measurement(y, 60.0, z)[3:6])  # the SNR (1e-3 = 60 dB)


@settings(max_examples=examples(300), deadline=None)
@given(st.floats(0.0, 40000.0), vec(3, 4000.0), st.sampled_from([math.inf, 60.0, 20.0, 5.0]),
       st.floats(0.0, 500.0), st.integers(0, 2**32 - 1))
def test_realised_thrusts_are_model_md(u1, M, snr, t_min, seed):
    engines = msl_engines()
    B = ref.msl_allocation()
    np.testing.assert_allclose(engines.allocation_matrix(), B, atol=1e-12)
    z = np.random.default_rng(seed).standard_normal(8)
    limits = Limits(t_min, 3100.0, 0.0, 100.0, 2000.0)
    rel = 0.0 if math.isinf(snr) else 10 ** (-snr / 20)
    out = np.empty(8)
    saturated = realised_thrusts(u1, M, np.ascontiguousarray(engines.allocation_pinv()), limits, rel, -1.0, z, out)
    expected, expected_sat = ref.thrusts(u1, M, B, t_min, 3100.0, snr, z)
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-9)
    assert saturated == expected_sat
