"""The sigma of one noise group (docs/model.md, "Noise"): what the sensors and the thrusters share.

A group's sigma is its absolute value when the spec gives one, else the rms of
the group's signal at that instant times its relative level 10^(-SNR/20).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def noise_sigma(signal: np.ndarray, relative: float, absolute: float) -> float:
    """sigma of one noise group: the absolute value if set (>= 0), else rms(signal) * relative."""
    if absolute >= 0.0:
        return absolute
    if relative == 0.0:
        return 0.0
    return relative * math.sqrt(np.mean(signal * signal))
