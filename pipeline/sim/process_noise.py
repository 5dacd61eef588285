"""Process noise (docs/model.md, "Process noise"; ``model = "process"``): the flown state perturbed after
every dynamics step.

After each RK4 step (and the quaternion's renormalisation) position, velocity and body rate each
get their group's sigma times fresh standard normals; the quaternion is not perturbed. The
normals of a step sit at ``N[base + c W + l]``, c = 0 ... ``lanes.NOISE`` - 1, drawn by the kernel
from the run's generator a block per attitude period. The lane's levels are rows ``PROCESS ...
ABS_RATE`` of the batch table (``pipeline/sim/lanes.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pipeline.sim import lanes as ln
from pipeline.sim.lanes import W

POSITION, VELOCITY, RATE = range(3)  # the perturbed groups, in the order of the level rows


@njit(inline="always", error_model="numpy")
def group_sigma(A: np.ndarray, l: int, g: int, a: float, b: float, c: float) -> float:
    """Process-noise sigma of group g (position, velocity, body rate) of lane l: the absolute
    sigma if set, else the relative level times the group's rms."""
    absolute = A[(ln.ABS_POS + g) * W + l]
    return absolute if absolute >= 0.0 else A[(ln.REL_POS + g) * W + l] * math.sqrt((a * a + b * b + c * c) / 3.0)


@njit(inline="always", error_model="numpy")
def perturbed(A: np.ndarray, N: np.ndarray, base: int, l: int, new: tuple) -> tuple:
    """The state after a step with lane l's process noise: position, velocity and body rate each
    get their group's sigma times the step's normals ``N[base + c W + l]``; the quaternion is not
    perturbed. Unchanged when the noise is off."""
    x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r = new
    on = A[ln.PROCESS * W + l] > 0.0
    sp = group_sigma(A, l, POSITION, x, y, z)
    sv = group_sigma(A, l, VELOCITY, vx, vy, vz)
    sr = group_sigma(A, l, RATE, p, q, r)
    x = x + sp * N[base + 0 * W + l] if on else x
    y = y + sp * N[base + 1 * W + l] if on else y
    z = z + sp * N[base + 2 * W + l] if on else z
    vx = vx + sv * N[base + 3 * W + l] if on else vx
    vy = vy + sv * N[base + 4 * W + l] if on else vy
    vz = vz + sv * N[base + 5 * W + l] if on else vz
    p = p + sr * N[base + 6 * W + l] if on else p
    q = q + sr * N[base + 7 * W + l] if on else q
    r = r + sr * N[base + 8 * W + l] if on else r
    return x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r
