"""Attitude conventions (docs/model.md, "Frames and attitude"): ZXY Euler angles, rotation matrices, quaternions.

R maps body to inertial, R = Rz(psi) Rx(phi) Ry(theta); quaternions are
scalar first. Every function is compiled with numba so that the simulator
kernel and the tests call the very same code.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def euler_to_rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rotation matrix of ZXY Euler angles (roll phi, pitch theta, yaw psi)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    R = np.empty((3, 3))
    R[0, 0] = cp * ct - sf * sp * st
    R[0, 1] = -cf * sp
    R[0, 2] = cp * st + ct * sf * sp
    R[1, 0] = ct * sp + cp * sf * st
    R[1, 1] = cf * cp
    R[1, 2] = sp * st - cp * ct * sf
    R[2, 0] = -cf * st
    R[2, 1] = sf
    R[2, 2] = cf * ct
    return R


@njit(cache=True)
def rotation_to_euler(R: np.ndarray) -> tuple[float, float, float]:
    """ZXY Euler angles (phi, theta, psi) of a rotation matrix."""
    phi = math.asin(min(1.0, max(-1.0, R[2, 1])))
    theta = math.atan2(-R[2, 0], R[2, 2])
    psi = math.atan2(-R[0, 1], R[1, 1])
    return phi, theta, psi


@njit(cache=True)
def quaternion_to_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    R = np.empty((3, 3))
    R[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[0, 1] = 2.0 * (x * y - w * z)
    R[0, 2] = 2.0 * (x * z + w * y)
    R[1, 0] = 2.0 * (x * y + w * z)
    R[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[1, 2] = 2.0 * (y * z - w * x)
    R[2, 0] = 2.0 * (x * z - w * y)
    R[2, 1] = 2.0 * (y * z + w * x)
    R[2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return R


@njit(cache=True)
def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def vee(S: np.ndarray) -> np.ndarray:
    """The vector of a skew-symmetric matrix: (S32, S13, S21)."""
    out = np.empty(3)
    out[0] = S[2, 1]
    out[1] = S[0, 2]
    out[2] = S[1, 0]
    return out


@njit(cache=True)
def attitude_error(Rd: np.ndarray, R: np.ndarray) -> np.ndarray:
    """e_R = 1/2 vee(Rd^T R - R^T Rd) = 1/2 vee(M - M^T), M = Rd^T R, written out (no BLAS call)."""
    M = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            M[i, j] = Rd[0, i] * R[0, j] + Rd[1, i] * R[1, j] + Rd[2, i] * R[2, j]
    return 0.5 * vee(M - M.T)
