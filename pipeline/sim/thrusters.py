"""The thrusters (docs/model.md, "Thruster noise" and "Rigid-body dynamics"): the thrusts the engines realise of
their commands, and the body-frame force and torque that the engines' thrusts hold on the vehicle
(``actuators`` sets the thrusts: scale, failure, delay and lag).

Thruster noise is drawn at every attitude update on the clipped commands, with the sigma of
the thrusters' noise group, and the realised thrusts are clipped to the limits again.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.sim import lanes as ln
from pipeline.sim.allocation import allocate
from pipeline.sim.engines import N_ENGINES
from pipeline.sim.layouts import Limits
from pipeline.sim.lanes import W
from pipeline.sim.noise import noise_sigma


@njit(cache=True)
def realised_thrusts(u1: float, moments: np.ndarray, pinv: np.ndarray, limits: Limits,
                     relative: float, absolute: float, z: np.ndarray,
                     out: np.ndarray) -> bool:
    """Pseudo-inverse allocation, clipping, thruster noise and clipping again; True if saturated."""
    cmd, saturated = allocate(u1, moments, pinv, limits)
    sigma = noise_sigma(cmd, relative, absolute)
    out[:] = np.minimum(np.maximum(cmd + sigma * z, limits.thrust_min), limits.thrust_max)
    return saturated


@njit(cache=True)
def hold_wrench(A: np.ndarray, l: int, directions: np.ndarray, arms: np.ndarray) -> None:
    """Set lane l's held body force sum_j T_j d_j, torque sum_j T_j (p_j x d_j) and total thrust
    (for the fuel) in the batch table, of the engines' thrusts (rows ``THR``) and the flown geometry."""
    for i in range(3):
        fb, tb = 0.0, 0.0
        for j in range(N_ENGINES):
            fb += A[(ln.THR + j) * W + l] * directions[j, i]
            tb += A[(ln.THR + j) * W + l] * arms[j, i]
        A[(ln.FX + i) * W + l] = fb
        A[(ln.TX + i) * W + l] = tb
    total = 0.0
    for j in range(N_ENGINES):
        total += A[(ln.THR + j) * W + l]
    A[ln.THRUST * W + l] = total
