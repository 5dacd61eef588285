"""Aerodynamic drag at the centre of mass (docs/model.md, "Wind, gusts and drag"; ``[environment]``):
F = 1/2 rho C_d A |w - v| (w - v), inertial, w the air's velocity (wind plus gust).

It depends on the velocity, so it enters every RK4 stage (``dynamics.rk4_variant(drag=True)``),
with the air held over the attitude period. A lane whose air is still has 1/2 rho C_d A = 0
(``lanes.DRAG``) and keeps the stage's derivative bit for bit.
"""

from __future__ import annotations

import math

from numba import njit


@njit(inline="always", error_model="numpy")
def with_drag(a: tuple, vx: float, vy: float, vz: float, air: tuple) -> tuple:
    """A stage's derivative (``dynamics.derivative``) with the drag acceleration added to v_dot;
    ``air`` = (w_x, w_y, w_z, 1/2 rho C_d A / m). Float selects, so the lane loop vectorises."""
    wx, wy, wz, k = air
    ux, uy, uz = wx - vx, wy - vy, wz - vz
    s = k * math.sqrt(ux * ux + uy * uy + uz * uz)
    on = k > 0.0
    return (a[0] + s * ux if on else a[0], a[1] + s * uy if on else a[1], a[2] + s * uz if on else a[2],
            a[3], a[4], a[5], a[6], a[7], a[8], a[9])
