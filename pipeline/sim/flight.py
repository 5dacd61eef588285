"""The simulator's entry points (flight of runs): ``RunParams`` in, ``RunResult`` out, one run or a batch side by side."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pipeline.sim.codes import (CONTROLLER_KINDS, DIVERGENCE_CAUSES, NO_TOUCHDOWN, NO_TOUCHDOWN_CAUSE, STATUS_OK,
                                TOUCHED, TRACE_COLUMNS, TRAJECTORY_KINDS)
from pipeline.sim.engines import N_ENGINES, EngineSet, aware_pinv, flown_geometry, msl_engines
from pipeline.sim.kernel import fly
from pipeline.sim.lanes import W
from pipeline.sim.layouts import (ACTUATOR_SIZE, AIR_SIZE, DELAY_STEPS, DRAG_K, ENGINE_OUT, ESTIMATOR_ON, ESTIMATOR_SIZE,
                                  FAIL_STEP, FUEL_ON, GUST_A, GUST_SIGMA, LAG_TAU, MEASUREMENT_SIZE, N_SENSOR_GROUPS,
                                  PROCESS_ABSOLUTE, PROCESS_GROUPS, PROCESS_ON, PROCESS_RELATIVE, PROCESS_SIZE, Q_ACCEL,
                                  Q_ANGULAR, STATUS_CODE, THRUST_SCALE, TRACE_SIZE, WIND, Batch, Body, Gains, Limits,
                                  Timing)
from pipeline.sim.params import ParamError, RunParams
from pipeline.vocabulary import KERNEL_OUTPUTS

if TYPE_CHECKING:
    import pandas as pd

G0 = 9.80665  # standard gravity for the rocket equation (m/s^2)


@dataclass(frozen=True)
class RunResult:
    """The outputs of one run (docs/model.md, "Outputs of one run")."""

    status: str  # "ok", "diverged" or (a descent that did not land) "no_touchdown"
    cause: str  # why it diverged or did not land; "" when ok
    metrics: dict[str, float]  # mse_x ... final_err_m, t_end_s
    trace: pd.DataFrame | None  # decimated time series, when asked for


def engine_set(p: RunParams) -> EngineSet:
    """The engines of a run: the generated `msl` geometry or the custom rows."""
    if p.engine_geometry == "custom":
        return EngineSet(np.array(p.engine_positions_m), np.array(p.engine_directions))
    return msl_engines(p.engine_radius_m, p.engine_height_m, p.engine_spread_deg, p.engine_cant_deg)


def nominal_body(p: RunParams) -> Body:
    """The model the controllers are designed with."""
    return Body(float(p.mass_kg), *map(float, p.inertia_kg_m2), float(p.gravity_m_s2))


def true_body(p: RunParams) -> Body:
    """The plant actually flown: nominal mass and inertia times their scales."""
    j = [float(a * b) for a, b in zip(p.inertia_kg_m2, p.inertia_scale)]
    return Body(float(p.mass_kg * p.mass_scale), *j, float(p.gravity_m_s2))


def gains(p: RunParams) -> Gains:
    """The controller gains of a run."""
    return Gains(*(float(getattr(p, {"i_limit": "i_limit_m_s2"}.get(f, f))) for f in Gains._fields))


def noise_levels(p: RunParams) -> tuple[np.ndarray, np.ndarray]:
    """Relative (10^(-SNR/20)) and absolute (-1 = unset) sigma of the noise groups (``NOISE_GROUPS``)."""
    def rel(snr: float) -> float:
        return 0.0 if math.isinf(snr) else 10.0 ** (-snr / 20.0)

    relative = np.array([rel(p.sensor_snr_db)] * N_SENSOR_GROUPS + [rel(p.thruster_snr_db)])
    absolute = np.array([-1.0 if s is None else float(s) for s in (
        p.position_sigma_m, p.velocity_sigma_m_s, p.angle_sigma_rad, p.rate_sigma_rad_s,
        p.thrust_sigma_n)])
    return relative, absolute


def timing(p: RunParams, trace_hz: float) -> Timing:
    """Step counts of the cascade; trace_hz = 0 keeps no trace."""
    steps_per_trace = 0
    if trace_hz:
        if trace_hz < 0 or p.dynamics_hz % trace_hz:
            raise ParamError("trace_hz", f"must divide dynamics_hz = {p.dynamics_hz}, got {trace_hz}")
        steps_per_trace = int(p.dynamics_hz // trace_hz)
    return Timing(int(round(p.duration_s * p.dynamics_hz)), p.dynamics_hz // p.attitude_hz,
                  p.dynamics_hz // p.position_hz, steps_per_trace, 1.0 / p.dynamics_hz)


def prepare(p: RunParams, t: Timing) -> dict[str, np.ndarray]:
    """One run's row of each ``Batch`` field, and its generator. Noise comes from
    ``numpy.random.default_rng(p.seed)``, drawn up front in two blocks: the sensor standard normals
    of every attitude update (updates x 12), then the thrusters' (updates x 8); then, for process
    noise, the kernel draws 9 normals per step from the same generator, a block per update, and
    then, for a gust, 3 normals per update."""
    engines = engine_set(p)
    pinv = engines.allocation_pinv()  # the controllers' nominal allocation; the flown geometry apart
    directions, arms = flown_geometry(engines, np.array(p.cg_offset_m), np.array(p.misalignment_deg))
    n_updates = -(-t.n_steps // t.steps_per_attitude)
    rng = np.random.default_rng(p.seed)
    relative, absolute = noise_levels(p)
    process = np.zeros(PROCESS_SIZE)
    if p.noise_model == "process":  # the flown state is perturbed; the controllers measure it exactly
        groups = list(PROCESS_GROUPS)  # position, velocity, body rate
        levels, sigmas = slice(PROCESS_RELATIVE, PROCESS_ABSOLUTE), slice(PROCESS_ABSOLUTE, PROCESS_SIZE)
        process[levels], process[sigmas] = relative[groups], absolute[groups]
        process[PROCESS_ON] = float(any(process[levels] > 0) or any(process[sigmas] > 0))
        relative[:N_SENSOR_GROUPS], absolute[:N_SENSOR_GROUPS] = 0.0, -1.0
    return dict(
        controller=CONTROLLER_KINDS[p.controller], trajectory=TRAJECTORY_KINDS[p.trajectory],
        trajectory_params=np.array([p.radius_m, p.period_s, p.altitude_m, *p.start_m, p.approach_s,  # TRAJECTORY_PARAMS
                                    p.terminal_altitude_m, p.touchdown_speed_m_s, p.leg_height_m], dtype=float),
        plant=np.array(true_body(p)), model=np.array(nominal_body(p)), gains=np.array(gains(p)),
        limits=np.array(Limits(thrust_min=p.thrust_min_n, thrust_max=p.thrust_max_n,
                               cos_tilt_limit=math.cos(math.radians(p.tilt_limit_deg)),
                               error_limit=p.error_limit_m, exhaust_velocity=p.isp_s * G0), dtype=float),
        pinv=pinv, directions=directions, arms=arms,
        noise_relative=relative, noise_absolute=absolute,
        sensor_z=rng.standard_normal((n_updates, MEASUREMENT_SIZE)),
        thrust_z=rng.standard_normal((n_updates, N_ENGINES)),
        process=process, rng=rng, estimator=estimator_row(p),
        pinv_out=aware_pinv(engines, p.engine_out) if p.allocation == "aware" and p.engine_out >= 0 else pinv,
        actuators=actuator_row(p, t),
        sensor_bias=np.array(p.position_bias_m + p.velocity_bias_m_s + p.angle_bias_rad + p.rate_bias_rad_s),
        latency_steps=np.int64(round(p.sensor_latency_s * p.dynamics_hz)),
        initial=np.array(p.position_error_m + p.velocity_error_m_s
                         + tuple(math.radians(a) for a in p.attitude_error_deg + p.rate_error_deg_s)),
        air=air_row(p, t))


def actuator_row(p: RunParams, t: Timing) -> np.ndarray:
    """A run's row of ``Batch.actuators``: thrust scales, the failed engine and its step (the run's
    step count when none fails), the delay in dynamics steps (nearest), the lag and fuel depletion."""
    row = np.zeros(ACTUATOR_SIZE)
    row[THRUST_SCALE:THRUST_SCALE + N_ENGINES] = p.thrust_scale
    row[ENGINE_OUT] = p.engine_out
    row[FAIL_STEP] = min(round(p.engine_out_s * p.dynamics_hz), t.n_steps) if p.engine_out >= 0 else t.n_steps
    row[DELAY_STEPS] = round(p.actuator_delay_s * p.dynamics_hz)
    row[LAG_TAU] = p.actuator_tau_s
    row[FUEL_ON] = float(p.fuel_depletion)
    return row


def air_row(p: RunParams, t: Timing) -> np.ndarray:
    """A run's row of ``Batch.air``: the wind, the gust's sigma and factor exp(-h / tau) over an
    attitude period h (``gusts.py``), and 1/2 rho C_d A, which stays 0 unless the air moves (a wind
    or a gust): still air is the paper's vehicle."""
    row = np.zeros(AIR_SIZE)
    row[WIND:WIND + 3] = p.wind_m_s
    row[GUST_SIGMA] = p.gust_sigma_m_s
    row[GUST_A] = math.exp(-t.steps_per_attitude * t.dt / p.gust_tau_s)
    if any(w != 0.0 for w in p.wind_m_s) or p.gust_sigma_m_s > 0.0:
        row[DRAG_K] = 0.5 * p.air_density_kg_m3 * p.drag_area_m2
    return row


def estimator_row(p: RunParams) -> np.ndarray:
    """A run's row of ``Batch.estimator``: the Kalman filter on (1/0) and its process noise."""
    row = np.zeros(ESTIMATOR_SIZE)
    row[ESTIMATOR_ON] = float(p.estimator == "kalman")
    row[Q_ACCEL], row[Q_ANGULAR] = p.kalman_accel_m_s2, p.kalman_ang_accel_rad_s2
    return row


def fly_prepared(t: Timing, lanes: list[dict[str, np.ndarray]]) -> list[RunResult]:
    """Fly prepared runs of timing ``t`` side by side, W at a time."""
    results: list[RunResult] = []
    for first in range(0, len(lanes), W):
        group = lanes[first:first + W]
        batch = Batch(**{f: np.ascontiguousarray(np.array([g[f] for g in group])) for f in Batch._fields})
        n_trace_max = -(-t.n_steps // t.steps_per_trace) if t.steps_per_trace else 0
        trace = np.empty((len(group), n_trace_max, TRACE_SIZE))
        rngs = tuple(g["rng"] for g in group) + tuple(np.random.default_rng(0) for _ in range(W - len(group)))
        metrics, n_trace = fly(t, batch, trace, rngs)  # always W generators: one compiled signature
        results += [result(metrics[i], trace[i, :n_trace[i]] if t.steps_per_trace else None)
                    for i in range(len(group))]
    return results


def simulate_batch(params: list[RunParams], trace_hz: float = 0.0) -> list[RunResult]:
    """Fly runs of one timing (dynamics, loop and trace rates, duration) side by side, W at a time;
    each run's result is bit for bit the one it gets flown alone."""
    t = timing(params[0], trace_hz)
    if any(timing(p, trace_hz) != t for p in params):
        raise ValueError("simulate_batch: the runs of a batch must share their timing")
    return fly_prepared(t, [prepare(p, t) for p in params])


def result(metrics: np.ndarray, trace: np.ndarray | None) -> RunResult:
    """A RunResult of one lane's outputs (``KERNEL_OUTPUTS``) and trace rows."""
    values = dict(zip(KERNEL_OUTPUTS, (float(v) for v in metrics)))
    code = int(values.pop(KERNEL_OUTPUTS[STATUS_CODE]))
    if trace is not None:
        import pandas as pd  # only for a kept trace: a worker that keeps none starts faster
    return RunResult(
        status="ok" if code in (STATUS_OK, TOUCHED) else "no_touchdown" if code == NO_TOUCHDOWN else "diverged",
        cause=NO_TOUCHDOWN_CAUSE if code == NO_TOUCHDOWN else DIVERGENCE_CAUSES.get(code, ""),
        metrics=values,
        trace=pd.DataFrame(trace, columns=list(TRACE_COLUMNS)) if trace is not None else None,
    )


def simulate(p: RunParams, trace_hz: float = 0.0) -> RunResult:
    """Fly one run (a batch of one)."""
    return simulate_batch([p], trace_hz)[0]
