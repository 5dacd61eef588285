"""Stability and gain margins of stacks of sampled-data loops: the spectral radius of the closed loop.

python-control's ``stability_margins`` misses the gain margin of these loops
(a double pole at z = 1 and the phase crossing at the Nyquist frequency,
z = -1): it returns ~1e-10 or inf. The gain margin is therefore found by a
geometric scan and bisection on a gain factor g applied to the loop, as the g
at which the closed loop's spectral radius reaches 1. A loop stable only within
a band of gains (integral action) has a lower gain margin too, the factor below
1 where it loses stability. Every function takes a stack of loops of one state
size by its ``Closed``, the closed-loop matrices at given gain factors; one loop
is a stack of one. Both margin paths (``batched.py``, ``compute.py``) call these;
each forms its scaled loops as it always has (A - g (B K) for a stack, a loop's
own ``Loop.closed``: A - (g B) K), which round the last bit differently.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from analysis.margins.grid import BISECTIONS, GAIN_CEILING, GAIN_FLOOR, SCAN_POINTS


def spectral_radius(M: np.ndarray) -> np.ndarray:
    """The largest eigenvalue magnitude of each matrix of a stack: a closed loop is stable when it
    is below 1."""
    return np.max(np.abs(np.linalg.eigvals(M)), axis=-1)


Closed = Callable[[np.ndarray, "slice | np.ndarray"], np.ndarray]
"""closed(g, rows): the closed-loop matrices of the loops ``rows`` of a stack, each with its loop
gain scaled by its own factor in ``g``."""


def stacked(A: np.ndarray, BK: np.ndarray) -> Closed:
    """``Closed`` of a stack of loops given as (A, B K) on a first axis: A - g (B K)."""
    return lambda g, rows: A[rows] - g[:, None, None] * BK[rows]


def edges(closed: Closed, stable: np.ndarray, end: np.ndarray, rows: slice | np.ndarray = slice(None)
          ) -> np.ndarray:
    """The factor between 1 and each loop's own ``end`` (geometric scan, then bisection) at which
    its closed loop's stability (``stable``, at 1) first changes; NaN where it never does."""
    def stable_at(g: np.ndarray) -> np.ndarray:
        return spectral_radius(closed(g, rows)) < 1.0

    index = np.arange(len(end))
    grid = np.geomspace(np.ones(len(end)), end, SCAN_POINTS, axis=1)
    flips = np.stack([stable_at(g) != stable for g in grid[:, 1:].T], axis=1)
    first = np.argmax(flips, axis=1) + 1
    lo, hi = grid[index, first - 1], grid[index, first]  # same side as g = 1, other side
    for _ in range(BISECTIONS):
        mid = np.sqrt(lo * hi)
        same = stable_at(mid) == stable
        lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
    return np.where(flips.any(axis=1), np.sqrt(lo * hi), math.nan)


def gain_margins(closed: Closed, T: np.ndarray, stable: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(factor, phase-crossover rad/s, lower factor) of every loop of a stack (``stable``: is each
    stable at factor 1; ``T``: the periods).

    A stable loop's factor is the one > 1 that destabilises it (inf if none up to GAIN_CEILING);
    an unstable loop's the factor < 1 that would stabilise it (0 if none), so its gain margin in
    dB is negative. The phase crossover is the angle of the closed loop's eigenvalue nearest the
    unit circle at that factor, over T. The lower factor is the one < 1 at which a stable loop
    loses stability, searched down to GAIN_FLOOR; NaN if none, or if unstable.
    """
    rows = np.arange(len(T))
    g = edges(closed, stable, np.where(stable, GAIN_CEILING, 1.0 / GAIN_CEILING))
    found = np.isfinite(g)
    eig = np.linalg.eigvals(closed(np.where(found, g, 1.0), slice(None)))
    crossing = eig[rows, np.argmin(np.abs(np.abs(eig) - 1.0), axis=1)]
    low = np.full(len(T), math.nan)
    if stable.any():
        low[stable] = edges(closed, stable[stable], np.full(int(stable.sum()), GAIN_FLOOR), np.flatnonzero(stable))
    return (np.where(found, g, np.where(stable, math.inf, 0.0)),
            np.where(found, np.abs(np.angle(crossing)) / T, math.nan), low)


def gain_db(factor: float) -> float:
    """A gain margin factor in dB; -inf for a factor of 0 (no gain stabilises the loop)."""
    return 20.0 * math.log10(factor) if factor > 0 else -math.inf


def lower_gain_db(factor: float) -> float:
    """A lower gain margin factor in dB; NaN where there is none."""
    return 20.0 * math.log10(factor) if factor > 0 else math.nan
