"""The wind the vehicle flies in (docs/model.md, "Wind, gusts and drag"; ``[environment]``): a constant wind
plus a first-order Gauss-Markov gust per inertial axis, drawn from the run's own generator.

The gust is updated at every attitude update and held over the period, h = 1 / attitude_hz, by the
exact discretisation w+ = a w + sigma sqrt(1 - a^2) n, a = exp(-h / tau), started from its
stationary law w_0 = sigma n. Why at the attitude rate and not every dynamics step: the sampled
process is exact at any h (variance sigma^2, correlation exp(-|t| / tau)), the vehicle's response
to a force is far slower than 10 Hz, and it costs 3 normals per update instead of 3 per step
(5000 Hz), so a gusty run costs about what a still one does. A correlation time below h is then
held as white noise at the attitude rate. With no gust nothing is drawn, so every other noise
stream stays as it was.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pipeline.sim import lanes as ln
from pipeline.sim.lanes import W
from pipeline.sim.layouts import GUST_A, GUST_SIGMA, WIND


@njit(cache=True)
def gust_step(w: float, a: float, sigma: float, n: float) -> float:
    """One update of a Gauss-Markov gust component: a w + sigma sqrt(1 - a^2) n."""
    return a * w + sigma * math.sqrt(1.0 - a * a) * n


@njit(cache=True)
def blow(A: np.ndarray, l: int, air: np.ndarray, gust: np.ndarray, n: np.ndarray, first: bool) -> None:
    """Lane l's gust one update on (from its stationary law at the first update) with the normals
    ``n`` (3), and the air's velocity in the batch table: the wind plus the gust."""
    for i in range(3):
        gust[i] = air[GUST_SIGMA] * n[i] if first else gust_step(gust[i], air[GUST_A], air[GUST_SIGMA], n[i])
        A[(ln.AIR_X + i) * W + l] = air[WIND + i] + gust[i]
