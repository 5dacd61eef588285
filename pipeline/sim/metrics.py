"""A run's metrics (docs/model.md, "Outputs of one run"): their running sums over the dynamics steps,
and the outputs of a lane (``pipeline.vocabulary.KERNEL_OUTPUTS``, slots in ``layouts``) at the end.

The running sums live in the batch table (rows ``SQ_X ... STEPS`` of ``pipeline/sim/lanes.py``)
and are updated branch-free, so that the kernel's loop over the lanes vectorises; a lane that
has stopped keeps its metrics.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pipeline.sim import lanes as ln
from pipeline.sim.codes import NOT_FINITE, OSCILLATION_MIN_FLOWN_S, OSCILLATION_WINDOW_S, TOUCHED
from pipeline.sim.lanes import W
from pipeline.sim.layouts import (FINAL_ERR_M, FUEL_KG, MAX_ERR_M, MAX_TILT_DEG, MSE_X, MSE_Y, MSE_Z,
                                  N_OUTPUTS, OSC_TILT_DEG, SAT_FRAC, STATUS_CODE, T_END_S, TD_MISS_M,
                                  TD_RATE_DEG_S, TD_TILT_DEG, TD_TIME_S, TD_VH_M_S, TD_VZ_M_S, TD_X_M, TD_Y_M)


@njit(inline="always", error_model="numpy")
def accumulate(A: np.ndarray, l: int, flying: bool, counted: bool, ex: float, ey: float, ez: float,
               e2: float, cos_tilt: float, dt: float) -> None:
    """Lane l's running metrics after one step: fuel and steps while it flies; the squared
    errors, the largest error and tilt, and the last error over the steps counted (flown, with
    a finite state)."""
    A[ln.FUEL * W + l] += A[ln.THRUST * W + l] * dt if flying else 0.0
    A[ln.STEPS * W + l] += 1.0 if flying else 0.0
    A[ln.SQ_X * W + l] += ex * ex if counted else 0.0
    A[ln.SQ_Y * W + l] += ey * ey if counted else 0.0
    A[ln.SQ_Z * W + l] += ez * ez if counted else 0.0
    # max(m, e2) and min(m, cos_tilt) written as the selects numba makes of them (v if v > m else m,
    # NaN keeping m): numba's max and min, called from a function inlined here, stop the lane loop
    # from vectorising
    largest, smallest = A[ln.MAX_ERROR2 * W + l], A[ln.MIN_COS_TILT * W + l]
    A[ln.MAX_ERROR2 * W + l] = (e2 if e2 > largest else largest) if counted else largest
    A[ln.MIN_COS_TILT * W + l] = (cos_tilt if cos_tilt < smallest else smallest) if counted else smallest
    A[ln.LAST_ERROR2 * W + l] = e2 if counted else A[ln.LAST_ERROR2 * W + l]


@njit(inline="always", error_model="numpy")
def touchdown(A: np.ndarray, l: int, flying: bool, code: float, new: tuple, cos_tilt: float) -> float:
    """Lane l's status code after a step of a descent: ``TOUCHED`` when it flew into it, did not
    diverge and its centre of mass is at most its leg height above the ground (docs/model.md,
    "Descent and touchdown"), the state then kept for the touchdown metrics; else ``code``."""
    landing = flying and code == 0.0 and new[ln.Z] <= A[ln.LEG * W + l]
    for row, value in ((ln.TD_X, new[ln.X]), (ln.TD_Y, new[ln.Y]), (ln.TD_VX, new[ln.VX]), (ln.TD_VY, new[ln.VY]),
                       (ln.TD_VZ, new[ln.VZ]), (ln.TD_COS_TILT, cos_tilt), (ln.TD_P, new[ln.P]),
                       (ln.TD_Q, new[ln.Q]), (ln.TD_R, new[ln.R])):
        A[row * W + l] = value if landing else A[row * W + l]
    return float(TOUCHED) if landing else code


@njit(cache=True)
def oscillation(tilts: np.ndarray, n_updates: int, steps_per_update: int, dt: float, flown: float) -> float:
    """osc_tilt_deg: sqrt 2 times the tilt's standard deviation over the attitude updates of the
    last OSCILLATION_WINDOW_S seconds flown: a sustained oscillation's amplitude. NaN (empty) for a
    run that flew less than OSCILLATION_MIN_FLOWN_S, whose last seconds are its start-up transient."""
    if flown < OSCILLATION_MIN_FLOWN_S - 0.5 * dt:
        return math.nan
    first = 0
    while first < n_updates and first * steps_per_update * dt < flown - OSCILLATION_WINDOW_S:
        first += 1
    window = tilts[first:n_updates]
    return math.sqrt(2.0) * float(np.std(window)) if len(window) > 1 else 0.0


@njit(cache=True)
def lane_metrics(A: np.ndarray, l: int, dt: float, n_updates: int, n_saturated: int,
                 exhaust_velocity: float, osc: float) -> np.ndarray:
    """The outputs of lane l (``KERNEL_OUTPUTS``), over the steps it flew."""
    status = A[ln.STATUS * W + l]
    steps = A[ln.STEPS * W + l]
    counted = max(steps - 1.0 if status == NOT_FINITE else steps, 1.0)
    out = np.empty(N_OUTPUTS)
    out[MSE_X] = A[ln.SQ_X * W + l] / counted
    out[MSE_Y] = A[ln.SQ_Y * W + l] / counted
    out[MSE_Z] = A[ln.SQ_Z * W + l] / counted
    out[MAX_TILT_DEG] = math.degrees(math.acos(min(1.0, max(-1.0, A[ln.MIN_COS_TILT * W + l]))))
    out[SAT_FRAC] = n_saturated / max(n_updates, 1)
    out[FUEL_KG] = A[ln.FUEL * W + l] / exhaust_velocity
    out[MAX_ERR_M] = math.sqrt(A[ln.MAX_ERROR2 * W + l])
    out[FINAL_ERR_M] = math.sqrt(A[ln.LAST_ERROR2 * W + l])
    out[OSC_TILT_DEG] = osc
    out[STATUS_CODE] = status
    out[T_END_S] = steps * dt
    touchdown_metrics(A, l, status == TOUCHED, steps * dt, out)
    return out


@njit(cache=True)
def touchdown_metrics(A: np.ndarray, l: int, touched: bool, t: float, out: np.ndarray) -> None:
    """The touchdown metrics of lane l into ``out``: its time and state at touchdown, NaN (empty)
    for a run that did not touch down (another kind, a divergence, no touchdown)."""
    if not touched:
        out[TD_TIME_S:TD_MISS_M + 1] = math.nan
        return
    x, y, vx, vy = A[ln.TD_X * W + l], A[ln.TD_Y * W + l], A[ln.TD_VX * W + l], A[ln.TD_VY * W + l]
    p, q, r = A[ln.TD_P * W + l], A[ln.TD_Q * W + l], A[ln.TD_R * W + l]
    out[TD_TIME_S] = t
    out[TD_VZ_M_S] = -A[ln.TD_VZ * W + l]
    out[TD_VH_M_S] = math.sqrt(vx * vx + vy * vy)
    out[TD_TILT_DEG] = math.degrees(math.acos(min(1.0, max(-1.0, A[ln.TD_COS_TILT * W + l]))))
    out[TD_RATE_DEG_S] = math.degrees(math.sqrt(p * p + q * q + r * r))
    out[TD_X_M], out[TD_Y_M] = x, y
    out[TD_MISS_M] = math.sqrt(x * x + y * y)
