"""A run's metrics (MODEL.md, Outputs of one run): their running sums over the dynamics steps,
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
from pipeline.sim.codes import NOT_FINITE, OSCILLATION_MIN_FLOWN_S, OSCILLATION_WINDOW_S
from pipeline.sim.lanes import W
from pipeline.sim.layouts import (FINAL_ERR_M, FUEL_KG, MAX_ERR_M, MAX_TILT_DEG, MSE_X, MSE_Y, MSE_Z,
                                  N_OUTPUTS, OSC_TILT_DEG, SAT_FRAC, STATUS_CODE, T_END_S)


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
    return out
