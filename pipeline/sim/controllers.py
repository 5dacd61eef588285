"""The three cascade controllers of docs/model.md, "Controllers": linear PD, geometric, weighted geometric.

Each controller has a position loop (2 Hz: thrust u1 and attitude target) and
an attitude loop (10 Hz: body moments M). Both read one measurement vector
(12): position, velocity, ZXY Euler angles, body rates. They use the nominal
model (``Body``), never the true plant.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pipeline.sim.codes import LINEAR, WEIGHTED_GEOMETRIC
from pipeline.sim.layouts import (DESIRED_ACCELERATION, DESIRED_POSITION, DESIRED_VELOCITY, DESIRED_YAW,
                                  MEASURED_ANGLES, MEASURED_POSITION, MEASURED_RATES, MEASURED_VELOCITY, Body,
                                  Gains)
from pipeline.sim.rotations import attitude_error, euler_to_rotation, rotation_to_euler, wrap_angle


@njit(cache=True)
def desired_rotation(force: np.ndarray, yaw: float) -> np.ndarray:
    """R_d = [b1d b2d b3d] with b3d along the desired force and b1 near (cos yaw, sin yaw, 0)."""
    b3d = force / math.sqrt(force[0] ** 2 + force[1] ** 2 + force[2] ** 2)
    b1c = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    b2d = np.cross(b3d, b1c)
    b2d /= math.sqrt(b2d[0] ** 2 + b2d[1] ** 2 + b2d[2] ** 2)
    b1d = np.cross(b2d, b3d)
    Rd = np.empty((3, 3))
    Rd[:, 0], Rd[:, 1], Rd[:, 2] = b1d, b2d, b3d
    return Rd


@njit(cache=True)
def integrate(integral: np.ndarray, e: tuple[float, float, float], gains: Gains, T: float) -> None:
    """The position errors' integral by the rectangle rule at the position rate, held where
    |ki * integral| would pass ``i_limit`` (anti-windup)."""
    for i in range(3):
        ki = gains.ki_z if i == 2 else gains.ki_xy
        integral[i] += e[i] * T
        if ki > 0.0:
            integral[i] = min(max(integral[i], -gains.i_limit / ki), gains.i_limit / ki)


@njit(cache=True)
def position_loop(kind: int, meas: np.ndarray, ref: np.ndarray, model: Body, gains: Gains,
                  integral: np.ndarray, T: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Thrust u1, desired rotation R_d and desired ZXY Euler angles from one measurement; the
    integral of the position errors (updated in place) adds ki times it (docs/model.md, "Integral action")."""
    p, v, a = DESIRED_POSITION, DESIRED_VELOCITY, DESIRED_ACCELERATION
    mp, mv = MEASURED_POSITION, MEASURED_VELOCITY
    ex, ey, ez = ref[p] - meas[mp], ref[p + 1] - meas[mp + 1], ref[p + 2] - meas[mp + 2]
    evx, evy, evz = ref[v] - meas[mv], ref[v + 1] - meas[mv + 1], ref[v + 2] - meas[mv + 2]
    integrate(integral, (ex, ey, ez), gains, T)
    ax = ref[a] + gains.kd_xy * evx + gains.kp_xy * ex + gains.ki_xy * integral[0]
    ay = ref[a + 1] + gains.kd_xy * evy + gains.kp_xy * ey + gains.ki_xy * integral[1]
    az = ref[a + 2] + gains.kd_z * evz + gains.kp_z * ez + gains.ki_z * integral[2]
    yaw_d = ref[DESIRED_YAW]
    if kind == LINEAR:
        u1 = model.mass * (model.gravity + az)
        eta_d = np.array([
            (ax * math.sin(yaw_d) - ay * math.cos(yaw_d)) / model.gravity,
            (ax * math.cos(yaw_d) + ay * math.sin(yaw_d)) / model.gravity,
            yaw_d,
        ])
        return u1, euler_to_rotation(eta_d[0], eta_d[1], eta_d[2]), eta_d
    force = model.mass * np.array([ax, ay, az + model.gravity])
    Rd = desired_rotation(force, yaw_d)
    eta_d = np.array(rotation_to_euler(Rd))
    eta = meas[MEASURED_ANGLES:MEASURED_ANGLES + 3]
    if kind == WEIGHTED_GEOMETRIC:
        # eta_w = (w eta + eta_d) / (w + 1), with the angle difference wrapped
        step = np.empty(3)
        for i in range(3):
            step[i] = wrap_angle(eta_d[i] - eta[i]) / (gains.weight + 1.0)
        eta = eta + step
    b3 = euler_to_rotation(eta[0], eta[1], eta[2])[:, 2]
    u1 = force[0] * b3[0] + force[1] * b3[1] + force[2] * b3[2]
    return u1, Rd, eta_d


@njit(cache=True)
def attitude_loop(kind: int, meas: np.ndarray, Rd: np.ndarray, eta_d: np.ndarray, model: Body,
                  gains: Gains) -> np.ndarray:
    """Body moments M (N m) that steer the measured attitude to the target."""
    w = meas[MEASURED_RATES:MEASURED_RATES + 3]
    eta = meas[MEASURED_ANGLES:MEASURED_ANGLES + 3]
    J = np.array([model.jxx, model.jyy, model.jzz])
    if kind == LINEAR:
        acc = np.array([
            gains.kp_att * (eta_d[0] - eta[0]) - gains.kd_att * w[0],
            gains.kp_att * (eta_d[1] - eta[1]) - gains.kd_att * w[1],
            gains.kp_yaw * wrap_angle(eta_d[2] - eta[2]) - gains.kd_yaw * w[2],
        ])
        return J * acc
    R = euler_to_rotation(eta[0], eta[1], eta[2])
    e_R = attitude_error(Rd, R)
    k_R = np.array([gains.kp_att, gains.kp_att, gains.kp_yaw])
    k_w = np.array([gains.kd_att, gains.kd_att, gains.kd_yaw])
    return J * (-k_R * e_R - k_w * w) + np.cross(w, J * w)
