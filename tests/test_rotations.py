"""ZXY Euler angles, rotation matrices and quaternions agree with each other and with Eq. 5."""

import numpy as np
import pytest

from pipeline.sim.rotations import (euler_rates_to_body_rates, euler_to_rotation, quaternion_to_rotation,
                                    rotation_to_euler, rotation_to_quaternion, vee, wrap_angle)

ANGLES = [(0.0, 0.0, 0.0), (0.3, -0.2, 1.0), (-1.2, 0.7, -2.9), (0.05, 1.4, 3.0), (1.5, -1.3, 0.2)]


def axis_rotation(axis: int, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


@pytest.mark.parametrize("phi,theta,psi", ANGLES)
def test_rotation_is_rz_rx_ry(phi, theta, psi):
    expected = axis_rotation(2, psi) @ axis_rotation(0, phi) @ axis_rotation(1, theta)
    np.testing.assert_allclose(euler_to_rotation(phi, theta, psi), expected, atol=1e-15)


@pytest.mark.parametrize("phi,theta,psi", ANGLES)
def test_euler_rotation_quaternion_round_trips(phi, theta, psi):
    R = euler_to_rotation(phi, theta, psi)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(rotation_to_euler(R), (phi, theta, psi), atol=1e-12)
    q = rotation_to_quaternion(R)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(quaternion_to_rotation(q), R, atol=1e-14)


@pytest.mark.parametrize("phi,theta,psi", ANGLES[:4])
def test_eq5_body_rates_match_the_rotation_derivative(phi, theta, psi):
    """R^T dR/dt = [w]x for w given by Eq. 5 (central difference along a straight Euler path)."""
    rates = np.array([0.4, -0.3, 0.7])
    h = 1e-6
    eta = np.array([phi, theta, psi])
    dR = (euler_to_rotation(*(eta + h * rates)) - euler_to_rotation(*(eta - h * rates))) / (2 * h)
    omega = vee(euler_to_rotation(phi, theta, psi).T @ dR)
    np.testing.assert_allclose(euler_rates_to_body_rates(phi, theta, rates), omega, atol=1e-8)


def test_wrap_angle():
    assert wrap_angle(3 * np.pi / 2) == pytest.approx(-np.pi / 2)
    assert wrap_angle(-3 * np.pi / 2) == pytest.approx(np.pi / 2)
    assert wrap_angle(0.25) == pytest.approx(0.25)
