"""The divergence checks of a dynamics step (docs/model.md, "Status and divergence"): the code a run
stops with, or 0 while it flies on.

In order: the state is not finite, the tilt passes its limit, the altitude goes below 0, the
position error passes its limit (``codes.DIVERGENCE_CAUSES``). Written branch-free, so that the
kernel's loop over the lanes vectorises.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.sim import lanes as ln
from pipeline.sim.codes import GROUNDED, LOST, NOT_FINITE, TILTED
from pipeline.sim.lanes import W


@njit(inline="always", error_model="numpy")
def state_finite(e2: float, cos_tilt: float, new: tuple) -> bool:
    """Whether the state after a step is finite: it is when these are, for a non-finite velocity
    or attitude reaches the position within the step, and the normalised quaternion is all finite
    or all NaN."""
    total = (e2 + cos_tilt) + (new[ln.P] + (new[ln.Q] + new[ln.R]))
    return total - total == 0.0


@njit(inline="always", error_model="numpy")
def divergence_code(A: np.ndarray, l: int, flying: bool, finite: bool, cos_tilt: float, z: float,
                    e2: float) -> float:
    """The status code of lane l after a step: 0 while it flies on (or had stopped before), else
    the first of its divergences. Written as a chain of float selects, the last cause first and
    each earlier one over it: a nested conditional of int codes here keeps the lane loop from
    vectorising (batch cost 0.45 against 0.39 of the floor, benchmarks/bench_sim.py)."""
    code = float(LOST) if e2 > A[ln.ERROR2_LIMIT * W + l] else 0.0
    code = float(GROUNDED) if z < 0.0 else code
    code = float(TILTED) if cos_tilt < A[ln.COS_TILT_LIMIT * W + l] else code
    code = float(NOT_FINITE) if not finite else code
    return code if flying else 0.0
