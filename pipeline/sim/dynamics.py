"""Rigid-body dynamics (docs/model.md, "Rigid-body dynamics"; the paper's Eq. 1-3) and one classical RK4
step of one lane of a batch (with the drag of moving air in each stage, in its drag variant).

State (13, rows X..R of ``pipeline/sim/lanes.py``): position x, velocity v
(inertial), quaternion q (scalar first, body to inertial), body rate w. The
body-frame engine force and torque are held over the step. The inertia is
diagonal (principal axes along the body axes, as docs/model.md, "The vehicle" gives it).
Written in plain floats, with 1/m and 1/J precomputed, so that the lane loop
of the kernel compiles to SIMD code.
"""

from __future__ import annotations

import math

from numba import njit

from pipeline.sim.drag import with_drag
from pipeline.sim.lanes import (AIR_X, AIR_Y, AIR_Z, DRAG, FX, FY, FZ, GRAVITY, INV_JX, INV_JY, INV_JZ, INV_M,
                                JX_JZ, JY_JX, JZ_JY, P, Q, QW, QX, QY, QZ, R, TX, TY, TZ, VX, VY, VZ, W, X, Y, Z)
from pipeline.sim.layouts import Body  # noqa: F401  (the mass properties' tuple, read here by its users)

STATE_SIZE = R + 1  # the 13 states X ... R


@njit(inline="always", error_model="numpy")
def derivative(qw: float, qx: float, qy: float, qz: float, p: float, q: float, r: float,
               c: tuple) -> tuple:
    """(v_dot, q_dot, w_dot) at attitude q and rate w: m a = -m g a3 + R(q) f_b, q_dot = q (x) (0, w) / 2,
    J w_dot = tau - w x J w; ``c`` = (f_b, tau_b, 1/m, 1/J, J differences, g) of the lane."""
    fx, fy, fz, tx, ty, tz, inv_m, inv_jx, inv_jy, inv_jz, jz_jy, jx_jz, jy_jx, g = c
    ax = ((1.0 - 2.0 * (qy * qy + qz * qz)) * fx + 2.0 * (qx * qy - qw * qz) * fy
          + 2.0 * (qx * qz + qw * qy) * fz) * inv_m
    ay = (2.0 * (qx * qy + qw * qz) * fx + (1.0 - 2.0 * (qx * qx + qz * qz)) * fy
          + 2.0 * (qy * qz - qw * qx) * fz) * inv_m
    az = (2.0 * (qx * qz - qw * qy) * fx + 2.0 * (qy * qz + qw * qx) * fy
          + (1.0 - 2.0 * (qx * qx + qy * qy)) * fz) * inv_m - g
    return (ax, ay, az,
            -0.5 * (qx * p + qy * q + qz * r), 0.5 * (qw * p + qy * r - qz * q),
            0.5 * (qw * q + qz * p - qx * r), 0.5 * (qw * r + qx * q - qy * p),
            (tx - jz_jy * q * r) * inv_jx, (ty - jx_jz * r * p) * inv_jy, (tz - jy_jx * p * q) * inv_jz)


def rk4_variant(drag: bool):
    """The RK4 step of a lane, with or without drag (``pipeline/sim/drag.py``, which needs each
    stage's velocity): the flag is a constant of each compiled step, so still air pays nothing."""

    @njit(inline="always", error_model="numpy")
    def rk4_lane(A, l: int, dt: float) -> tuple:
        """Advance lane l of the batch table ``A`` by one RK4 step of length dt (inputs held) and
        renormalise its quaternion; return the new state as a 13-tuple (the caller stores it)."""
        x, y, z, vx, vy, vz = A[X * W + l], A[Y * W + l], A[Z * W + l], A[VX * W + l], A[VY * W + l], A[VZ * W + l]
        qw, qx, qy, qz = A[QW * W + l], A[QX * W + l], A[QY * W + l], A[QZ * W + l]
        p, q, r = A[P * W + l], A[Q * W + l], A[R * W + l]
        c = (A[FX * W + l], A[FY * W + l], A[FZ * W + l], A[TX * W + l], A[TY * W + l], A[TZ * W + l],
             A[INV_M * W + l], A[INV_JX * W + l], A[INV_JY * W + l], A[INV_JZ * W + l], A[JZ_JY * W + l],
             A[JX_JZ * W + l], A[JY_JX * W + l], A[GRAVITY * W + l])
        air = (A[AIR_X * W + l], A[AIR_Y * W + l], A[AIR_Z * W + l], A[DRAG * W + l] * A[INV_M * W + l])
        h = 0.5 * dt
        a1 = derivative(qw, qx, qy, qz, p, q, r, c)
        if drag:
            a1 = with_drag(a1, vx, vy, vz, air)
        v2 = (vx + h * a1[0], vy + h * a1[1], vz + h * a1[2])
        a2 = derivative(qw + h * a1[3], qx + h * a1[4], qy + h * a1[5], qz + h * a1[6],
                        p + h * a1[7], q + h * a1[8], r + h * a1[9], c)
        if drag:
            a2 = with_drag(a2, v2[0], v2[1], v2[2], air)
        v3 = (vx + h * a2[0], vy + h * a2[1], vz + h * a2[2])
        a3 = derivative(qw + h * a2[3], qx + h * a2[4], qy + h * a2[5], qz + h * a2[6],
                        p + h * a2[7], q + h * a2[8], r + h * a2[9], c)
        if drag:
            a3 = with_drag(a3, v3[0], v3[1], v3[2], air)
        v4 = (vx + dt * a3[0], vy + dt * a3[1], vz + dt * a3[2])
        a4 = derivative(qw + dt * a3[3], qx + dt * a3[4], qy + dt * a3[5], qz + dt * a3[6],
                        p + dt * a3[7], q + dt * a3[8], r + dt * a3[9], c)
        if drag:
            a4 = with_drag(a4, v4[0], v4[1], v4[2], air)
        s = dt / 6.0
        x += s * (vx + 2.0 * v2[0] + 2.0 * v3[0] + v4[0])
        y += s * (vy + 2.0 * v2[1] + 2.0 * v3[1] + v4[1])
        z += s * (vz + 2.0 * v2[2] + 2.0 * v3[2] + v4[2])
        vx += s * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0])
        vy += s * (a1[1] + 2.0 * a2[1] + 2.0 * a3[1] + a4[1])
        vz += s * (a1[2] + 2.0 * a2[2] + 2.0 * a3[2] + a4[2])
        qw += s * (a1[3] + 2.0 * a2[3] + 2.0 * a3[3] + a4[3])
        qx += s * (a1[4] + 2.0 * a2[4] + 2.0 * a3[4] + a4[4])
        qy += s * (a1[5] + 2.0 * a2[5] + 2.0 * a3[5] + a4[5])
        qz += s * (a1[6] + 2.0 * a2[6] + 2.0 * a3[6] + a4[6])
        p += s * (a1[7] + 2.0 * a2[7] + 2.0 * a3[7] + a4[7])
        q += s * (a1[8] + 2.0 * a2[8] + 2.0 * a3[8] + a4[8])
        r += s * (a1[9] + 2.0 * a2[9] + 2.0 * a3[9] + a4[9])
        inv = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        return x, y, z, vx, vy, vz, qw * inv, qx * inv, qy * inv, qz * inv, p, q, r
    return rk4_lane


rk4_lane = rk4_variant(drag=False)
rk4_lane_drag = rk4_variant(drag=True)
