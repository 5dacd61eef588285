"""The choices both margin paths share: the gain-margin scan's range and steps, and the disk-margin grid
and its search."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

GAIN_CEILING = 1e4  # above this factor the gain margin is reported as inf
GAIN_FLOOR = 1e-3  # below this factor no lower gain margin is looked for (-60 dB)
SCAN_POINTS = 24  # the gain margins' geometric scan from 1 to the ceiling or the floor (ratio < 1.5)
BISECTIONS = 30  # then bisection: the scan's ratio shrinks below 1 + 1e-9
DISK_GRID = 32  # coarse disk-margin grid (log-spaced, up to pi/T), refined by DISK_REFINE
DISK_REFINE = 12  # points between the grid's neighbours of its worst frequency
CROSSOVER_SEEDS = (0.9, 0.95, 0.98, 0.995, 1.0, 1.005, 1.02, 1.05, 1.1)  # grid points about w_gc, w_pc


SEEDS = np.array(CROSSOVER_SEEDS)
UNIT = np.geomspace(1e-3, 1.0, DISK_GRID)  # the coarse grid over pi/T
STEPS = np.linspace(0.0, 1.0, DISK_REFINE)


def disk_grid(T: float, crossovers: tuple[float, ...]) -> np.ndarray:
    """The disk-margin grid: log-spaced up to pi/T, seeded at the crossover frequencies (a lightly
    damped loop's peak of |S| is too sharp for any coarse grid)."""
    nyquist = math.pi / T
    w = np.array([c for c in crossovers if math.isfinite(c) and 0 < c <= nyquist])
    seeds = (w[:, None] * SEEDS).ravel()
    return np.unique(np.clip(np.concatenate([UNIT * nyquist, seeds]), 1e-3 * nyquist, nyquist))


def refined(grid: np.ndarray, k: int) -> np.ndarray:
    """DISK_REFINE log-spaced points between the neighbours of grid point k (its worst frequency)."""
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    out = lo * (hi / lo) ** STEPS
    out[0], out[-1] = lo, hi  # exact ends: never past pi/T
    return out


def disk_margin(alpha: Callable[[np.ndarray], np.ndarray], T: float, crossovers: tuple[float, ...]) -> float:
    """The balanced disk margin: the least of ``alpha`` (1 / |S - 1/2| at each frequency, rad/s) on
    ``disk_grid``, refined about its worst frequency."""
    grid = disk_grid(T, crossovers)
    alphas = alpha(grid)
    k = int(np.argmin(alphas))
    return float(min(alphas[k], alpha(refined(grid, k)).min()))
