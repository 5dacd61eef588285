"""The state estimator (docs/model.md, "State estimator"): a discrete Kalman filter at the attitude rate.

Six independent two-state filters, one per axis: position and velocity of x, y, z (input: the
acceleration that the commanded thrust gives along the estimated thrust axis, gravity
removed) and angle and rate of roll, pitch, yaw (input: the commanded angular acceleration).
Each axis measures both of its states, with the variances of the run's sensor noise; its
process noise is a white acceleration of spec-given sigma (continuous-time model: its Q is full
rank, so an exact rate measurement never dictates the angle, whose kinematics the per-axis
model only approximates). The equations are written out in docs/choices.md ("State estimator").
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.sim.layouts import (MEASURED_ANGLES, MEASURED_POSITION, MEASURED_RATES, MEASURED_VELOCITY,
                                  MEASUREMENT_SIZE)
from pipeline.sim.rotations import euler_to_rotation, wrap_angle
from pipeline.vocabulary import ESTIMATED_AXES, POSITION_AXES

N_AXES = len(ESTIMATED_AXES)  # x, y, z, roll, pitch, yaw
N_POSITION_AXES = len(POSITION_AXES)  # axes 0 ... 2 are position, the rest angles
# the filter's state, one flat array: where each part starts
EST = 0  # the filtered measurement vector: position, velocity, Euler angles, body rates
COV = EST + MEASUREMENT_SIZE  # per axis, the covariance's p11, p12, p22
INPUT = COV + 3 * N_AXES  # per axis, the acceleration held over the coming period
SIZE = INPUT + N_AXES


@njit(cache=True)
def axis_states(axis: int) -> tuple[int, int]:
    """Where the axis's two states (value, rate) sit in the measurement vector."""
    return ((MEASURED_POSITION + axis, MEASURED_VELOCITY + axis) if axis < N_POSITION_AXES
            else (MEASURED_ANGLES + axis - N_POSITION_AXES, MEASURED_RATES + axis - N_POSITION_AXES))


@njit(cache=True)
def start_filter(f: np.ndarray, meas: np.ndarray, variances: np.ndarray) -> None:
    """The first estimate: the first measurement, with the measurement's own covariance."""
    f[EST:EST + MEASUREMENT_SIZE] = meas
    for a in range(N_AXES):
        i, j = axis_states(a)
        f[COV + 3 * a], f[COV + 3 * a + 1], f[COV + 3 * a + 2] = variances[i], 0.0, variances[j]
        f[INPUT + a] = 0.0


@njit(cache=True)
def predict_and_update(f: np.ndarray, a: int, z0: float, z1: float, r0: float, r1: float,
                       period: float, q: float) -> None:
    """One period of axis a: predict with its held input (F = [[1, T], [0, 1]], G = [T^2/2, T],
    Q = q^2 [[T^4/3, T^3/2], [T^3/2, T^2]]), then update with the measurement (z0, z1) of
    variances (r0, r1) (H = I)."""
    i, j = axis_states(a)
    c = COV + 3 * a
    T, u = period, f[INPUT + a]
    x0 = f[EST + i] + T * f[EST + j] + 0.5 * T * T * u
    x1 = f[EST + j] + T * u
    p11, p12, p22 = f[c], f[c + 1], f[c + 2]
    q2 = q * q
    p11, p12, p22 = (p11 + 2.0 * T * p12 + T * T * p22 + q2 * T ** 4 / 3.0,
                     p12 + T * p22 + q2 * T ** 3 / 2.0, p22 + q2 * T * T)
    if r0 == 0.0 and r1 == 0.0:  # exact sensors: the estimate is the measurement
        f[EST + i], f[EST + j] = z0, z1
        f[c], f[c + 1], f[c + 2] = 0.0, 0.0, 0.0
        return
    s11, s12, s22 = p11 + r0, p12, p22 + r1
    det = s11 * s22 - s12 * s12
    k11, k12 = (p11 * s22 - p12 * s12) / det, (p12 * s11 - p11 * s12) / det
    k21, k22 = (p12 * s22 - p22 * s12) / det, (p22 * s11 - p12 * s12) / det
    y0 = wrap_angle(z0 - x0) if a >= N_POSITION_AXES else z0 - x0  # an angle's innovation across the +-pi seam
    y1 = z1 - x1
    f[EST + i] = wrap_angle(x0 + k11 * y0 + k12 * y1) if a >= N_POSITION_AXES else x0 + k11 * y0 + k12 * y1
    f[EST + j] = x1 + k21 * y0 + k22 * y1
    f[c], f[c + 1], f[c + 2] = (p11 - (k11 * p11 + k12 * p12), p12 - (k11 * p12 + k12 * p22),
                                p22 - (k21 * p12 + k22 * p22))


@njit(cache=True)
def filter_measurement(f: np.ndarray, meas: np.ndarray, variances: np.ndarray, period: float,
                       q_accel: float, q_angular: float, first: bool) -> None:
    """Fold one measurement into the filter and replace it by the estimate, which the
    controllers then read. ``variances`` are those of the measurement's 12 elements."""
    if first:
        start_filter(f, meas, variances)
    else:
        for a in range(N_AXES):
            i, j = axis_states(a)
            predict_and_update(f, a, meas[i], meas[j], variances[i], variances[j], period,
                               q_accel if a < N_POSITION_AXES else q_angular)
    meas[:] = f[EST:EST + MEASUREMENT_SIZE]


@njit(cache=True)
def set_inputs(f: np.ndarray, u1: float, moments: np.ndarray, mass: float, gravity: float,
               inertia: np.ndarray) -> None:
    """The accelerations held over the coming period: u1 / m along the estimated b3, minus g,
    and J^-1 (M - w x J w) at the estimated rates, J and m the nominal model's."""
    angles, rates = EST + MEASURED_ANGLES, EST + MEASURED_RATES
    b3 = euler_to_rotation(f[angles], f[angles + 1], f[angles + 2])[:, 2]
    for i in range(N_POSITION_AXES):
        f[INPUT + i] = u1 / mass * b3[i] - (gravity if i == 2 else 0.0)
    w = f[rates:rates + 3]
    jw = inertia * w
    gyro = np.cross(w, jw)
    for i in range(3):
        f[INPUT + N_POSITION_AXES + i] = (moments[i] - gyro[i]) / inertia[i]
