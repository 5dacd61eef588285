"""Fuel depletion (docs/model.md, "Fuel depletion"; ``fuel_depletion``): the true mass falls by
m_dot = -sum T_i / (Isp g0) and the true inertia scales with m / m0.

Each dynamics step burns (sum T) dt / (Isp g0), exact for the thrust held over the step, and the
step's RK4 holds the mass (and inertia) of the step's midpoint. A lane without depletion burns 0
(its burn factor is 0) and keeps its mass properties bit for bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.sim import lanes as ln
from pipeline.sim.lanes import W


@njit(cache=True)
def start_fuel(A: np.ndarray, l: int, mass: float, jx: float, jy: float, jz: float, burn: float) -> None:
    """Lane l's fuel rows: the true mass and inertia at the start, and 1/(Isp g0) (0 without depletion)."""
    for row, value in ((ln.MASS_NOW, mass), (ln.MASS_START, mass), (ln.JX_START, jx), (ln.JY_START, jy),
                       (ln.JZ_START, jz), (ln.BURN, burn)):
        A[row * W + l] = value


@njit(inline="always", error_model="numpy")
def burn_fuel(A: np.ndarray, l: int, dt: float) -> None:
    """One dynamics step of lane l's fuel burn at the held total thrust: the step's midpoint mass
    and inertia into the plant rows the RK4 step reads, and the mass at the step's end."""
    burnt = A[ln.THRUST * W + l] * dt * A[ln.BURN * W + l]
    m = A[ln.MASS_NOW * W + l] - 0.5 * burnt
    ratio = m / A[ln.MASS_START * W + l]
    jx, jy, jz = A[ln.JX_START * W + l] * ratio, A[ln.JY_START * W + l] * ratio, A[ln.JZ_START * W + l] * ratio
    A[ln.INV_M * W + l] = 1.0 / m
    A[ln.INV_JX * W + l], A[ln.INV_JY * W + l], A[ln.INV_JZ * W + l] = 1.0 / jx, 1.0 / jy, 1.0 / jz
    A[ln.JZ_JY * W + l], A[ln.JX_JZ * W + l], A[ln.JY_JX * W + l] = jz - jy, jx - jz, jy - jx
    A[ln.MASS_NOW * W + l] -= burnt
