"""Sensor latency (docs/model.md, "Sensor latency"; ``[noise]``): an update at step k reads the state
of step k - d, d = sensor_latency_s in dynamics steps (the start state before t = 0).

The kernel keeps a small ring of snapshots per lane: at every step s with (s + d) a multiple of
the attitude period it copies the state into the slot of the update at s + d. At most d // period
+ 1 snapshots wait for their update at once, so that many slots suffice.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.sim.dynamics import STATE_SIZE
from pipeline.sim.lanes import W


@njit(cache=True)
def ring_size(d: int, period: int) -> int:
    """Slots of a lane's ring: the snapshots that wait for their update at once."""
    return d // period + 1


@njit(cache=True)
def slot(update: int, d: int, period: int) -> int:
    """The ring slot of the state that attitude update ``update`` reads."""
    return update % ring_size(d, period)


@njit(cache=True)
def next_snapshot(k: int, d: int, period: int, never: int) -> int:
    """The first step s >= k whose state an update reads (s + d a multiple of the period);
    ``never`` when there is no latency."""
    if d == 0:
        return never
    return k + (period - (k + d) % period) % period


@njit(cache=True)
def snapshot(A: np.ndarray, l: int, k: int, d: int, period: int, ring: np.ndarray) -> None:
    """Copy lane l's state at step k into the slot of the update at step k + d."""
    s = slot((k + d) // period, d, period)
    for i in range(STATE_SIZE):
        ring[s, i] = A[i * W + l]
