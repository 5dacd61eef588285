"""The start state (docs/model.md, "Initial errors"; ``[initial]``): the trajectory's start (at rest and
level at x_d(0)) plus the run's initial errors of position, velocity (inertial), ZXY attitude and body rate.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pipeline.sim.lanes import P, QW, VX, X
from pipeline.sim.layouts import MEASURED_ANGLES, MEASURED_POSITION, MEASURED_RATES, MEASURED_VELOCITY


@njit(cache=True)
def euler_quaternion(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z) of R = Rz(psi) Rx(phi) Ry(theta): qz(psi) qx(phi) qy(theta).
    Written so that zero angles give exactly (1, 0, 0, 0), with no negative zero."""
    cz, sz = math.cos(0.5 * psi), math.sin(0.5 * psi)
    cx, sx = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cy, sy = math.cos(0.5 * theta), math.sin(0.5 * theta)
    aw, ax, ay, az = cz * cx, cz * sx, sz * sx, sz * cx  # qz qx
    return aw * cy - ay * sy, ax * cy - az * sy, aw * sy + ay * cy, az * cy + ax * sy


@njit(cache=True)
def start_state(position: np.ndarray, error: np.ndarray, out: np.ndarray) -> np.ndarray:
    """The 13 states (lanes.X ... R) at t = 0 from the desired start position and a row of
    ``Batch.initial`` (position, velocity, ZXY angles in rad, body rates in rad/s)."""
    for i in range(3):
        out[X + i] = position[i] + error[MEASURED_POSITION + i]
        out[VX + i] = error[MEASURED_VELOCITY + i]
        out[P + i] = error[MEASURED_RATES + i]
    a = MEASURED_ANGLES
    out[QW], out[QW + 1], out[QW + 2], out[QW + 3] = euler_quaternion(error[a], error[a + 1], error[a + 2])
    return out
