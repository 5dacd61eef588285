"""The linearised loops of a run that flies the Kalman filter (docs/model.md, "State estimator").

The controllers act on the filter's estimate, so each loop's state gains the
estimate: the filter runs at the attitude rate with its steady-state gain
(scipy's discrete Riccati solution), its measurement variances those of the
run's noise levels on the nominal trajectory's signals, and its inputs the
commanded accelerations (the held command itself for the vertical loop, u1 / m_nom
times the estimated tilt for the lateral ones). Broken at the plant input as the raw
loops are (``loops.py``); with exact sensors the gain is the identity and each
loop is the raw loop. ``linearise.run_loops`` picks these or the raw ones.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_discrete_are

from analysis.margins.actuation import NONE, Actuation, run_actuation, sampled
from analysis.margins.effectiveness import effectiveness, gain_ratios
from analysis.margins.hover import LateralPlant, engines, lateral_plant
from analysis.margins.loops import Loop, double_integrator, sampled_lateral, with_integral
from analysis.margins.loops import lateral as raw_lateral


def white_acceleration(T: float, q: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """F, G and Q of one filter axis (pipeline/sim/estimator.py): value and rate over period T."""
    F = np.array([[1.0, T], [0.0, 1.0]])
    G = np.array([[T * T / 2.0], [T]])
    Q = q * q * np.array([[T ** 4 / 3.0, T ** 3 / 2.0], [T ** 3 / 2.0, T * T]])
    return F, G, Q


def steady_gain(T: float, q: float, r_value: float, r_rate: float) -> np.ndarray:
    """The filter's steady-state gain K = P (P + R)^-1, P the prior covariance that solves the
    discrete Riccati equation; the identity when both measurements are exact."""
    if r_value == 0.0 and r_rate == 0.0:
        return np.eye(2)
    F, _, Q = white_acceleration(T, q)
    R = np.diag([r_value, r_rate])
    P = solve_discrete_are(F.T, np.eye(2), Q, R)
    return P @ np.linalg.inv(P + R)


def nominal_signal_rms(p: dict) -> tuple[float, float, float, float]:
    """The rms of the four measured groups (position, velocity, Euler angles, body rates) on the
    nominal trajectory: a circle of radius r at rate w and altitude h tilts the vehicle by
    atan(r w^2 / g), that tilt turning at w; hover keeps only the altitude."""
    h = p["altitude_m"]
    if p.get("trajectory", "circle") != "circle":
        return h / math.sqrt(3.0), 0.0, 0.0, 0.0
    r, w = p["radius_m"], 2.0 * math.pi / p["period_s"]
    tilt = math.atan(r * w * w / p["gravity_m_s2"])
    return (math.sqrt((r * r + h * h) / 3.0), r * w / math.sqrt(3.0), tilt / math.sqrt(3.0),
            tilt * w / math.sqrt(3.0))


def nominal_variances(p: dict) -> tuple[float, float, float, float]:
    """The variance of each measured group for the filter: its absolute sigma where set, else
    10^(-SNR/20) times the group's nominal rms; zero under process noise (exact sensors). The
    kernel's filter takes the rms of the noisy measurement, larger by 1 + 10^(-SNR/10) in
    variance: 3% at 15 dB."""
    if p.get("noise_model", "measurement") == "process":
        return 0.0, 0.0, 0.0, 0.0
    snr = p["sensor_snr_db"]
    relative = 0.0 if math.isinf(snr) else 10.0 ** (-snr / 20.0)
    absolute = [p.get(k) for k in ("position_sigma_m", "velocity_sigma_m_s", "angle_sigma_rad", "rate_sigma_rad_s")]
    out = []
    for sigma, rms in zip(absolute, nominal_signal_rms(p)):
        s = sigma if sigma is not None and not (isinstance(sigma, float) and math.isnan(sigma)) else relative * rms
        out.append(s * s)
    return tuple(out)


def attitude(gain: float, kp: float, kd: float, T: float, Kf: np.ndarray, act: Actuation = NONE) -> Loop:
    """Angle and rate of gain / s^2 under PD on the filtered (angle, rate), the filter's input
    the commanded angular acceleration; state (x, x^). Exact sensors give the raw loop."""
    return axis(gain, kp, kd, T, T, Kf, act=act)


def vertical(gain: float, kp: float, kd: float, T_inner: float, T_outer: float, Kf: np.ndarray,
             ki: float = 0.0, act: Actuation = NONE) -> Loop:
    """Altitude under PD (PID) at T_outer on the estimate of a filter at T_inner, the filter's
    input the held command; state (z, w, z^, w^[, I]). Exact sensors give the raw loop."""
    return axis(gain, kp, kd, T_inner, T_outer, Kf, ki, act)


def axis(gain: float, kp: float, kd: float, T_inner: float, T_outer: float, Kf: np.ndarray,
         ki: float = 0.0, act: Actuation = NONE) -> Loop:
    """A value and its rate, gain / s^2, under PD (PID) at T_outer on the estimate of a filter at
    T_inner whose input is the command held over the outer period; lifted exactly to T_outer.

    Broken at the command, which the plant and the filter both get: scaling the loop is then
    scaling the controller's gains, the test the margins answer to (docs/model.md, "The flown edge
    of stability"; the lateral loops break at their tilt command, which reaches both the attitude
    loop and its filter, alike). The
    filter's modes nearly cancel in the transfer (``Loop.cancelling``). Behind a lag and delay
    ``act`` the plant's input lags and waits; the filter, which knows nothing of them, predicts
    with the command as it leaves the controller.
    """
    if exact(Kf):
        return double_integrator(gain, kp, kd, T_outer, ki, act)
    F, G, _ = white_acceleration(T_inner, 0.0)
    I = np.eye(2)
    if act.none:
        M = np.block([[F, np.zeros((2, 2))], [Kf @ F, (I - Kf) @ F]])  # (x, x^) over one filter period
        N = np.vstack([gain * G, Kf @ (gain * G) + (I - Kf) @ G])  # the command: the plant's and the filter's
    else:  # (x, lag and past commands, x^): the filter measures the plant's first two states
        Ap, Bp = sampled(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [gain]]), T_inner, act)
        n = len(Ap)
        M = np.block([[Ap, np.zeros((n, 2))], [Kf @ Ap[:2], (I - Kf) @ F]])
        N = np.vstack([Bp, Kf @ Bp[:2] + (I - Kf) @ G])
    n = int(round(T_outer / T_inner))
    A2 = np.linalg.matrix_power(M, n)
    B2 = sum(np.linalg.matrix_power(M, j) @ N for j in range(n))
    K = np.zeros((1, len(M)))
    K[0, -2:] = kp, kd
    if ki > 0:
        return with_integral(A2, B2, K, ki, T_outer, index=len(M) - 2, cancelling=True)
    return Loop(A2, B2, K, T_outer, cancelling=True)


def lateral(plant: LateralPlant, kp_att: float, kd_att: float, kp_xy: float, kd_xy: float, T_inner: float,
            T_outer: float, Kf_position: np.ndarray, Kf_angle: np.ndarray, ki_xy: float = 0.0,
            act: Actuation = NONE) -> Loop:
    """Lateral position at T_outer on its filtered estimate, in series with the attitude loop on
    its own filtered estimate at T_inner; the position filter's input is u1 / m_nom times the
    estimated tilt (it knows nothing of the canted engines' force, nor of a lag or delay). State
    (x, v, angle, rate, [lag and past commands,] x^, v^, angle^, rate^[, I]), lifted as
    ``loops.lateral``; an estimate of exact sensors is its state, and leaves the loop (all of
    them: the raw loop). Its lifted transfer has nearly cancelling pole-zero pairs (``Loop.cancelling``)."""
    if exact(Kf_position) and exact(Kf_angle):
        return raw_lateral(plant, kp_att, kd_att, kp_xy, kd_xy, T_inner, T_outer, ki_xy, act)
    Ad, Bd = sampled_lateral(plant, T_inner, act)
    P = len(Ad)  # the physical states; the estimates follow
    F, G, _ = white_acceleration(T_inner, 0.0)
    I = np.eye(2)
    alpha = np.zeros((1, P + 4))
    alpha[0, P + 2:] = -kp_att, -kd_att  # commanded alpha, less kp theta_d
    phys = np.hstack([Ad, np.zeros((P, 4))]) + Bd @ alpha
    M = np.zeros((P + 4, P + 4))
    M[0:P] = phys
    M[P:P + 2] = (Kf_position @ phys[0:2]) + np.hstack([np.zeros((2, P)), (I - Kf_position) @ F, np.zeros((2, 2))])
    M[P:P + 2, P + 2:P + 3] += (I - Kf_position) @ G * plant.filter_accel
    M[P + 2:P + 4] = ((Kf_angle @ phys[2:4]) + np.hstack([np.zeros((2, P + 2)), (I - Kf_angle) @ F])
                      + (I - Kf_angle) @ G @ alpha)
    N = np.zeros((P + 4, 1))
    N[0:P] = Bd * kp_att
    N[P:P + 2] = Kf_position @ N[0:2]
    N[P + 2:P + 4] = Kf_angle @ N[2:4] + (I - Kf_angle) @ G * kp_att
    tilt = plant.tilt_per_accel
    K = np.zeros((1, P + 4))
    K[0, P:P + 2] = kp_xy * tilt, kd_xy * tilt
    M, N, K, index = without_copies(M, N, K, [exact(Kf_position), exact(Kf_angle)], P)
    n = int(round(T_outer / T_inner))
    A2 = np.linalg.matrix_power(M, n)
    B2 = sum(np.linalg.matrix_power(M, j) @ N for j in range(n))
    if ki_xy > 0:
        return with_integral(A2, B2, K, ki_xy, T_outer, tilt, index=index, cancelling=True)
    return Loop(A2, B2, K, T_outer, cancelling=True)


def exact(Kf: np.ndarray) -> bool:
    """True for the gain of exact sensors: the estimate is the measurement."""
    return bool(np.array_equal(Kf, np.eye(2)))


def without_copies(M: np.ndarray, N: np.ndarray, K: np.ndarray, copies: list[bool], P: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The lateral model without the estimates that are copies of their states (position pair
    first, angle pair second, after the P physical states): each reads its state instead, so the
    loop keeps no mode that the margins' polynomials would see as a cancelling pole and zero at the
    origin. Also returns where the position estimate went (the integral's state)."""
    pairs = ((P, P + 1), (P + 2, P + 3))
    keep = list(range(P)) + [i for pair, copy in zip(pairs, copies) if not copy for i in pair]
    T = np.zeros((P + 4, len(keep)))
    T[keep, range(len(keep))] = 1.0
    for (est, state), copy in zip(((pairs[0], (0, 1)), (pairs[1], (2, 3))), copies):
        if copy:
            T[list(est), list(state)] = 1.0
    return M[keep] @ T, N[keep], K @ T, 0 if copies[0] else P


def filtered_loops(p: dict) -> dict[str, Loop]:
    """The six loops of a run that flies the filter, from its stored columns."""
    eff = effectiveness(p, engines(p))
    act = run_actuation(p)
    j_ratio, m_ratio = gain_ratios(p, eff)
    T_att, T_pos = 1.0 / p["attitude_hz"], 1.0 / p["position_hz"]
    r_pos, r_vel, r_ang, r_rate = nominal_variances(p)
    K_pos = steady_gain(T_att, p["kalman_accel_m_s2"], r_pos, r_vel)
    K_ang = steady_gain(T_att, p["kalman_ang_accel_rad_s2"], r_ang, r_rate)
    ki_xy, ki_z = p.get("ki_xy", 0.0), p.get("ki_z", 0.0)
    return {
        "roll": attitude(j_ratio[0], p["kp_att"], p["kd_att"], T_att, K_ang, act),
        "pitch": attitude(j_ratio[1], p["kp_att"], p["kd_att"], T_att, K_ang, act),
        "yaw": attitude(j_ratio[2], p["kp_yaw"], p["kd_yaw"], T_att, K_ang, act),
        "z": vertical(m_ratio, p["kp_z"], p["kd_z"], T_att, T_pos, K_pos, ki_z, act),
        **{axis: lateral(lateral_plant(p, axis), p["kp_att"], p["kd_att"], p["kp_xy"], p["kd_xy"], T_att, T_pos,
                         K_pos, K_ang, ki_xy, act) for axis in ("x", "y")},
    }
