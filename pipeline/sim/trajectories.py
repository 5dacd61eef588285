"""Reference trajectories: desired position, velocity, acceleration and yaw at time t.

Each trajectory is a compiled function ``f(t, params, out)`` that fills
``out`` with (x, y, z, vx, vy, vz, ax, ay, az, yaw), evaluated exactly at every
position update; ``params`` is a row of ``Batch.trajectory_params``
(``layouts.TRAJECTORY_PARAMS``). Between updates the kernel needs only the
desired position, at every dynamics step, for the metrics: each trajectory
gives it as a uniform circle about (0, 0, h0) (``circle_form``: radius, angular
rate, h0), which ``advance_desired`` turns by one fixed rotation per step. The
descent is no circle (its ``circle_form`` is the point (0, 0, 0)): the kernel adds
its exact position, ``descent_point`` of the batch table's ``quintic`` rows, at
every step. To add a kind, write such a function, give it the next code in
``codes.TRAJECTORY_KINDS`` and a branch in ``desired`` and in ``circle_form``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pipeline.sim import lanes as ln
from pipeline.sim.codes import CIRCLE, DESCENT
from pipeline.sim.layouts import (ALTITUDE, APPROACH, DESIRED_ACCELERATION, DESIRED_POSITION, DESIRED_VELOCITY,
                                  DESIRED_YAW, PERIOD, RADIUS, START, TERMINAL_ALTITUDE, TOUCHDOWN_SPEED)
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
def quintic(params: np.ndarray) -> np.ndarray:
    """The approach's coefficients, per axis (c0, c3, c4, c5) of p(t) = c0 + c3 t^3 + c4 t^4 + c5 t^5:
    p(0) = start, p'(0) = p''(0) = 0, p(T1) = (0, 0, h1), p'(T1) = (0, 0, -v_td), p''(T1) = 0."""
    T = params[APPROACH]
    out = np.empty((3, 4))
    for i in range(3):
        d = (params[TERMINAL_ALTITUDE] if i == 2 else 0.0) - params[START + i]
        w = (-params[TOUCHDOWN_SPEED] if i == 2 else 0.0) * T
        out[i, 0] = params[START + i]
        out[i, 1] = (10.0 * d - 4.0 * w) / T ** 3
        out[i, 2] = (-15.0 * d + 7.0 * w) / T ** 4
        out[i, 3] = (6.0 * d - 3.0 * w) / T ** 5
    return out


@njit(inline="always", error_model="numpy")
def descent_point(t: float, T: float, h1: float, sink: float, c0: float, c3: float, c4: float, c5: float,
                  vertical: bool) -> float:
    """One axis of the descent's desired position at t: the quintic up to T1, then (0, 0, h1 - v_td (t - T1))."""
    after = (h1 - sink * (t - T)) if vertical else 0.0
    return after if t > T else c0 + t * t * t * (c3 + t * (c4 + t * c5))


@njit(cache=True)
def descent(t: float, params: np.ndarray, out: np.ndarray) -> None:
    """The landing: the quintic approach, then the constant-rate final descent; psi_d = 0."""
    T, h1, sink = params[APPROACH], params[TERMINAL_ALTITUDE], params[TOUCHDOWN_SPEED]
    c = quintic(params)
    p, v, a = DESIRED_POSITION, DESIRED_VELOCITY, DESIRED_ACCELERATION
    for i in range(3):
        out[p + i] = descent_point(t, T, h1, sink, c[i, 0], c[i, 1], c[i, 2], c[i, 3], i == 2)
        if t > T:
            out[v + i], out[a + i] = (-sink if i == 2 else 0.0), 0.0
        else:
            out[v + i] = t * t * (3.0 * c[i, 1] + t * (4.0 * c[i, 2] + t * 5.0 * c[i, 3]))
            out[a + i] = t * (6.0 * c[i, 1] + t * (12.0 * c[i, 2] + t * 20.0 * c[i, 3]))
    out[DESIRED_YAW] = 0.0


@njit(cache=True)
def desired(kind: int, t: float, params: np.ndarray, out: np.ndarray) -> None:
    """Evaluate the trajectory with code ``kind`` at time t into ``out``."""
    if kind == CIRCLE:
        circle(t, params, out)
    elif kind == DESCENT:
        descent(t, params, out)
    else:
        hover(t, params, out)


@njit(cache=True)
def circle_form(kind: int, params: np.ndarray) -> tuple[float, float, float]:
    """(radius, angular rate, h0) of the desired position as a uniform circle about (0, 0, h0); the
    descent's is the point (0, 0, 0), to which the kernel adds its exact position."""
    if kind == CIRCLE:
        return params[RADIUS], 2.0 * math.pi / params[PERIOD], params[ALTITUDE]
    if kind == DESCENT:
        return 0.0, 0.0, 0.0
    return 0.0, 0.0, params[ALTITUDE]


@njit(inline="always", error_model="numpy")
def advance_desired(A: np.ndarray, l: int) -> tuple[float, float, float]:
    """Lane l's desired position one dynamics step on: its circle's phase (cos, sin) in the batch
    table turned by the fixed rotation of one step, and the point of the circle there."""
    c = A[ln.COS * W + l] * A[ln.COS_STEP * W + l] - A[ln.SIN * W + l] * A[ln.SIN_STEP * W + l]
    s = A[ln.SIN * W + l] * A[ln.COS_STEP * W + l] + A[ln.COS * W + l] * A[ln.SIN_STEP * W + l]
    A[ln.COS * W + l], A[ln.SIN * W + l] = c, s
    return A[ln.RADIUS * W + l] * c, A[ln.RADIUS * W + l] * s, A[ln.ALTITUDE * W + l]


@njit(inline="always", error_model="numpy")
def descent_desired(A: np.ndarray, l: int, t: float) -> tuple[float, float, float]:
    """Lane l's descent position at t from its rows of the batch table (0 on the other kinds, whose
    T1, h1, v_td and coefficients are 0)."""
    T, h1, sink = A[ln.APPROACH * W + l], A[ln.TERMINAL * W + l], A[ln.SINK * W + l]
    x = descent_point(t, T, h1, sink, A[ln.DESCENT * W + l], A[(ln.DESCENT + 1) * W + l],
                      A[(ln.DESCENT + 2) * W + l], A[(ln.DESCENT + 3) * W + l], False)
    y = descent_point(t, T, h1, sink, A[(ln.DESCENT + 4) * W + l], A[(ln.DESCENT + 5) * W + l],
                      A[(ln.DESCENT + 6) * W + l], A[(ln.DESCENT + 7) * W + l], False)
    z = descent_point(t, T, h1, sink, A[(ln.DESCENT + 8) * W + l], A[(ln.DESCENT + 9) * W + l],
                      A[(ln.DESCENT + 10) * W + l], A[(ln.DESCENT + 11) * W + l], True)
    return x, y, z
