"""A slow, independent NumPy transcription of the model's laws (docs/model.md), to test the compiled kernel
against.

Written from the laws alone, never from the simulator's code: rotations are
built from elementary axis rotations (and scipy's quaternions), the engine
geometry from its formulas, the allocation from numpy's pseudo-inverse. The
one refinement of docs/choices.md it follows: the weighted geometric law
averages each Euler angle with the representative of its target nearest to it,
so that yaw is never averaged across the +-pi seam.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

A3 = np.array([0.0, 0.0, 1.0])


def rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rotation(eta: np.ndarray) -> np.ndarray:
    """R = Rz(psi) Rx(phi) Ry(theta) of ZXY Euler angles (phi, theta, psi)."""
    return rz(eta[2]) @ rx(eta[0]) @ ry(eta[1])


def euler(R: np.ndarray) -> np.ndarray:
    """phi = asin(R32), theta = atan2(-R31, R33), psi = atan2(-R12, R22)."""
    return np.array([math.asin(R[2, 1]), math.atan2(-R[2, 0], R[2, 2]), math.atan2(-R[0, 1], R[1, 1])])


def quaternion(eta: np.ndarray) -> np.ndarray:
    """The unit quaternion (scalar first, w >= 0) of ZXY Euler angles, by scipy."""
    x, y, z, w = Rotation.from_matrix(rotation(eta)).as_quat()
    q = np.array([w, x, y, z])
    return -q if w < 0 else q


def wrap(a: float) -> float:
    """An angle brought into (-pi, pi]."""
    return float(np.angle(np.exp(1j * a)))


def vee(S: np.ndarray) -> np.ndarray:
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


def commanded_acceleration(meas: np.ndarray, ref: np.ndarray, g: dict, integral: np.ndarray | None = None
                           ) -> np.ndarray:
    """x_d'' + K_d (x_d' - x') + K_p (x_d - x) + K_i int e per axis, K = diag(xy, xy, z)."""
    kp = np.array([g["kp_xy"], g["kp_xy"], g["kp_z"]])
    kd = np.array([g["kd_xy"], g["kd_xy"], g["kd_z"]])
    ki = np.array([g.get("ki_xy", 0.0), g.get("ki_xy", 0.0), g.get("ki_z", 0.0)])
    i_term = 0.0 if integral is None else ki * integral
    return ref[6:9] + kd * (ref[3:6] - meas[3:6]) + kp * (ref[0:3] - meas[0:3]) + i_term


def integrated(integral: np.ndarray, meas: np.ndarray, ref: np.ndarray, g: dict, T: float) -> np.ndarray:
    """The integral action (docs/model.md, "Integral action"): the error's integral by the rectangle
    rule, clamped so that |ki int e| <= i_limit."""
    ki = np.array([g["ki_xy"], g["ki_xy"], g["ki_z"]])
    out = integral + (ref[0:3] - meas[0:3]) * T
    with np.errstate(divide="ignore", over="ignore"):
        bound = np.where(ki > 0, g["i_limit"] / ki, np.inf)
    return np.clip(out, -bound, bound)


def position_law(kind: str, meas: np.ndarray, ref: np.ndarray, mass: float, grav: float,
                 g: dict, integral: np.ndarray | None = None) -> tuple[float, np.ndarray, np.ndarray]:
    """(u1, R_d, eta_d) of the position loops (docs/model.md, "Controllers"); meas = (x, v, eta, w),
    ref = (x_d, v_d, a_d, psi_d); ``integral`` is the integral after this update's error (integrated)."""
    acc = commanded_acceleration(meas, ref, g, integral)
    psi_d = ref[9]
    if kind == "linear":
        u1 = mass * (grav + acc[2])
        eta_d = np.array([(acc[0] * math.sin(psi_d) - acc[1] * math.cos(psi_d)) / grav,
                          (acc[0] * math.cos(psi_d) + acc[1] * math.sin(psi_d)) / grav, psi_d])
        return u1, rotation(eta_d), eta_d
    F = mass * (acc + grav * A3)
    b3d = F / np.linalg.norm(F)
    b1c = np.array([math.cos(psi_d), math.sin(psi_d), 0.0])
    b2d = np.cross(b3d, b1c)
    b2d /= np.linalg.norm(b2d)
    Rd = np.column_stack([np.cross(b2d, b3d), b2d, b3d])
    eta_d = euler(Rd)
    eta = meas[6:9]
    if kind == "weighted_geometric":
        nearest = eta + np.array([wrap(a) for a in eta_d - eta])  # eta_d's representative nearest eta
        eta = (g["weight"] * eta + nearest) / (g["weight"] + 1.0)
    return float(F @ (rotation(eta) @ A3)), Rd, eta_d


def attitude_law(kind: str, meas: np.ndarray, Rd: np.ndarray, eta_d: np.ndarray, J: np.ndarray,
                 g: dict) -> np.ndarray:
    """Body moments M of the attitude loops (docs/model.md, "Controllers")."""
    w = meas[9:12]
    if kind == "linear":
        return J * np.array([g["kp_att"] * (eta_d[0] - meas[6]) - g["kd_att"] * w[0],
                             g["kp_att"] * (eta_d[1] - meas[7]) - g["kd_att"] * w[1],
                             g["kp_yaw"] * wrap(eta_d[2] - meas[8]) - g["kd_yaw"] * w[2]])
    R = rotation(meas[6:9])
    e_R = 0.5 * vee(Rd.T @ R - R.T @ Rd)
    k_R = np.array([g["kp_att"], g["kp_att"], g["kp_yaw"]])
    k_w = np.array([g["kd_att"], g["kd_att"], g["kd_yaw"]])
    Jm = np.diag(J)
    return Jm @ (-k_R * e_R - k_w * w) + np.cross(w, Jm @ w)


def sigma(signal: np.ndarray, snr_db: float) -> float:
    """rms(signal) 10^(-SNR/20), zero for SNR = inf."""
    return 0.0 if math.isinf(snr_db) else math.sqrt(np.mean(signal ** 2)) * 10 ** (-snr_db / 20)


def measurement(y: np.ndarray, snr_db: float, z: np.ndarray) -> np.ndarray:
    """Position, velocity, ZXY angles, body rates of the 13-state y, each group with its noise."""
    w, x, yq, z_ = y[6:10]
    R = Rotation.from_quat([x, yq, z_, w]).as_matrix()  # scipy orders the scalar last
    groups = [y[0:3], y[3:6], euler(R), y[10:13]]
    return np.concatenate([s + sigma(s, snr_db) * z[3 * i:3 * i + 3] for i, s in enumerate(groups)])


def msl_allocation(radius=1.6, height=0.4, spread_deg=10.0, cant_deg=20.0) -> np.ndarray:
    """The 4x8 B of the msl engines (docs/model.md, "Control allocation"): column i = [d_i . b3 ; p_i x d_i]."""
    cols = []
    c = math.radians(cant_deg)
    for i in range(8):
        alpha = math.radians(45.0 + 90.0 * (i // 2))
        a = alpha + (1 if i % 2 == 0 else -1) * math.radians(spread_deg)
        p = np.array([radius * math.cos(a), radius * math.sin(a), height])
        d = np.array([-math.sin(c) * math.cos(alpha), -math.sin(c) * math.sin(alpha), math.cos(c)])
        cols.append(np.concatenate([[d[2]], np.cross(p, d)]))
    return np.column_stack(cols)


def thrusts(u1: float, M: np.ndarray, B: np.ndarray, t_min: float, t_max: float, snr_db: float,
            z: np.ndarray) -> tuple[np.ndarray, bool]:
    """B+ [u1, M], clipped (saturated if any was), noise on the clipped command, clipped again."""
    cmd = np.linalg.pinv(B) @ np.concatenate([[u1], M])
    saturated = bool(np.any((cmd < t_min) | (cmd > t_max)))
    cmd = np.clip(cmd, t_min, t_max)
    return np.clip(cmd + sigma(cmd, snr_db) * z, t_min, t_max), saturated


def kalman_axis(x: np.ndarray, P: np.ndarray, u: float, z: np.ndarray, R: np.ndarray, T: float, q: float,
                angle: bool) -> tuple[np.ndarray, np.ndarray]:
    """One period of a two-state (value, rate) Kalman filter, as matrices (docs/model.md, "State
    estimator"; docs/choices.md): predict with the held input u, update with both states measured."""
    F = np.array([[1.0, T], [0.0, 1.0]])
    G = np.array([T * T / 2, T])
    Q = q * q * np.array([[T ** 4 / 3, T ** 3 / 2], [T ** 3 / 2, T * T]])
    x, P = F @ x + G * u, F @ P @ F.T + Q
    if not R.any():
        return z.copy(), np.zeros((2, 2))
    K = P @ np.linalg.inv(P + R)
    innovation = z - x
    if angle:
        innovation[0] = wrap(innovation[0])
    x = x + K @ innovation
    if angle:
        x[0] = wrap(x[0])
    return x, (np.eye(2) - K) @ P
