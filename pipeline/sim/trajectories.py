"""Reference trajectories: desired position, velocity, acceleration and yaw at time t.

Each trajectory is a compiled function ``f(t, params, out)`` that fills
``out`` with (x, y, z, vx, vy, vz, ax, ay, az, yaw), evaluated exactly at every
position update; ``params`` is a row of ``Batch.trajectory_params``
(``layouts.TRAJECTORY_PARAMS``). Between updates the kernel needs only the
desired position, at every dynamics step, for the metrics: each trajectory
gives it as a uniform circle about (0, 0, h0) (``circle_form``: radius, angular
rate, h0), which ``advance_desired`` turns by one fixed rotation per step. To
add one, write such a function, give it the next code in
``codes.TRAJECTORY_KINDS`` and a branch in ``desired`` and in ``circle_form``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pipeline.sim import lanes as ln
from pipeline.sim.codes import CIRCLE
from pipeline.sim.layouts import (ALTITUDE, DESIRED_ACCELERATION, DESIRED_POSITION, DESIRED_VELOCITY,
                                  DESIRED_YAW, PERIOD, RADIUS, REFERENCE_SIZE)
from pipeline.sim.lanes import W



@njit(cache=True)
def circle(t: float, params: np.ndarray, out: np.ndarray) -> None:
    """x_d = (rho cos Wt, rho sin Wt, h0), psi_d = 0; params = (rho, period, h0)."""
    rho, period, h0 = params[RADIUS], params[PERIOD], params[ALTITUDE]
    w = 2.0 * math.pi / period
    c, s = math.cos(w * t), math.sin(w * t)
    p, v, a = DESIRED_POSITION, DESIRED_VELOCITY, DESIRED_ACCELERATION
    out[p], out[p + 1], out[p + 2] = rho * c, rho * s, h0
    out[v], out[v + 1], out[v + 2] = -rho * w * s, rho * w * c, 0.0
    out[a], out[a + 1], out[a + 2] = -rho * w * w * c, -rho * w * w * s, 0.0
    out[DESIRED_YAW] = 0.0


@njit(cache=True)
def hover(t: float, params: np.ndarray, out: np.ndarray) -> None:
    """Stationkeeping at (0, 0, h0) with psi_d = 0; params = (rho, period, h0), only h0 used."""
    out[:] = 0.0
    out[DESIRED_POSITION + 2] = params[ALTITUDE]


@njit(cache=True)
def desired(kind: int, t: float, params: np.ndarray, out: np.ndarray) -> None:
    """Evaluate the trajectory with code ``kind`` at time t into ``out``."""
    if kind == CIRCLE:
        circle(t, params, out)
    else:
        hover(t, params, out)


@njit(cache=True)
def circle_form(kind: int, params: np.ndarray) -> tuple[float, float, float]:
    """(radius, angular rate, h0) of the desired position as a uniform circle about (0, 0, h0)."""
    if kind == CIRCLE:
        return params[RADIUS], 2.0 * math.pi / params[PERIOD], params[ALTITUDE]
    return 0.0, 0.0, params[ALTITUDE]


@njit(inline="always", error_model="numpy")
def advance_desired(A: np.ndarray, l: int) -> tuple[float, float, float]:
    """Lane l's desired position one dynamics step on: its circle's phase (cos, sin) in the batch
    table turned by the fixed rotation of one step, and the point of the circle there."""
    c = A[ln.COS * W + l] * A[ln.COS_STEP * W + l] - A[ln.SIN * W + l] * A[ln.SIN_STEP * W + l]
    s = A[ln.SIN * W + l] * A[ln.COS_STEP * W + l] + A[ln.COS * W + l] * A[ln.SIN_STEP * W + l]
    A[ln.COS * W + l], A[ln.SIN * W + l] = c, s
    return A[ln.RADIUS * W + l] * c, A[ln.RADIUS * W + l] * s, A[ln.ALTITUDE * W + l]
