"""ZXY Euler angles, rotation matrices and quaternions agree with each other."""

import numpy as np
import pytest

import reference_model as ref
from pipeline.sim.rotations import euler_to_rotation, quaternion_to_rotation, rotation_to_euler, wrap_angle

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
    q = ref.quaternion(np.array([phi, theta, psi]))  # scipy's quaternion of the same rotation
    np.testing.assert_allclose(quaternion_to_rotation(q), R, atol=1e-14)


def test_wrap_angle():
    assert wrap_angle(3 * np.pi / 2) == pytest.approx(-np.pi / 2)
    assert wrap_angle(-3 * np.pi / 2) == pytest.approx(np.pi / 2)
    assert wrap_angle(0.25) == pytest.approx(0.25)
