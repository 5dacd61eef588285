"""Control allocation (docs/model.md, "Control allocation"; the paper's Sec. 2.5): the engines' commanded
thrusts of a thrust and moments.

T_cmd = B+ [u1, M1, M2, M3], B+ the pseudo-inverse of the engines' allocation matrix
(pipeline/sim/engines.py), clipped to the thrust limits; the update is saturated when any
engine was clipped.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.sim.engines import N_ENGINES
from pipeline.sim.layouts import Limits


@njit(cache=True)
def allocate(u1: float, moments: np.ndarray, pinv: np.ndarray, limits: Limits) -> tuple[np.ndarray, bool]:
    """The clipped commanded thrusts of thrust u1 and body moments M, and True if saturated."""
    cmd = np.empty(N_ENGINES)
    for i in range(N_ENGINES):  # B+ [u1, M], written out: no BLAS call, the same sums on every machine
        cmd[i] = pinv[i, 0] * u1 + pinv[i, 1] * moments[0] + pinv[i, 2] * moments[1] + pinv[i, 3] * moments[2]
    saturated = bool(np.any(cmd < limits.thrust_min) or np.any(cmd > limits.thrust_max))
    return np.minimum(np.maximum(cmd, limits.thrust_min), limits.thrust_max), saturated
