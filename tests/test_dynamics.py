"""The rigid-body equations and RK4 step against conservation laws and closed forms."""

import numpy as np
import pytest
from numba import njit

from pipeline.sim import lanes as ln
from pipeline.sim.dynamics import Body, rk4_lane
from pipeline.sim.rotations import quaternion_to_rotation


@njit
def steps(A: np.ndarray, dt: float, n: int) -> None:
    for _ in range(n):
        new = rk4_lane(A, 0, dt)
        for i in range(13):
            A[i * ln.W] = new[i]


def fly_free(y: np.ndarray, body: Body, fb, tb, dt: float, n: int) -> np.ndarray:
    """Fly lane 0 of a batch table from state y with the force and torque held; y is updated."""
    A = np.zeros(ln.ROWS * ln.W)
    m, jx, jy, jz, g = body
    rows = {ln.FX: fb[0], ln.FY: fb[1], ln.FZ: fb[2], ln.TX: tb[0], ln.TY: tb[1], ln.TZ: tb[2],
            ln.INV_M: 1 / m, ln.INV_JX: 1 / jx, ln.INV_JY: 1 / jy, ln.INV_JZ: 1 / jz, ln.JZ_JY: jz - jy,
            ln.JX_JZ: jx - jz, ln.JY_JX: jy - jx, ln.GRAVITY: g, **dict(enumerate(y))}
    for row, value in rows.items():
        A[row * ln.W] = value
    steps(A, dt, n)
    y[:] = A[0:13 * ln.W:ln.W]
    return y


def test_torque_free_body_keeps_angular_momentum_and_energy():
    body = Body(1000.0, 1500.0, 1800.0, 2250.0, 0.0)
    J = np.array([1500.0, 1800.0, 2250.0])
    y = np.zeros(13)
    y[6] = 1.0
    y[10:13] = [0.3, 0.2, 1.0]
    L0 = J * y[10:13]
    E0 = 0.5 * np.sum(J * y[10:13] ** 2)
    fly_free(y, body, [0, 0, 0], [0, 0, 0], 2e-4, 50_000)  # 10 s, several nutation periods
    w = y[10:13]
    L = quaternion_to_rotation(y[6:10]) @ (J * w)
    np.testing.assert_allclose(L, L0, rtol=0, atol=1e-9 * np.linalg.norm(L0))
    assert 0.5 * np.sum(J * w ** 2) == pytest.approx(E0, rel=1e-10)
    assert not np.allclose(w, [0.3, 0.2, 1.0], atol=1e-3)  # the body really tumbled


def test_constant_thrust_gives_the_closed_form_vertical_motion():
    m, g, F = 2000.0, 3.711, 9000.0
    y = np.zeros(13)
    y[2], y[6] = 20.0, 1.0
    t = 3.0
    fly_free(y, Body(m, 1500.0, 1500.0, 2250.0, g), [0, 0, F], [0, 0, 0], 1e-3, 3000)
    a = F / m - g
    assert y[2] == pytest.approx(20.0 + 0.5 * a * t * t, abs=1e-9)
    assert y[5] == pytest.approx(a * t, abs=1e-9)
    np.testing.assert_allclose(y[[0, 1, 3, 4]], 0.0, atol=1e-12)
    np.testing.assert_allclose(y[6:10], [1, 0, 0, 0], atol=1e-15)
