"""Sensor biases (docs/model.md, "Sensor biases"; ``[noise]``): constant offsets of the measurement.

A bias row is laid out as the measurement (``layouts.MEASURED_POSITION`` ...): position, velocity,
ZXY Euler angles (roll, pitch, yaw) and body rates. It is added after the noise, whose sigma
follows the true signal, so a bias moves what the controllers see and not how noisy it is.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def add_bias(meas: np.ndarray, bias: np.ndarray) -> None:
    """The measurement plus its bias, in place; an element of zero bias keeps its bits (a signed
    zero included), so an unbiased run is the paper's."""
    for i in range(meas.shape[0]):
        meas[i] = meas[i] + bias[i] if bias[i] != 0.0 else meas[i]
