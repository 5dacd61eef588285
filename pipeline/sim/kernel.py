"""The compiled flight loop: it calls the effects, each in its own module, in the order of
docs/model.md, "One attitude update and one dynamics step, in order".

It flies a batch of up to ``W`` runs of one timing side by side (the batch
table of ``pipeline/sim/lanes.py``; the batch's inputs and the outputs are laid
out in ``pipeline/sim/layouts.py``): every dynamics step advances all lanes in
one loop that the compiler vectorises, and every attitude update runs each
lane's controller on its own. A run's numbers are those it gets flown alone.

At an attitude update (``control``): the sensors measure the state, or with
sensor latency a snapshot of an earlier one (``latency``), and add their biases
(``sensors``, ``biases``), the Kalman filter folds the measurement in (``estimator``), the
cascade controllers command a thrust and moments (``controllers``), the
allocation and the thrusters turn them into realised thrusts (``allocation``,
``thrusters``), which the engines deliver at their events (``actuators``: thrust
scale, engine-out, transport delay), setting the wrench held until the next;
then the gust moves on (``gusts``). At every dynamics step (``lane_steps``):
with a lag, fuel depletion or moving air in the batch, the engines' lag
(``actuators``) and the fuel burn (``fuel``); RK4 (``dynamics``, with drag in
moving air, ``drag``), process noise (``process_noise``),
the desired position (``trajectories``), the divergence checks
(``divergence``), a descent's touchdown and the running metrics (``metrics``); a trace row
(``trace``) every ``steps_per_trace`` steps.

Timing (docs/model.md, "Timing"): at step k the attitude loop updates when k is a multiple of
``steps_per_attitude`` and the position loop, first, when k is a multiple of
``steps_per_position``; both read the one measurement drawn at that instant
(with ``estimator = "kalman"``, the filter's estimate after it folds that
measurement in), and their outputs are held until the next update. The engine wrench is
computed only when the thrusts change (at the engines' events), except with a lag.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pipeline.sim import lanes as ln
from pipeline.sim.actuators import (arrived, deliver, engine_thrusts, engines_change, lagged_wrenches, next_change,
                                    start_engines)
from pipeline.sim.biases import add_bias
from pipeline.sim.codes import DESCENT, NO_TOUCHDOWN
from pipeline.sim.controllers import attitude_loop, position_loop
from pipeline.sim.divergence import divergence_code, state_finite
from pipeline.sim.dynamics import STATE_SIZE, rk4_lane, rk4_lane_drag
from pipeline.sim.engines import N_ENGINES
from pipeline.sim.estimator import SIZE as FILTER_SIZE
from pipeline.sim.estimator import filter_measurement, set_inputs
from pipeline.sim.fuel import burn_fuel, start_fuel
from pipeline.sim.gusts import blow
from pipeline.sim.initial import start_state
from pipeline.sim.latency import next_snapshot, ring_size, slot, snapshot
from pipeline.sim.lanes import W
from pipeline.sim.layouts import (APPROACH, DESIRED_POSITION, DRAG_K, ESTIMATOR_ON, EXHAUST_VELOCITY, FAIL_STEP,
                                  FUEL_ON, GRAVITY, GUST_SIGMA, JXX, JYY, JZZ, LAG_TAU, LEG_HEIGHT, MASS,
                                  MEASUREMENT_SIZE, N_OUTPUTS, PROCESS_ON, PROCESS_SIZE, Q_ACCEL, Q_ANGULAR,
                                  REFERENCE_SIZE, TERMINAL_ALTITUDE, THRUST_NOISE, TOUCHDOWN_SPEED, WIND, Batch,
                                  Limits, Timing, as_body, as_gains, as_limits)
from pipeline.sim.metrics import accumulate, lane_metrics, oscillation, touchdown
from pipeline.sim.process_noise import perturbed
from pipeline.sim.sensors import measure, measurement_variances
from pipeline.sim.thrusters import realised_thrusts
from pipeline.sim.trace import record_trace
from pipeline.sim.trajectories import advance_desired, circle_form, descent_desired, desired, quintic

__all__ = ["Batch", "Limits", "Timing", "fly"]


@njit(cache=True)
def start(A: np.ndarray, l: int, b: Batch, dt: float) -> None:
    """Fill lane l of the batch table: at x_d(0), at rest and level plus its initial errors, its plant,
    circle, limits and air."""
    ref = np.empty(REFERENCE_SIZE)
    desired(b.trajectory[l], 0.0, b.trajectory_params[l], ref)
    plant, limits = b.plant[l], as_limits(b.limits[l])
    m, jx, jy, jz, g = plant[MASS], plant[JXX], plant[JYY], plant[JZZ], plant[GRAVITY]
    radius, rate, altitude = circle_form(b.trajectory[l], b.trajectory_params[l])
    y0 = start_state(ref[DESIRED_POSITION:DESIRED_POSITION + 3], b.initial[l], np.empty(STATE_SIZE))
    for i in range(STATE_SIZE):
        A[i * W + l] = y0[i]
    for row, value in ((ln.INV_M, 1.0 / m), (ln.INV_JX, 1.0 / jx), (ln.INV_JY, 1.0 / jy), (ln.INV_JZ, 1.0 / jz),
                       (ln.JZ_JY, jz - jy), (ln.JX_JZ, jx - jz), (ln.JY_JX, jy - jx), (ln.GRAVITY, g),
                       (ln.RADIUS, radius), (ln.ALTITUDE, altitude), (ln.COS_STEP, math.cos(rate * dt)),
                       (ln.SIN_STEP, math.sin(rate * dt)), (ln.COS_TILT_LIMIT, limits.cos_tilt_limit),
                       (ln.ERROR2_LIMIT, limits.error_limit ** 2), (ln.MIN_COS_TILT, 1.0),
                       (ln.AIR_X, b.air[l, WIND]), (ln.AIR_Y, b.air[l, WIND + 1]), (ln.AIR_Z, b.air[l, WIND + 2]),
                       (ln.DRAG, b.air[l, DRAG_K])):
        A[row * W + l] = value
    for i in range(PROCESS_SIZE):  # the batch's process row, in its order, at rows PROCESS ...
        A[(ln.PROCESS + i) * W + l] = b.process[l, i]
    start_descent(A, l, b.trajectory[l], b.trajectory_params[l])


@njit(cache=True)
def start_descent(A: np.ndarray, l: int, kind: int, params: np.ndarray) -> None:
    """Lane l's descent rows: its quintic, T1, h1, v_td and leg height; on the other kinds zeros
    (no descent position) and a leg height of -inf (no touchdown)."""
    A[ln.LEG * W + l] = -math.inf
    if kind != DESCENT:
        return
    c = quintic(params)
    for i in range(3):
        for j in range(4):
            A[(ln.DESCENT + 4 * i + j) * W + l] = c[i, j]
    A[ln.APPROACH * W + l], A[ln.TERMINAL * W + l] = params[APPROACH], params[TERMINAL_ALTITUDE]
    A[ln.SINK * W + l], A[ln.LEG * W + l] = params[TOUCHDOWN_SPEED], params[LEG_HEIGHT]


@njit(cache=True)
def lane_state(A: np.ndarray, l: int, y: np.ndarray) -> np.ndarray:
    """Lane l's 13 states, copied into ``y``."""
    for i in range(STATE_SIZE):
        y[i] = A[i * W + l]
    return y


@njit(cache=True)
def control(A: np.ndarray, l: int, k: int, timing: Timing, b: Batch, update: int, seen: np.ndarray,
            meas: np.ndarray, ref: np.ndarray, u1: np.ndarray, Rd: np.ndarray, eta_d: np.ndarray,
            commands: np.ndarray, integral: np.ndarray, filters: np.ndarray) -> bool:
    """One attitude update of lane l (the position loop first when it is due): measure the state
    ``seen`` (the current one, or an earlier one with sensor latency) and add the biases (and
    filter), control, allocate (from an engine's failure on, with ``Batch.pinv_out``) into the
    update's row of ``commands`` and re-anchor the desired circle's phase; True if saturated."""
    t = k * timing.dt
    measure(seen, b.noise_relative[l], b.noise_absolute[l], b.sensor_z[l, update], meas)
    add_bias(meas, b.sensor_bias[l])
    kalman = b.estimator[l, ESTIMATOR_ON] > 0.0
    if kalman:
        variances = measurement_variances(meas, b.noise_relative[l], b.noise_absolute[l],
                                          np.empty(MEASUREMENT_SIZE))
        filter_measurement(filters[l], meas, variances, timing.steps_per_attitude * timing.dt,
                           b.estimator[l, Q_ACCEL], b.estimator[l, Q_ANGULAR], update == 0)
    model = as_body(b.model[l])
    gains = as_gains(b.gains[l])
    if k % timing.steps_per_position == 0:
        desired(b.trajectory[l], t, b.trajectory_params[l], ref)
        u1[l], Rd[l], eta_d[l] = position_loop(b.controller[l], meas, ref, model, gains, integral[l],
                                               timing.steps_per_position * timing.dt)
    moments = attitude_loop(b.controller[l], meas, Rd[l], eta_d[l], model, gains)
    if kalman:
        set_inputs(filters[l], u1[l], moments, model.mass, model.gravity, b.model[l, JXX:JZZ + 1])
    pinv = b.pinv_out[l] if k >= b.actuators[l, FAIL_STEP] else b.pinv[l]
    saturated = realised_thrusts(u1[l], moments, pinv, as_limits(b.limits[l]),
                                 b.noise_relative[l, THRUST_NOISE], b.noise_absolute[l, THRUST_NOISE],
                                 b.thrust_z[l, update], commands[l, update])
    rate = circle_form(b.trajectory[l], b.trajectory_params[l])[1]
    A[ln.COS * W + l] = math.cos(rate * t)
    A[ln.SIN * W + l] = math.sin(rate * t)
    return saturated


def lane_steps(perturb: bool, campaign: bool, descent: bool = False):
    """The loop of dynamics steps over the lanes, with or without process noise, with or without
    the campaign's per-step physics (the engines' lag, the fuel burn, drag in moving air), with or
    without descents (their exact position at every step, and touchdown): each flag is a constant
    of its compiled loop, so the batches without them pay nothing for them; a lane without lag,
    burn or wind flies the campaign loop, and a circle or hover the descent loop, with its numbers
    unchanged."""
    rk4 = rk4_lane_drag if campaign else rk4_lane

    @njit(error_model="numpy")
    def steps(A: np.ndarray, N: np.ndarray, k0: int, first: int, count: int, n_lanes: int, dt: float) -> None:
        """``count`` dynamics steps of every lane (step ``first`` of the attitude period that starts at
        step ``k0`` first), each followed by its metrics and divergence checks (docs/model.md, "Outputs
        of one run"): a lane that has stopped keeps its metrics. Branch-free over the lanes, so that
        loop vectorises."""
        for j in range(first, first + count):
            step(A, N, j * ln.NOISE * W, (k0 + j + 1) * dt, n_lanes, dt)

    @njit(inline="always", error_model="numpy")
    def step(A: np.ndarray, N: np.ndarray, base: int, t: float, n_lanes: int, dt: float) -> None:
        if campaign:
            lagged_wrenches(A, n_lanes)
        for l in range(n_lanes):
            flying = A[ln.STATUS * W + l] == 0.0
            if campaign:
                burn_fuel(A, l, dt)
            new = rk4(A, l, dt)
            if perturb:
                new = perturbed(A, N, base, l, new)
            x, y, z, qx, qy = new[ln.X], new[ln.Y], new[ln.Z], new[ln.QX], new[ln.QY]
            xd, yd, zd = advance_desired(A, l)
            if descent:
                dx, dy, dz = descent_desired(A, l, t)
                xd, yd, zd = xd + dx, yd + dy, zd + dz
            ex = x - xd
            ey = y - yd
            ez = z - zd
            e2 = ex * ex + ey * ey + ez * ez
            cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)
            finite = state_finite(e2, cos_tilt, new)
            code = divergence_code(A, l, flying, finite, cos_tilt, z, e2)
            if descent:
                code = touchdown(A, l, flying, code, new, cos_tilt)
            accumulate(A, l, flying, flying and finite, ex, ey, ez, e2, cos_tilt, dt)
            A[ln.STATUS * W + l] = code if flying else A[ln.STATUS * W + l]
            for i in range(STATE_SIZE):  # a stopped lane flies on unread (its metrics are kept)
                A[i * W + l] = new[i]
    return steps


advance = lane_steps(perturb=False, campaign=False)
advance_perturbed = lane_steps(perturb=True, campaign=False)
advance_campaign = lane_steps(perturb=False, campaign=True)
advance_campaign_perturbed = lane_steps(perturb=True, campaign=True)
advance_descent = lane_steps(perturb=False, campaign=True, descent=True)
advance_descent_perturbed = lane_steps(perturb=True, campaign=True, descent=True)


@njit(cache=True, error_model="numpy", nogil=True)
def fly(timing: Timing, b: Batch, trace: np.ndarray, rngs: tuple) -> tuple[np.ndarray, np.ndarray]:
    """Fly a batch; return each lane's outputs (L x ``KERNEL_OUTPUTS``) and trace rows filled.

    ``trace`` is (L, rows, TRACE_COLUMNS) when the runs keep a time series (else rows = 0);
    ``rngs`` holds W generators, lane l's own drawing at each attitude update its process noise (a
    block for the period) and then its gust (3 normals), each only when the lane has it.
    It runs without the GIL (``nogil``): the thread engine flies batches in several threads at once.
    """
    n_lanes = b.controller.shape[0]
    A = np.zeros(ln.ROWS * W)
    for l in range(n_lanes):
        start(A, l, b, timing.dt)  # the start state: the trajectory's plus the initial errors (initial.py)
        start_engines(A, l, b.actuators[l], b.directions[l], b.arms[l], timing.dt)
        plant = b.plant[l]
        start_fuel(A, l, plant[MASS], plant[JXX], plant[JYY], plant[JZZ],
                   1.0 / b.limits[l, EXHAUST_VELOCITY] if b.actuators[l, FUEL_ON] > 0.0 else 0.0)
    spa = timing.steps_per_attitude
    N = np.zeros(spa * ln.NOISE * W)  # this period's process-noise normals, step j at j * NOISE * W
    y, meas, ref = np.empty(STATE_SIZE), np.empty(MEASUREMENT_SIZE), np.empty(REFERENCE_SIZE)
    u1, Rd, eta_d = np.zeros(n_lanes), np.zeros((n_lanes, 3, 3)), np.zeros((n_lanes, 3))
    n_updates_max = -(-timing.n_steps // spa)
    commands, integral = np.zeros((n_lanes, n_updates_max, N_ENGINES)), np.zeros((n_lanes, 3))
    thrusts = np.empty(N_ENGINES)
    filters = np.zeros((n_lanes, FILTER_SIZE))
    tilts = np.zeros((n_lanes, n_updates_max))
    n_updates = np.zeros(n_lanes, np.int64)
    n_saturated = np.zeros(n_lanes, np.int64)
    n_trace = np.zeros(n_lanes, np.int64)
    next_trace = 0 if timing.steps_per_trace > 0 else timing.n_steps
    perturbing = np.any(b.process[:, PROCESS_ON] > 0.0)
    per_step = (np.any(b.actuators[:, LAG_TAU] > 0.0) or np.any(b.actuators[:, FUEL_ON] > 0.0)
                or np.any(b.air[:, DRAG_K] > 0.0))
    descending = np.any(b.trajectory == DESCENT)
    gust = np.zeros((n_lanes, 3))
    delays = b.latency_steps  # sensor latency: a ring of snapshots per lane (latency.py)
    lagging = np.any(delays > 0)
    ring = np.empty((n_lanes, ring_size(np.max(delays), spa), STATE_SIZE))
    next_snap = np.empty(n_lanes, np.int64)
    for l in range(n_lanes):
        for s in range(ring.shape[1]):
            lane_state(A, l, ring[l, s])  # before t = 0 the state is the start state
        next_snap[l] = next_snapshot(0, delays[l], spa, timing.n_steps)
    for k0 in range(0, timing.n_steps, spa):  # one attitude period per pass
        flying = 0
        for l in range(n_lanes):
            if A[ln.STATUS * W + l] == 0.0:
                flying += 1
                cos_tilt = 1.0 - 2.0 * (A[ln.QX * W + l] ** 2 + A[ln.QY * W + l] ** 2)
                tilts[l, n_updates[l]] = math.degrees(math.acos(min(1.0, max(-1.0, cos_tilt))))
                seen = ring[l, slot(n_updates[l], delays[l], spa)] if delays[l] > 0 else lane_state(A, l, y)
                n_saturated[l] += control(A, l, k0, timing, b, n_updates[l], seen, meas, ref, u1, Rd, eta_d,
                                          commands, integral, filters)
                if A[ln.PROCESS * W + l] > 0.0:
                    z = rngs[l].standard_normal((spa, ln.NOISE))
                    for j in range(spa):
                        for c in range(ln.NOISE):
                            N[(j * ln.NOISE + c) * W + l] = z[j, c]
                if b.air[l, GUST_SIGMA] > 0.0:
                    blow(A, l, b.air[l], gust[l], rngs[l].standard_normal(3), n_updates[l] == 0)
                n_updates[l] += 1
        if flying == 0:
            break
        k, end = k0, min(k0 + spa, timing.n_steps)
        while k < end:  # the period's steps, in segments between the engines' events and trace rows
            following = end
            for l in range(n_lanes):
                if A[ln.STATUS * W + l] == 0.0:
                    act = b.actuators[l]
                    if engines_change(k, act, spa):
                        deliver(A, l, k, commands[l, arrived(k, act, spa)], act, b.directions[l], b.arms[l])
                    following = min(following, next_change(k + 1, act, spa))
            if k == next_trace:
                next_trace += timing.steps_per_trace
                for l in range(n_lanes):
                    if A[ln.STATUS * W + l] == 0.0:
                        record_trace(k * timing.dt, lane_state(A, l, y), b.trajectory[l], b.trajectory_params[l],
                                     eta_d[l], engine_thrusts(A, l, thrusts), trace[l, n_trace[l]])
                        n_trace[l] += 1
            stop = min(following, next_trace)
            if lagging:  # the states later updates read, and the segment cut at the next of them
                for l in range(n_lanes):
                    if next_snap[l] == k:
                        snapshot(A, l, k, delays[l], spa, ring[l])
                        next_snap[l] += spa
                stop = min(stop, np.min(next_snap))
            if descending and perturbing:
                advance_descent_perturbed(A, N, k0, k - k0, stop - k, n_lanes, timing.dt)
            elif descending:
                advance_descent(A, N, k0, k - k0, stop - k, n_lanes, timing.dt)
            elif per_step and perturbing:
                advance_campaign_perturbed(A, N, k0, k - k0, stop - k, n_lanes, timing.dt)
            elif per_step:
                advance_campaign(A, N, k0, k - k0, stop - k, n_lanes, timing.dt)
            elif perturbing:
                advance_perturbed(A, N, k0, k - k0, stop - k, n_lanes, timing.dt)
            else:
                advance(A, N, k0, k - k0, stop - k, n_lanes, timing.dt)
            k = stop
    metrics = np.empty((n_lanes, N_OUTPUTS))
    for l in range(n_lanes):
        if b.trajectory[l] == DESCENT and A[ln.STATUS * W + l] == 0.0:  # still flying at duration_s
            A[ln.STATUS * W + l] = float(NO_TOUCHDOWN)
        osc = oscillation(tilts[l], n_updates[l], spa, timing.dt, A[ln.STEPS * W + l] * timing.dt)
        metrics[l] = lane_metrics(A, l, timing.dt, n_updates[l], n_saturated[l],
                                  as_limits(b.limits[l]).exhaust_velocity, osc)
    return metrics, n_trace
