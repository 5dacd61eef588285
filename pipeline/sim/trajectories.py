"""Reference trajectories: desired position, velocity, acceleration and yaw at time t.

Each trajectory is a compiled function ``f(t, params, out)`` that fills
``out`` with (x, y, z, vx, vy, vz, ax, ay, az, yaw), evaluated exactly at every
position update. Between updates the kernel needs only the desired position,
at every dynamics step, for the metrics: each trajectory gives it as a uniform
circle about (0, 0, h0) (``circle_form``: radius, angular rate, h0), which the
kernel advances by one fixed rotation per step. To add one, write such a
function, give it the next code in ``codes.TRAJECTORY_KINDS`` and a branch in
``desired`` and in ``circle_form``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

REFERENCE_SIZE = 10


@njit(cache=True)
def circle(t: float, params: np.ndarray, out: np.ndarray) -> None:
    """x_d = (rho cos Wt, rho sin Wt, h0), psi_d = 0; params = (rho, period, h0)."""
    rho, period, h0 = params[0], params[1], params[2]
    w = 2.0 * math.pi / period
    c, s = math.cos(w * t), math.sin(w * t)
    out[0], out[1], out[2] = rho * c, rho * s, h0
    out[3], out[4], out[5] = -rho * w * s, rho * w * c, 0.0
    out[6], out[7], out[8] = -rho * w * w * c, -rho * w * w * s, 0.0
    out[9] = 0.0


@njit(cache=True)
def hover(t: float, params: np.ndarray, out: np.ndarray) -> None:
    """Stationkeeping at (0, 0, h0) with psi_d = 0; params = (rho, period, h0), only h0 used."""
    out[:] = 0.0
    out[2] = params[2]


@njit(cache=True)
def desired(kind: int, t: float, params: np.ndarray, out: np.ndarray) -> None:
    """Evaluate the trajectory with code ``kind`` at time t into ``out``."""
    if kind == 0:
        circle(t, params, out)
    else:
        hover(t, params, out)


@njit(cache=True)
def circle_form(kind: int, params: np.ndarray) -> tuple[float, float, float]:
    """(radius, angular rate, h0) of the desired position as a uniform circle about (0, 0, h0)."""
    if kind == 0:
        return params[0], 2.0 * math.pi / params[1], params[2]
    return 0.0, 0.0, params[2]
