"""The compiled flight loop: cascade control, allocation, noise, RK4 and the run's metrics.

Timing (MODEL.md): at step k the attitude loop updates when k is a multiple of
``steps_per_attitude`` and the position loop, first, when k is a multiple of
``steps_per_position``; both read the one measurement drawn at that instant,
and their outputs are held until the next update. The engine wrench is
computed only when the thrusts change.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from pipeline.sim.controllers import Gains, attitude_loop, position_loop
from pipeline.sim.dynamics import STATE_SIZE, Body, rk4_step
from pipeline.sim.rotations import rotation_to_euler, quaternion_to_rotation
from pipeline.sim.trajectories import REFERENCE_SIZE, desired

STATUS_OK, NOT_FINITE, TILTED, GROUNDED, LOST = 0, 1, 2, 3, 4
DIVERGENCE_CAUSES = {
    NOT_FINITE: "state not finite",
    TILTED: "tilt limit exceeded",
    GROUNDED: "altitude below 0",
    LOST: "position error limit exceeded",
}
METRIC_NAMES = ("mse_x", "mse_y", "mse_z", "max_tilt_deg", "sat_frac", "fuel_kg", "max_err_m",
                "final_err_m", "status_code", "t_end_s")
TRACE_COLUMNS = ("t", "x", "y", "z", "x_d", "y_d", "z_d", "phi", "theta", "psi",
                 "phi_d", "theta_d", "psi_d") + tuple(f"thrust_{i}" for i in range(8))
SENSOR_GROUPS = 4  # position, velocity, Euler angles, body rates (3 each)
THRUST_GROUP = 4  # index of the thrusters in the noise level arrays


class Timing(NamedTuple):
    """Step counts of one run: total, per attitude update, per position update, per trace row."""

    n_steps: int
    steps_per_attitude: int
    steps_per_position: int
    steps_per_trace: int  # 0: no trace
    dt: float


class Limits(NamedTuple):
    """Thrust limits, divergence thresholds and the engines' exhaust velocity Isp g0."""

    thrust_min: float
    thrust_max: float
    cos_tilt_limit: float
    error_limit: float
    exhaust_velocity: float


@njit(cache=True)
def noise_sigma(signal: np.ndarray, relative: float, absolute: float) -> float:
    """sigma of one noise group: the absolute value if set (>= 0), else rms(signal) * relative."""
    if absolute >= 0.0:
        return absolute
    if relative == 0.0:
        return 0.0
    return relative * math.sqrt(np.mean(signal * signal))


@njit(cache=True)
def measure(y: np.ndarray, relative: np.ndarray, absolute: np.ndarray, z: np.ndarray,
            out: np.ndarray) -> None:
    """Noisy measurement (position, velocity, ZXY Euler angles, body rates) of the state y."""
    out[0:6] = y[0:6]
    out[6], out[7], out[8] = rotation_to_euler(quaternion_to_rotation(y[6:10]))
    out[9:12] = y[10:13]
    for g in range(SENSOR_GROUPS):
        sl = slice(3 * g, 3 * g + 3)
        sigma = noise_sigma(out[sl], relative[g], absolute[g])
        out[sl] += sigma * z[sl]


@njit(cache=True)
def realised_thrusts(u1: float, moments: np.ndarray, pinv: np.ndarray, limits: Limits,
                     relative: float, absolute: float, z: np.ndarray,
                     out: np.ndarray) -> bool:
    """Pseudo-inverse allocation, clipping, thruster noise and clipping again; True if saturated."""
    wrench = np.array([u1, moments[0], moments[1], moments[2]])
    cmd = pinv @ wrench
    saturated = bool(np.any(cmd < limits.thrust_min) or np.any(cmd > limits.thrust_max))
    cmd = np.minimum(np.maximum(cmd, limits.thrust_min), limits.thrust_max)
    sigma = noise_sigma(cmd, relative, absolute)
    out[:] = np.minimum(np.maximum(cmd + sigma * z, limits.thrust_min), limits.thrust_max)
    return saturated


@njit(cache=True)
def fly(controller: int, trajectory: int, trajectory_params: np.ndarray, plant: Body, model: Body,
        gains: Gains, timing: Timing, limits: Limits, pinv: np.ndarray, directions: np.ndarray,
        arms: np.ndarray, noise_relative: np.ndarray, noise_absolute: np.ndarray,
        sensor_z: np.ndarray, thrust_z: np.ndarray, trace: np.ndarray) -> tuple[np.ndarray, int]:
    """Fly one run; return its metrics (``METRIC_NAMES``) and the number of trace rows filled.

    ``sensor_z`` (one row of 12 per attitude update) and ``thrust_z`` (8 per update) are
    standard normal draws, scaled here to each group's sigma.
    """
    ref = np.empty(REFERENCE_SIZE)
    desired(trajectory, 0.0, trajectory_params, ref)
    y = np.zeros(STATE_SIZE)
    y[0:3] = ref[0:3]
    y[6] = 1.0
    work = np.empty((5, STATE_SIZE))
    meas = np.empty(12)
    thrusts = np.zeros(8)
    fb = np.zeros(3)
    tb = np.zeros(3)
    u1 = 0.0
    total_thrust = 0.0
    Rd = np.eye(3)
    eta_d = np.zeros(3)

    sq = np.zeros(3)
    cos_tilt_min = 1.0
    max_err = 0.0
    err = 0.0
    fuel = 0.0
    n_updates = 0
    n_saturated = 0
    status = STATUS_OK
    n_trace = 0
    k = 0
    while k < timing.n_steps:
        if k % timing.steps_per_attitude == 0:
            measure(y, noise_relative, noise_absolute, sensor_z[n_updates], meas)
            if k % timing.steps_per_position == 0:
                desired(trajectory, k * timing.dt, trajectory_params, ref)
                u1, Rd, eta_d = position_loop(controller, meas, ref, model, gains)
            moments = attitude_loop(controller, meas, Rd, eta_d, model, gains)
            if realised_thrusts(u1, moments, pinv, limits, noise_relative[THRUST_GROUP],
                                noise_absolute[THRUST_GROUP], thrust_z[n_updates], thrusts):
                n_saturated += 1
            n_updates += 1
            fb[:] = thrusts @ directions
            tb[:] = thrusts @ arms
            total_thrust = np.sum(thrusts)
        if timing.steps_per_trace > 0 and k % timing.steps_per_trace == 0:
            record_trace(k * timing.dt, y, trajectory, trajectory_params, eta_d, thrusts,
                         trace[n_trace])
            n_trace += 1

        rk4_step(y, fb, tb, plant, timing.dt, work)
        fuel += total_thrust * timing.dt
        k += 1
        if not np.isfinite(np.sum(y)):
            status = NOT_FINITE
            break
        desired(trajectory, k * timing.dt, trajectory_params, ref)
        e2 = 0.0
        for i in range(3):
            d = y[i] - ref[i]
            sq[i] += d * d
            e2 += d * d
        err = math.sqrt(e2)
        max_err = max(max_err, err)
        cos_tilt = 1.0 - 2.0 * (y[7] * y[7] + y[8] * y[8])
        cos_tilt_min = min(cos_tilt_min, cos_tilt)
        if cos_tilt < limits.cos_tilt_limit:
            status = TILTED
        elif y[2] < 0.0:
            status = GROUNDED
        elif err > limits.error_limit:
            status = LOST
        if status != STATUS_OK:
            break

    flown = k if status != NOT_FINITE else k - 1
    metrics = np.empty(len(METRIC_NAMES))
    metrics[0:3] = sq / max(flown, 1)
    metrics[3] = math.degrees(math.acos(min(1.0, max(-1.0, cos_tilt_min))))
    metrics[4] = n_saturated / max(n_updates, 1)
    metrics[5] = fuel / limits.exhaust_velocity
    metrics[6] = max_err
    metrics[7] = err
    metrics[8] = status
    metrics[9] = k * timing.dt
    return metrics, n_trace


@njit(cache=True)
def record_trace(t: float, y: np.ndarray, trajectory: int, trajectory_params: np.ndarray,
                 eta_d: np.ndarray, thrusts: np.ndarray, row: np.ndarray) -> None:
    """One trace row (``TRACE_COLUMNS``) of the state at time t."""
    ref = np.empty(REFERENCE_SIZE)
    desired(trajectory, t, trajectory_params, ref)
    row[0] = t
    row[1:4] = y[0:3]
    row[4:7] = ref[0:3]
    row[7], row[8], row[9] = rotation_to_euler(quaternion_to_rotation(y[6:10]))
    row[10:13] = eta_d
    row[13:21] = thrusts
