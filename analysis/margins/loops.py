"""The linearised sampled-data loops of docs/model.md, "Linearised stability margins", broken at the plant input.

Each loop is ``Loop(A, B, K, T)``: the plant sampled with a zero-order hold,
x+ = A x + B u, and the static feedback u = -K x of the controller. The loop
transfer at the plant input is L(z) = K (zI - A)^-1 B and the closed loop is
A - B K. About hover the three controllers linearise to the same attitude and
vertical loops (e_R ~ angle error, w x Jw is second order); the lateral loops
differ by law in the tilt a commanded acceleration asks for, and carry the
canted engines' lateral force (``hover.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import cont2discrete

from analysis.margins.actuation import NONE, Actuation, padded, run_actuation, sampled
from analysis.margins.effectiveness import effectiveness, gain_ratios
from analysis.margins.gain import spectral_radius
from analysis.margins.hover import LateralPlant, engines, lateral_plant


@dataclass(frozen=True)
class Loop:
    """x+ = A x + B u, u = -K x, sampled every T seconds. ``cancelling``: the loop transfer has
    pole-zero pairs that (nearly) cancel, a filter's modes: its margins come from its frequency
    response, not from its polynomials' roots (compute.py)."""

    A: np.ndarray
    B: np.ndarray
    K: np.ndarray
    T: float
    cancelling: bool = False

    def closed(self, gain: float = 1.0) -> np.ndarray:
        """The closed-loop matrix with the loop gain scaled by ``gain``."""
        return self.A - gain * self.B @ self.K

    def stable(self) -> bool:
        """Is the closed loop stable (its spectral radius below 1)?"""
        return bool(spectral_radius(self.closed()[None])[0] < 1.0)


def with_integral(A: np.ndarray, B: np.ndarray, K: np.ndarray, ki: float, T: float, scale: float = 1.0,
                  index: int = 0, cancelling: bool = False) -> Loop:
    """The loop with integral action on state ``index`` (the position, or its estimate: -error at
    regulation): I_k = I_(k-1) - T x_k by the rectangle rule, and u = -K s + scale ki I_k (docs/model.md, "The loops").
    With the state s = (states, I_(k-1)): u = -(K + scale ki T e_index) s + scale ki I_(k-1)."""
    n = len(A)
    A2 = np.zeros((n + 1, n + 1))
    A2[:n, :n], A2[n, index], A2[n, n] = A, -T, 1.0
    B2 = np.vstack([B, [[0.0]]])
    K2 = np.hstack([K, [[-scale * ki]]])
    K2[0, index] += scale * ki * T
    return Loop(A2, B2, K2, T, cancelling)


def double_integrator(gain: float, kp: float, kd: float, T: float, ki: float = 0.0, act: Actuation = NONE
                      ) -> Loop:
    """PD (PID with ki > 0) on (angle, rate) of the plant gain / s^2 at period T, behind the lag and
    delay ``act``: the attitude and vertical loops."""
    if act.none:
        A = np.array([[1.0, T], [0.0, 1.0]])
        B = gain * np.array([[T * T / 2.0], [T]])
    else:
        A, B = sampled(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [gain]]), T, act)
    K = padded(np.array([[kp, kd]]), len(A))
    return with_integral(A, B, K, ki, T) if ki > 0 else Loop(A, B, K, T)


def sampled_lateral(plant: LateralPlant, T: float, act: Actuation = NONE) -> tuple[np.ndarray, np.ndarray]:
    """(x, v, angle, rate) of one lateral axis sampled every T with the commanded angular
    acceleration held: x'' = g angle + cant alpha, angle'' = attitude_gain alpha; behind the lag
    and delay ``act``, the states of ``actuation.sampled`` after these four."""
    Ac = np.zeros((4, 4))
    Ac[0, 1], Ac[1, 2], Ac[2, 3] = 1.0, plant.gravity, 1.0
    Bc = np.array([[0.0], [plant.cant], [0.0], [plant.attitude_gain]])
    if not act.none:
        return sampled(Ac, Bc, T, act)
    Ad, Bd, *_ = cont2discrete((Ac, Bc, np.zeros((1, 4)), np.zeros((1, 1))), T, method="zoh")
    return Ad, Bd


def lateral(plant: LateralPlant, kp_att: float, kd_att: float, kp_xy: float, kd_xy: float, T_inner: float,
            T_outer: float, ki_xy: float = 0.0, act: Actuation = NONE) -> Loop:
    """Lateral position at the outer rate, in series with the closed inner attitude loop.

    The state (x, v, angle, rate) is sampled at the inner rate with the attitude command held
    (behind the lag and delay ``act``, which the inner loop's command sees);
    the inner PD closes it, and holding the angle target for T_outer / T_inner inner samples
    lifts it exactly: A2 = A^n, B2 = sum_{j<n} A^j B. The outer PD commands the angle
    ``plant.tilt_per_accel`` times its acceleration.
    """
    Ad, Bd = sampled_lateral(plant, T_inner, act)
    K_inner = padded(np.array([[0.0, 0.0, kp_att, kd_att]]), len(Ad))
    A_in = Ad - Bd @ K_inner
    B_in = Bd * kp_att  # angle target -> attitude command
    n = int(round(T_outer / T_inner))
    A2 = np.linalg.matrix_power(A_in, n)
    B2 = sum(np.linalg.matrix_power(A_in, j) @ B_in for j in range(n))
    tilt = plant.tilt_per_accel
    K_outer = padded(np.array([[kp_xy * tilt, kd_xy * tilt, 0.0, 0.0]]), len(Ad))
    if ki_xy > 0:
        return with_integral(A2, B2, K_outer, ki_xy, T_outer, tilt)
    return Loop(A2, B2, K_outer, T_outer)


def raw_loops(p: dict[str, float]) -> dict[str, Loop]:
    """The six loops of a run that flies without the Kalman filter, from its stored columns
    (nominal values, scales, gains, rates; the flown engines' effectiveness, lag and delay)."""
    eff = effectiveness(p, engines(p))
    act = run_actuation(p)
    j_ratio, m_ratio = gain_ratios(p, eff)
    T_att, T_pos = 1.0 / p["attitude_hz"], 1.0 / p["position_hz"]
    return {
        "roll": double_integrator(j_ratio[0], p["kp_att"], p["kd_att"], T_att, act=act),
        "pitch": double_integrator(j_ratio[1], p["kp_att"], p["kd_att"], T_att, act=act),
        "yaw": double_integrator(j_ratio[2], p["kp_yaw"], p["kd_yaw"], T_att, act=act),
        "z": double_integrator(m_ratio, p["kp_z"], p["kd_z"], T_pos, p.get("ki_z", 0.0), act),
        # x moves with pitch, y with roll (y'' = -g phi, phi_d = -y''/g): the same loop (hover.py)
        **{axis: lateral(lateral_plant(p, axis), p["kp_att"], p["kd_att"], p["kp_xy"], p["kd_xy"], T_att, T_pos,
                         p.get("ki_xy", 0.0), act) for axis in ("x", "y")},
    }
