"""The compiled flight loop: cascade control, allocation, noise, RK4 and the run's metrics.

It flies a batch of up to ``W`` runs of one timing side by side (the batch
table of ``pipeline/sim/lanes.py``): every dynamics step advances all lanes in
one loop that the compiler vectorises, and every attitude update runs each
lane's controller on its own. A run's numbers are those it gets flown alone.

Timing (MODEL.md): at step k the attitude loop updates when k is a multiple of
``steps_per_attitude`` and the position loop, first, when k is a multiple of
``steps_per_position``; both read the one measurement drawn at that instant
(with ``estimator = "kalman"``, the filter's estimate after it folds that
measurement in), and their outputs are held until the next update. The engine wrench is
computed only when the thrusts change.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from pipeline.sim import lanes as ln
from pipeline.sim.codes import (GROUNDED, LOST, METRIC_NAMES, NOT_FINITE, OSCILLATION_MIN_FLOWN_S,
                               OSCILLATION_WINDOW_S, TILTED)
from pipeline.sim.controllers import Gains, attitude_loop, position_loop
from pipeline.sim.dynamics import STATE_SIZE, Body, rk4_lane
from pipeline.sim.estimator import SIZE as FILTER_SIZE
from pipeline.sim.estimator import filter_measurement, set_inputs
from pipeline.sim.lanes import W
from pipeline.sim.rotations import quaternion_to_rotation, rotation_to_euler
from pipeline.sim.trajectories import REFERENCE_SIZE, circle_form, desired

SENSOR_GROUPS = 4  # position, velocity, Euler angles, body rates (3 each)
THRUST_GROUP = 4  # index of the thrusters in the noise level arrays


class Timing(NamedTuple):
    """Step counts of one run: total, per attitude update, per position update, per trace row."""

    n_steps: int
    steps_per_attitude: int
    steps_per_position: int
    steps_per_trace: int  # 0: no trace
    dt: float


class Batch(NamedTuple):
    """Up to W runs of one timing, one row (or block) per run: everything the kernel reads."""

    controller: np.ndarray  # (L,) CONTROLLER_KINDS code
    trajectory: np.ndarray  # (L,) TRAJECTORY_KINDS code
    trajectory_params: np.ndarray  # (L, 3) radius, period, altitude
    plant: np.ndarray  # (L, 5) Body of the true vehicle
    model: np.ndarray  # (L, 5) Body the controllers are designed with
    gains: np.ndarray  # (L, 9) Gains
    limits: np.ndarray  # (L, 5) Limits
    pinv: np.ndarray  # (L, 8, 4) allocation pseudo-inverse
    directions: np.ndarray  # (L, 8, 3) engine force directions
    arms: np.ndarray  # (L, 8, 3) engine torque per newton
    noise_relative: np.ndarray  # (L, 5) 10^(-SNR/20) of the four sensor groups and the thrusters
    noise_absolute: np.ndarray  # (L, 5) absolute sigma, -1 where unset
    sensor_z: np.ndarray  # (L, updates, 12) standard normals of the measurements
    thrust_z: np.ndarray  # (L, updates, 8) standard normals of the thrusters
    process: np.ndarray  # (L, 7) process noise: on (1/0), relative and absolute sigma of position,
                         # velocity, body rate (MODEL.md, noise models)
    estimator: np.ndarray  # (L, 3) Kalman filter: on (1/0), sigma of the unmodelled acceleration and
                           # angular acceleration (MODEL.md, state estimator)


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
def measurement_variances(meas: np.ndarray, relative: np.ndarray, absolute: np.ndarray,
                          out: np.ndarray) -> np.ndarray:
    """The variance of each measured element from the run's noise levels, for the filter: the
    sigma of ``measure`` with the measured group's rms in place of the true one, which the
    filter cannot see."""
    for g in range(SENSOR_GROUPS):
        sigma = noise_sigma(meas[3 * g:3 * g + 3], relative[g], absolute[g])
        out[3 * g:3 * g + 3] = sigma * sigma
    return out


@njit(cache=True)
def realised_thrusts(u1: float, moments: np.ndarray, pinv: np.ndarray, limits: Limits,
                     relative: float, absolute: float, z: np.ndarray,
                     out: np.ndarray) -> bool:
    """Pseudo-inverse allocation, clipping, thruster noise and clipping again; True if saturated."""
    cmd = np.empty(8)
    for i in range(8):  # B+ [u1, M], written out: no BLAS call, the same sums on every machine
        cmd[i] = pinv[i, 0] * u1 + pinv[i, 1] * moments[0] + pinv[i, 2] * moments[1] + pinv[i, 3] * moments[2]
    saturated = bool(np.any(cmd < limits.thrust_min) or np.any(cmd > limits.thrust_max))
    cmd = np.minimum(np.maximum(cmd, limits.thrust_min), limits.thrust_max)
    sigma = noise_sigma(cmd, relative, absolute)
    out[:] = np.minimum(np.maximum(cmd + sigma * z, limits.thrust_min), limits.thrust_max)
    return saturated


@njit(cache=True)
def start(A: np.ndarray, l: int, b: Batch, dt: float) -> None:
    """Fill lane l of the batch table: at rest and level at x_d(0), its plant, circle and limits."""
    ref = np.empty(REFERENCE_SIZE)
    desired(b.trajectory[l], 0.0, b.trajectory_params[l], ref)
    m, jx, jy, jz, g = b.plant[l, 0], b.plant[l, 1], b.plant[l, 2], b.plant[l, 3], b.plant[l, 4]
    radius, rate, altitude = circle_form(b.trajectory[l], b.trajectory_params[l])
    for row, value in ((ln.X, ref[0]), (ln.Y, ref[1]), (ln.Z, ref[2]), (ln.QW, 1.0),
                       (ln.INV_M, 1.0 / m), (ln.INV_JX, 1.0 / jx), (ln.INV_JY, 1.0 / jy), (ln.INV_JZ, 1.0 / jz),
                       (ln.JZ_JY, jz - jy), (ln.JX_JZ, jx - jz), (ln.JY_JX, jy - jx), (ln.GRAVITY, g),
                       (ln.RADIUS, radius), (ln.ALTITUDE, altitude), (ln.COS_STEP, math.cos(rate * dt)),
                       (ln.SIN_STEP, math.sin(rate * dt)), (ln.COS_TILT_LIMIT, b.limits[l, 2]),
                       (ln.ERROR2_LIMIT, b.limits[l, 3] ** 2), (ln.MIN_COS_TILT, 1.0)):
        A[row * W + l] = value
    for i in range(7):
        A[(ln.PROCESS + i) * W + l] = b.process[l, i]


@njit(cache=True)
def lane_state(A: np.ndarray, l: int, y: np.ndarray) -> np.ndarray:
    """Lane l's 13 states, copied into ``y``."""
    for i in range(STATE_SIZE):
        y[i] = A[i * W + l]
    return y


@njit(cache=True)
def control(A: np.ndarray, l: int, k: int, timing: Timing, b: Batch, update: int, y: np.ndarray,
            meas: np.ndarray, ref: np.ndarray, u1: np.ndarray, Rd: np.ndarray, eta_d: np.ndarray,
            thrusts: np.ndarray, integral: np.ndarray, filters: np.ndarray) -> bool:
    """One attitude update of lane l (the position loop first when it is due): measure (and
    filter), control, allocate, set the held wrench and re-anchor the desired circle's phase;
    True if saturated."""
    t = k * timing.dt
    measure(lane_state(A, l, y), b.noise_relative[l], b.noise_absolute[l], b.sensor_z[l, update], meas)
    kalman = b.estimator[l, 0] > 0.0
    if kalman:
        variances = measurement_variances(meas, b.noise_relative[l], b.noise_absolute[l], np.empty(12))
        filter_measurement(filters[l], meas, variances, timing.steps_per_attitude * timing.dt,
                           b.estimator[l, 1], b.estimator[l, 2], update == 0)
    model = Body(b.model[l, 0], b.model[l, 1], b.model[l, 2], b.model[l, 3], b.model[l, 4])
    g = b.gains[l]
    gains = Gains(g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8], g[9], g[10], g[11])
    if k % timing.steps_per_position == 0:
        desired(b.trajectory[l], t, b.trajectory_params[l], ref)
        u1[l], Rd[l], eta_d[l] = position_loop(b.controller[l], meas, ref, model, gains, integral[l],
                                               timing.steps_per_position * timing.dt)
    moments = attitude_loop(b.controller[l], meas, Rd[l], eta_d[l], model, gains)
    if kalman:
        set_inputs(filters[l], u1[l], moments, model.mass, model.gravity, b.model[l, 1:4])
    lim = b.limits[l]
    saturated = realised_thrusts(u1[l], moments, b.pinv[l], Limits(lim[0], lim[1], lim[2], lim[3], lim[4]),
                                 b.noise_relative[l, THRUST_GROUP], b.noise_absolute[l, THRUST_GROUP],
                                 b.thrust_z[l, update], thrusts[l])
    for i in range(3):  # the wrench of the realised thrusts: sum_j T_j d_j and sum_j T_j (p_j x d_j)
        fb, tb = 0.0, 0.0
        for j in range(8):
            fb += thrusts[l, j] * b.directions[l, j, i]
            tb += thrusts[l, j] * b.arms[l, j, i]
        A[(ln.FX + i) * W + l] = fb
        A[(ln.TX + i) * W + l] = tb
    A[ln.THRUST * W + l] = np.sum(thrusts[l])
    rate = circle_form(b.trajectory[l], b.trajectory_params[l])[1]
    A[ln.COS * W + l] = math.cos(rate * t)
    A[ln.SIN * W + l] = math.sin(rate * t)
    return saturated


@njit(inline="always", error_model="numpy")
def group_sigma(A: np.ndarray, l: int, g: int, a: float, b: float, c: float) -> float:
    """Process-noise sigma of group g (position, velocity, body rate) of lane l: the absolute
    sigma if set, else the relative level times the group's rms."""
    absolute = A[(ln.ABS_POS + g) * W + l]
    return absolute if absolute >= 0.0 else A[(ln.REL_POS + g) * W + l] * math.sqrt((a * a + b * b + c * c) / 3.0)


@njit(inline="always", error_model="numpy")
def perturbed(A: np.ndarray, N: np.ndarray, base: int, l: int, new: tuple) -> tuple:
    """The state after a step with lane l's process noise (MODEL.md, noise models): position,
    velocity and body rate each get their group's sigma times the step's normals
    ``N[base + c W + l]``; the quaternion is not perturbed. Unchanged when the noise is off."""
    x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r = new
    on = A[ln.PROCESS * W + l] > 0.0
    sp, sv, sr = group_sigma(A, l, 0, x, y, z), group_sigma(A, l, 1, vx, vy, vz), group_sigma(A, l, 2, p, q, r)
    x = x + sp * N[base + 0 * W + l] if on else x
    y = y + sp * N[base + 1 * W + l] if on else y
    z = z + sp * N[base + 2 * W + l] if on else z
    vx = vx + sv * N[base + 3 * W + l] if on else vx
    vy = vy + sv * N[base + 4 * W + l] if on else vy
    vz = vz + sv * N[base + 5 * W + l] if on else vz
    p = p + sr * N[base + 6 * W + l] if on else p
    q = q + sr * N[base + 7 * W + l] if on else q
    r = r + sr * N[base + 8 * W + l] if on else r
    return x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r


def lane_steps(perturb: bool):
    """The loop of dynamics steps over the lanes, with or without process noise: the flag is a
    constant of each compiled loop, so the batches without noise pay nothing for it."""

    @njit(error_model="numpy")
    def steps(A: np.ndarray, N: np.ndarray, first: int, count: int, n_lanes: int, dt: float) -> None:
        """``count`` dynamics steps of every lane (step ``first`` of the attitude period first),
        each followed by its metrics and divergence checks (MODEL.md, Outputs): a lane that has
        stopped keeps its metrics. Branch-free over the lanes, so that loop vectorises."""
        for j in range(first, first + count):
            step(A, N, j * ln.NOISE * W, n_lanes, dt)

    @njit(inline="always", error_model="numpy")
    def step(A: np.ndarray, N: np.ndarray, base: int, n_lanes: int, dt: float) -> None:
        for l in range(n_lanes):
            flying = A[ln.STATUS * W + l] == 0.0
            new = rk4_lane(A, l, dt)
            if perturb:
                new = perturbed(A, N, base, l, new)
            x, y, z, qx, qy = new[0], new[1], new[2], new[7], new[8]
            c = A[ln.COS * W + l] * A[ln.COS_STEP * W + l] - A[ln.SIN * W + l] * A[ln.SIN_STEP * W + l]
            s = A[ln.SIN * W + l] * A[ln.COS_STEP * W + l] + A[ln.COS * W + l] * A[ln.SIN_STEP * W + l]
            A[ln.COS * W + l], A[ln.SIN * W + l] = c, s
            ex = x - A[ln.RADIUS * W + l] * c
            ey = y - A[ln.RADIUS * W + l] * s
            ez = z - A[ln.ALTITUDE * W + l]
            e2 = ex * ex + ey * ey + ez * ez
            cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)
            # the state is finite when these are: a non-finite velocity or attitude reaches the
            # position within the step, and the normalised quaternion is all finite or all NaN
            total = (e2 + cos_tilt) + (new[10] + (new[11] + new[12]))
            finite = total - total == 0.0
            code = (0.0 if not flying else NOT_FINITE if not finite else TILTED
                    if cos_tilt < A[ln.COS_TILT_LIMIT * W + l] else GROUNDED if z < 0.0 else LOST
                    if e2 > A[ln.ERROR2_LIMIT * W + l] else 0.0)
            counted = flying and finite
            A[ln.FUEL * W + l] += A[ln.THRUST * W + l] * dt if flying else 0.0
            A[ln.STEPS * W + l] += 1.0 if flying else 0.0
            A[ln.SQ_X * W + l] += ex * ex if counted else 0.0
            A[ln.SQ_Y * W + l] += ey * ey if counted else 0.0
            A[ln.SQ_Z * W + l] += ez * ez if counted else 0.0
            A[ln.MAX_ERROR2 * W + l] = max(A[ln.MAX_ERROR2 * W + l], e2) if counted else A[ln.MAX_ERROR2 * W + l]
            A[ln.MIN_COS_TILT * W + l] = (min(A[ln.MIN_COS_TILT * W + l], cos_tilt) if counted
                                          else A[ln.MIN_COS_TILT * W + l])
            A[ln.LAST_ERROR2 * W + l] = e2 if counted else A[ln.LAST_ERROR2 * W + l]
            A[ln.STATUS * W + l] = code if flying else A[ln.STATUS * W + l]
            for i in range(STATE_SIZE):  # a stopped lane flies on unread (its metrics are kept)
                A[i * W + l] = new[i]
    return steps


advance = lane_steps(perturb=False)
advance_perturbed = lane_steps(perturb=True)


@njit(cache=True)
def oscillation(tilts: np.ndarray, n_updates: int, steps_per_update: int, dt: float, flown: float) -> float:
    """osc_tilt_deg: sqrt 2 times the tilt's standard deviation over the attitude updates of the
    last OSCILLATION_WINDOW_S seconds flown: a sustained oscillation's amplitude. NaN (empty) for a
    run that flew less than OSCILLATION_MIN_FLOWN_S, whose last seconds are its start-up transient."""
    if flown < OSCILLATION_MIN_FLOWN_S - 0.5 * dt:
        return math.nan
    first = 0
    while first < n_updates and first * steps_per_update * dt < flown - OSCILLATION_WINDOW_S:
        first += 1
    window = tilts[first:n_updates]
    return math.sqrt(2.0) * float(np.std(window)) if len(window) > 1 else 0.0


@njit(cache=True)
def lane_metrics(A: np.ndarray, l: int, dt: float, n_updates: int, n_saturated: int,
                 exhaust_velocity: float, osc: float) -> np.ndarray:
    """The metrics of lane l (``METRIC_NAMES``), over the steps it flew."""
    status = A[ln.STATUS * W + l]
    steps = A[ln.STEPS * W + l]
    counted = max(steps - 1.0 if status == NOT_FINITE else steps, 1.0)
    out = np.empty(len(METRIC_NAMES))
    out[0] = A[ln.SQ_X * W + l] / counted
    out[1] = A[ln.SQ_Y * W + l] / counted
    out[2] = A[ln.SQ_Z * W + l] / counted
    out[3] = math.degrees(math.acos(min(1.0, max(-1.0, A[ln.MIN_COS_TILT * W + l]))))
    out[4] = n_saturated / max(n_updates, 1)
    out[5] = A[ln.FUEL * W + l] / exhaust_velocity
    out[6] = math.sqrt(A[ln.MAX_ERROR2 * W + l])
    out[7] = math.sqrt(A[ln.LAST_ERROR2 * W + l])
    out[8] = osc
    out[9] = status
    out[10] = steps * dt
    return out


@njit(cache=True, error_model="numpy", nogil=True)
def fly(timing: Timing, b: Batch, trace: np.ndarray, rngs: tuple) -> tuple[np.ndarray, np.ndarray]:
    """Fly a batch; return each lane's metrics (L x ``METRIC_NAMES``) and trace rows filled.

    ``trace`` is (L, rows, TRACE_COLUMNS) when the runs keep a time series (else rows = 0);
    ``rngs`` holds W generators, lane l's own drawing its process noise (a block per attitude period).
    It runs without the GIL (``nogil``): the thread engine flies batches in several threads at once.
    """
    n_lanes = b.controller.shape[0]
    A = np.zeros(ln.ROWS * W)
    for l in range(n_lanes):
        start(A, l, b, timing.dt)
    spa = timing.steps_per_attitude
    N = np.zeros(spa * ln.NOISE * W)  # this period's process-noise normals, step j at j * NOISE * W
    y, meas, ref = np.empty(STATE_SIZE), np.empty(12), np.empty(REFERENCE_SIZE)
    u1, Rd, eta_d = np.zeros(n_lanes), np.zeros((n_lanes, 3, 3)), np.zeros((n_lanes, 3))
    thrusts, integral = np.zeros((n_lanes, 8)), np.zeros((n_lanes, 3))
    filters = np.zeros((n_lanes, FILTER_SIZE))
    tilts = np.zeros((n_lanes, -(-timing.n_steps // spa)))
    n_updates = np.zeros(n_lanes, np.int64)
    n_saturated = np.zeros(n_lanes, np.int64)
    n_trace = np.zeros(n_lanes, np.int64)
    next_trace = 0 if timing.steps_per_trace > 0 else timing.n_steps
    perturbing = np.any(b.process[:, 0] > 0.0)
    for k0 in range(0, timing.n_steps, spa):  # one attitude period per pass
        flying = 0
        for l in range(n_lanes):
            if A[ln.STATUS * W + l] == 0.0:
                flying += 1
                cos_tilt = 1.0 - 2.0 * (A[ln.QX * W + l] ** 2 + A[ln.QY * W + l] ** 2)
                tilts[l, n_updates[l]] = math.degrees(math.acos(min(1.0, max(-1.0, cos_tilt))))
                n_saturated[l] += control(A, l, k0, timing, b, n_updates[l], y, meas, ref, u1, Rd, eta_d, thrusts,
                                          integral, filters)
                n_updates[l] += 1
                if A[ln.PROCESS * W + l] > 0.0:
                    z = rngs[l].standard_normal((spa, ln.NOISE))
                    for j in range(spa):
                        for c in range(ln.NOISE):
                            N[(j * ln.NOISE + c) * W + l] = z[j, c]
        if flying == 0:
            break
        k, end = k0, min(k0 + spa, timing.n_steps)
        while k < end:  # the period's steps, in segments between trace rows
            if k == next_trace:
                next_trace += timing.steps_per_trace
                for l in range(n_lanes):
                    if A[ln.STATUS * W + l] == 0.0:
                        record_trace(k * timing.dt, lane_state(A, l, y), b.trajectory[l], b.trajectory_params[l],
                                     eta_d[l], thrusts[l], trace[l, n_trace[l]])
                        n_trace[l] += 1
            stop = min(end, next_trace)
            if perturbing:
                advance_perturbed(A, N, k - k0, stop - k, n_lanes, timing.dt)
            else:
                advance(A, N, k - k0, stop - k, n_lanes, timing.dt)
            k = stop
    metrics = np.empty((n_lanes, len(METRIC_NAMES)))
    for l in range(n_lanes):
        osc = oscillation(tilts[l], n_updates[l], spa, timing.dt, A[ln.STEPS * W + l] * timing.dt)
        metrics[l] = lane_metrics(A, l, timing.dt, n_updates[l], n_saturated[l], b.limits[l, 4], osc)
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
