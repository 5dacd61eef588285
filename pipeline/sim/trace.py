"""The decimated time series of a run (docs/model.md, "Time series"): one row (``codes.TRACE_COLUMNS``,
slots in ``layouts``) of the state, its desired position and angles, and the thrusts."""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.sim.lanes import QW, QZ, X, Z
from pipeline.sim.layouts import (DESIRED_POSITION, REFERENCE_SIZE, TRACE_ANGLES, TRACE_DESIRED,
                                  TRACE_DESIRED_ANGLES, TRACE_POSITION, TRACE_THRUSTS, TRACE_TIME)
from pipeline.sim.rotations import quaternion_to_rotation, rotation_to_euler
from pipeline.sim.trajectories import desired


@njit(cache=True)
def record_trace(t: float, y: np.ndarray, trajectory: int, trajectory_params: np.ndarray,
                 eta_d: np.ndarray, thrusts: np.ndarray, row: np.ndarray) -> None:
    """One trace row of the state y at time t, with the held desired angles and thrusts."""
    ref = np.empty(REFERENCE_SIZE)
    desired(trajectory, t, trajectory_params, ref)
    row[TRACE_TIME] = t
    row[TRACE_POSITION:TRACE_POSITION + 3] = y[X:Z + 1]
    row[TRACE_DESIRED:TRACE_DESIRED + 3] = ref[DESIRED_POSITION:DESIRED_POSITION + 3]
    row[TRACE_ANGLES], row[TRACE_ANGLES + 1], row[TRACE_ANGLES + 2] = rotation_to_euler(
        quaternion_to_rotation(y[QW:QZ + 1]))
    row[TRACE_DESIRED_ANGLES:TRACE_DESIRED_ANGLES + 3] = eta_d
    row[TRACE_THRUSTS:TRACE_THRUSTS + len(thrusts)] = thrusts
