"""Rigid-body dynamics of MODEL.md (Eq. 1-3) and one classical RK4 step.

State y (13): position x, velocity v (inertial), quaternion q (scalar first,
body to inertial), body rate w. The body-frame force f_b and torque tau_b of
the engines are held over the step. The inertia is diagonal (principal axes
along the body axes, as MODEL.md's vehicle gives it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

STATE_SIZE = 13


class Body(NamedTuple):
    """Mass properties of a vehicle: the true plant or the controllers' nominal model."""

    mass: float
    jxx: float
    jyy: float
    jzz: float
    gravity: float


@njit(cache=True, inline="always")
def derivative(y: np.ndarray, fb: np.ndarray, tb: np.ndarray, body: Body, out: np.ndarray) -> None:
    """Fill ``out`` with dy/dt for thrust force ``fb`` and torque ``tb`` in the body frame."""
    qw, qx, qy, qz = y[6], y[7], y[8], y[9]
    p, q, r = y[10], y[11], y[12]
    fx, fy, fz = fb[0], fb[1], fb[2]
    # R(q) f_b / m, with R written out to keep the loop free of temporaries
    ax = ((1.0 - 2.0 * (qy * qy + qz * qz)) * fx + 2.0 * (qx * qy - qw * qz) * fy
          + 2.0 * (qx * qz + qw * qy) * fz) / body.mass
    ay = (2.0 * (qx * qy + qw * qz) * fx + (1.0 - 2.0 * (qx * qx + qz * qz)) * fy
          + 2.0 * (qy * qz - qw * qx) * fz) / body.mass
    az = (2.0 * (qx * qz - qw * qy) * fx + 2.0 * (qy * qz + qw * qx) * fy
          + (1.0 - 2.0 * (qx * qx + qy * qy)) * fz) / body.mass - body.gravity
    out[0], out[1], out[2] = y[3], y[4], y[5]
    out[3], out[4], out[5] = ax, ay, az
    # q_dot = 1/2 q (x) (0, w)
    out[6] = -0.5 * (qx * p + qy * q + qz * r)
    out[7] = 0.5 * (qw * p + qy * r - qz * q)
    out[8] = 0.5 * (qw * q + qz * p - qx * r)
    out[9] = 0.5 * (qw * r + qx * q - qy * p)
    # J w_dot = tau - w x J w
    out[10] = (tb[0] - (body.jzz - body.jyy) * q * r) / body.jxx
    out[11] = (tb[1] - (body.jxx - body.jzz) * r * p) / body.jyy
    out[12] = (tb[2] - (body.jyy - body.jxx) * p * q) / body.jzz


@njit(cache=True)
def rk4_step(y: np.ndarray, fb: np.ndarray, tb: np.ndarray, body: Body, dt: float,
             work: np.ndarray) -> None:
    """Advance ``y`` in place by one RK4 step of length dt and renormalise its quaternion.

    ``work`` is a (5, 13) scratch array owned by the caller so that the step allocates nothing.
    """
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    derivative(y, fb, tb, body, k1)
    for i in range(STATE_SIZE):
        tmp[i] = y[i] + 0.5 * dt * k1[i]
    derivative(tmp, fb, tb, body, k2)
    for i in range(STATE_SIZE):
        tmp[i] = y[i] + 0.5 * dt * k2[i]
    derivative(tmp, fb, tb, body, k3)
    for i in range(STATE_SIZE):
        tmp[i] = y[i] + dt * k3[i]
    derivative(tmp, fb, tb, body, k4)
    for i in range(STATE_SIZE):
        y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    n = math.sqrt(y[6] * y[6] + y[7] * y[7] + y[8] * y[8] + y[9] * y[9])
    for i in range(6, 10):
        y[i] /= n
