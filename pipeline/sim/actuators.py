"""The engines as the flown vehicle has them (docs/model.md, "Campaign dispersions"): each engine's thrust
scale, an engine that fails, a transport delay from an attitude update to the engines and a
first-order lag of every engine toward its command.

The realised thrusts of every attitude update (``thrusters.realised_thrusts``) are kept; the
engines change only at *events*: at step 0 (the first command), when a command arrives (update n's
at step n * steps_per_attitude + delay, n >= 1) and when the engine fails. Before the first command
arrives the engines hold it: the vehicle starts at rest at its point as if it had flown there, and
the first command is what the controllers command there (in hover the trim itself), for every law,
mass and noise; so a delay of d steps delays every later command by exactly d steps. At an event
the delivered command of engine i is thrust_scale_i x its realised thrust, and 0 from its failure
on (the thrust drops at once, lag or not). Without a lag the engines give their command and the
held wrench is set at the event; with a lag tau, every dynamics step takes the thrust T toward the
command c exactly, T <- c + (T - c) exp(-dt/tau), and holds the wrench of the thrust's exact mean
over the step, c + (T - c) tau/dt (1 - exp(-dt/tau)), so that the impulse (and the fuel) of each
step is exact. The lag starts at the first command.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pipeline.sim import lanes as ln
from pipeline.sim.engines import N_ENGINES
from pipeline.sim.lanes import W
from pipeline.sim.layouts import DELAY_STEPS, ENGINE_OUT, FAIL_STEP, LAG_TAU, THRUST_SCALE
from pipeline.sim.thrusters import hold_wrench


@njit(cache=True)
def start_engines(A: np.ndarray, l: int, act: np.ndarray, directions: np.ndarray, arms: np.ndarray,
                  dt: float) -> None:
    """Lane l's engine rows of the batch table: the lag's factors over a step and the flown geometry."""
    tau = act[LAG_TAU]
    A[ln.LAG_HOLD * W + l] = math.exp(-dt / tau) if tau > 0.0 else 0.0
    A[ln.LAG_MEAN * W + l] = -math.expm1(-dt / tau) * tau / dt if tau > 0.0 else 0.0
    for j in range(N_ENGINES):
        for i in range(3):
            A[(ln.DIRECTION + 3 * j + i) * W + l] = directions[j, i]
            A[(ln.ARM + 3 * j + i) * W + l] = arms[j, i]


@njit(cache=True)
def engines_change(k: int, act: np.ndarray, steps_per_attitude: int) -> bool:
    """Whether step k is an event of the lane's engines: the first command, a command's arrival or
    the failure."""
    d = int(act[DELAY_STEPS])
    return k == 0 or k == act[FAIL_STEP] or (k >= d + steps_per_attitude and (k - d) % steps_per_attitude == 0)


@njit(cache=True)
def next_change(k: int, act: np.ndarray, steps_per_attitude: int) -> int:
    """The first event of the lane's engines at step k or after (the failure step is the run's step
    count when no engine fails)."""
    d = int(act[DELAY_STEPS])
    n = max(1, -(-(k - d) // steps_per_attitude))
    fail = int(act[FAIL_STEP])
    first = d + n * steps_per_attitude
    return min(first, fail) if fail >= k else first


@njit(cache=True)
def arrived(k: int, act: np.ndarray, steps_per_attitude: int) -> int:
    """The attitude update whose command the engines follow at step k (the first until the second arrives)."""
    return max(0, (k - int(act[DELAY_STEPS])) // steps_per_attitude)


@njit(cache=True)
def deliver(A: np.ndarray, l: int, k: int, command: np.ndarray, act: np.ndarray, directions: np.ndarray,
            arms: np.ndarray) -> None:
    """An event of lane l's engines at step k: the delivered commands (scaled; 0 once failed), the
    thrusts (the commands without a lag, at step 0 and for a failed engine; else the lag's state
    goes on) and the held wrench of those thrusts."""
    lagged = act[LAG_TAU] > 0.0 and k > 0
    for j in range(N_ENGINES):
        failed = j == act[ENGINE_OUT] and k >= act[FAIL_STEP]
        c = 0.0 if failed else act[THRUST_SCALE + j] * command[j]
        A[(ln.CMD + j) * W + l] = c
        A[(ln.THR + j) * W + l] = A[(ln.THR + j) * W + l] if lagged and not failed else c
    hold_wrench(A, l, directions, arms)


@njit(inline="always", error_model="numpy")
def lagged_wrenches(A: np.ndarray, n_lanes: int) -> None:
    """One dynamics step of every lane's first-order lag: each thrust toward its command, exactly, and
    the held wrench and total thrust of the thrusts' mean over the step. Engine by engine over the
    lanes, so that the loop over the lanes vectorises (a lane loop around a loop over the engines
    does not); each lane's sums keep the engines' order, so without a lag (factors 0) the thrusts
    are the commands and the wrench is the one ``hold_wrench`` sets, bit for bit."""
    for l in range(n_lanes):
        for row in (ln.FX, ln.FY, ln.FZ, ln.TX, ln.TY, ln.TZ, ln.THRUST):
            A[row * W + l] = 0.0
    for j in range(N_ENGINES):
        c_row, t_row = (ln.CMD + j) * W, (ln.THR + j) * W
        d_row, a_row = (ln.DIRECTION + 3 * j) * W, (ln.ARM + 3 * j) * W
        for l in range(n_lanes):
            c = A[c_row + l]
            gap = A[t_row + l] - c
            T = c + gap * A[ln.LAG_MEAN * W + l]
            A[t_row + l] = c + gap * A[ln.LAG_HOLD * W + l]
            A[ln.FX * W + l] += T * A[d_row + l]
            A[ln.FY * W + l] += T * A[d_row + W + l]
            A[ln.FZ * W + l] += T * A[d_row + 2 * W + l]
            A[ln.TX * W + l] += T * A[a_row + l]
            A[ln.TY * W + l] += T * A[a_row + W + l]
            A[ln.TZ * W + l] += T * A[a_row + 2 * W + l]
            A[ln.THRUST * W + l] += T


@njit(cache=True)
def engine_thrusts(A: np.ndarray, l: int, out: np.ndarray) -> np.ndarray:
    """Lane l's thrusts now (what a trace row records), copied into ``out``."""
    for j in range(N_ENGINES):
        out[j] = A[(ln.THR + j) * W + l]
    return out
