"""The sensors (docs/model.md, "Measurement noise"): the measurement of the state and its noise, and the variances
the state estimator gives that noise.

A measurement (``layouts.MEASUREMENT_SIZE``) is position, velocity, ZXY Euler angles and body
rates, four groups (``layouts.SENSOR_GROUPS``) of three, each with its own noise level.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.sim.layouts import GROUP_SIZE, MEASURED_ANGLES, MEASURED_RATES, N_SENSOR_GROUPS
from pipeline.sim.lanes import P, QW, QZ, R, VZ, X
from pipeline.sim.noise import noise_sigma
from pipeline.sim.rotations import quaternion_to_rotation, rotation_to_euler


@njit(cache=True)
def measure(y: np.ndarray, relative: np.ndarray, absolute: np.ndarray, z: np.ndarray,
            out: np.ndarray) -> None:
    """Noisy measurement (position, velocity, ZXY Euler angles, body rates) of the state y."""
    out[0:MEASURED_ANGLES] = y[X:VZ + 1]
    out[MEASURED_ANGLES], out[MEASURED_ANGLES + 1], out[MEASURED_ANGLES + 2] = rotation_to_euler(
        quaternion_to_rotation(y[QW:QZ + 1]))
    out[MEASURED_RATES:MEASURED_RATES + GROUP_SIZE] = y[P:R + 1]
    for g in range(N_SENSOR_GROUPS):
        sl = slice(GROUP_SIZE * g, GROUP_SIZE * g + GROUP_SIZE)
        sigma = noise_sigma(out[sl], relative[g], absolute[g])
        out[sl] += sigma * z[sl]


@njit(cache=True)
def measurement_variances(meas: np.ndarray, relative: np.ndarray, absolute: np.ndarray,
                          out: np.ndarray) -> np.ndarray:
    """The variance of each measured element from the run's noise levels, for the filter: the
    sigma of ``measure`` with the measured group's rms in place of the true one, which the
    filter cannot see."""
    for g in range(N_SENSOR_GROUPS):
        sigma = noise_sigma(meas[GROUP_SIZE * g:GROUP_SIZE * g + GROUP_SIZE], relative[g], absolute[g])
        out[GROUP_SIZE * g:GROUP_SIZE * g + GROUP_SIZE] = sigma * sigma
    return out
