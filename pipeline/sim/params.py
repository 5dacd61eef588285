"""One fully resolved set of run parameters, with the defaults and the validity rules of the model
(docs/model.md).

The field names are the parameter names of a study spec (docs/spec.md, "The parameter tables"); each
field's metadata names the spec table it belongs to, so the spec reader takes
its schema from here and every rule lives in one place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

from pipeline.sim.codes import CONTROLLER_KINDS, TRAJECTORY_KINDS
from pipeline.vocabulary import ATTITUDE_AXES, ENGINES, INERTIA_AXES, MISALIGNMENT_AXES, POSITION_AXES

ENGINE_GEOMETRIES = ("msl", "custom")
NOISE_MODELS = ("measurement", "process")
ESTIMATORS = ("none", "kalman")
ALLOCATIONS = ("nominal", "aware")
VECTOR_FIELDS = ("inertia_kg_m2", "inertia_scale")  # the per-axis inertia (one draw for all axes unless per_axis)
MATRIX_FIELDS = ("engine_positions_m", "engine_directions")
ELEMENTS: dict[str, tuple[str, ...]] = {
    "inertia_kg_m2": INERTIA_AXES, "inertia_scale": INERTIA_AXES,
    "cg_offset_m": POSITION_AXES, "thrust_scale": ENGINES,
    "misalignment_deg": tuple(f"{e}_{a}" for e in ENGINES for a in MISALIGNMENT_AXES),
    "position_bias_m": POSITION_AXES, "velocity_bias_m_s": POSITION_AXES,
    "angle_bias_rad": ATTITUDE_AXES, "rate_bias_rad_s": ATTITUDE_AXES,
    "position_error_m": POSITION_AXES, "velocity_error_m_s": POSITION_AXES,
    "attitude_error_deg": ATTITUDE_AXES, "rate_error_deg_s": ATTITUDE_AXES,
    "wind_m_s": POSITION_AXES, "start_m": POSITION_AXES,
}
"""Every parameter given as a vector of numbers: the names of its elements, in order (a stored
column per element: ``{name}_{element}``). misalignment_deg is 8 rows of 2 angles, read row by row."""
CAMPAIGN_VECTORS = tuple(n for n in ELEMENTS if n not in VECTOR_FIELDS)
"""The campaign's vectors (docs/model.md, "Campaign dispersions"): a scalar dispersion draws each element."""


def _p(table: str, default: Any, doc: str) -> Any:
    """A parameter of spec table ``table`` with its default and a one-line meaning."""
    return field(default=default, metadata={"table": table, "doc": doc})


@dataclass(frozen=True)
class RunParams:
    """Everything that determines one run. Equal params give bit-identical results."""

    # [simulation]
    duration_s: float = _p("simulation", 100.0, "simulated time (s)")
    dynamics_hz: int = _p("simulation", 5000, "RK4 rate (Hz)")
    attitude_hz: int = _p("simulation", 10, "attitude loop rate (Hz)")
    position_hz: int = _p("simulation", 2, "position loop rate (Hz)")
    tilt_limit_deg: float = _p("simulation", 80.0, "tilt beyond which a run has diverged (deg)")
    error_limit_m: float = _p("simulation", 100.0, "position error beyond which a run has diverged (m)")
    # [vehicle]: the nominal vehicle the controllers are designed for
    mass_kg: float = _p("vehicle", 2000.0, "nominal mass (kg)")
    inertia_kg_m2: tuple[float, float, float] = _p("vehicle", (1500.0, 1500.0, 2250.0),
                                                   "nominal principal inertia (kg m^2)")
    thrust_min_n: float = _p("vehicle", 0.0, "engine thrust lower limit (N)")
    thrust_max_n: float = _p("vehicle", 3100.0, "engine thrust upper limit (N)")
    gravity_m_s2: float = _p("vehicle", 3.711, "gravity (m/s^2)")
    isp_s: float = _p("vehicle", 220.0, "specific impulse (s)")
    # [engines]
    engine_geometry: str = _p("engines", "msl", "msl (generated) or custom (positions/directions)")
    engine_radius_m: float = _p("engines", 1.6, "msl: radius of the engine ring (m)")
    engine_height_m: float = _p("engines", 0.4, "msl: height of the engines above the CoM (m)")
    engine_spread_deg: float = _p("engines", 10.0, "msl: half-spread of each pair (deg)")
    engine_cant_deg: float = _p("engines", 20.0, "msl: outward cant (deg)")
    engine_positions_m: tuple | None = _p("engines", None, "custom: 8 positions [x, y, z] (m)")
    engine_directions: tuple | None = _p("engines", None, "custom: 8 force directions [x, y, z]")
    # [plant]: the true vehicle relative to the nominal one
    mass_scale: float = _p("plant", 1.0, "true mass / nominal mass")
    inertia_scale: tuple[float, float, float] = _p("plant", (1.0, 1.0, 1.0),
                                                   "true inertia / nominal, per axis")
    cg_offset_m: tuple[float, float, float] = _p("plant", (0.0, 0.0, 0.0),
                                                 "true centre of mass - nominal, body axes (m)")
    thrust_scale: tuple[float, ...] = _p("plant", (1.0,) * 8, "delivered / commanded thrust, per engine")
    misalignment_deg: tuple[tuple[float, float], ...] = _p(
        "plant", ((0.0, 0.0),) * 8, "per engine: direction turned about body x, then body y (deg)")
    engine_out: int = _p("plant", -1, "engine that fails (0..7; -1 = none)")
    engine_out_s: float = _p("plant", 0.0, "time the engine fails (s)")
    actuator_tau_s: float = _p("plant", 0.0, "first-order lag of every engine (s; 0 = none)")
    actuator_delay_s: float = _p("plant", 0.0, "transport delay, attitude update to engines (s)")
    fuel_depletion: bool = _p("plant", False, "the true mass falls with the fuel burnt")
    # [trajectory]
    trajectory: str = _p("trajectory", "circle", "circle, hover or descent")
    radius_m: float = _p("trajectory", 10.0, "circle radius (m)")
    period_s: float = _p("trajectory", 30.0, "circle period (s)")
    altitude_m: float = _p("trajectory", 20.0, "altitude (m)")
    start_m: tuple[float, float, float] = _p("trajectory", (20.0, 0.0, 30.0),
                                             "descent: start x, y and altitude, at rest and level (m)")
    approach_s: float = _p("trajectory", 40.0, "descent: time T1 of the quintic approach (s)")
    terminal_altitude_m: float = _p("trajectory", 6.0, "descent: altitude h1 at the end of the approach (m)")
    touchdown_speed_m_s: float = _p("trajectory", 0.75, "descent: rate v_td of the final descent (m/s)")
    leg_height_m: float = _p("trajectory", 1.2, "descent: centre of mass above the ground at touchdown (m)")
    landing_radius_m: float = _p("trajectory", 2.0, "descent: radius about the target for P(within) (m)")
    # [controller]
    controller: str = _p("controller", "weighted_geometric", "linear, geometric or weighted_geometric")
    weight: float = _p("controller", 7.0, "weighted geometric: weight w of the measured angles")
    kp_xy: float = _p("controller", 0.16, "lateral position gain (1/s^2)")
    kd_xy: float = _p("controller", 0.72, "lateral velocity gain (1/s)")
    kp_z: float = _p("controller", 0.64, "vertical position gain (1/s^2)")
    kd_z: float = _p("controller", 1.44, "vertical velocity gain (1/s)")
    kp_att: float = _p("controller", 4.0, "roll/pitch angle gain (1/s^2)")
    kd_att: float = _p("controller", 3.6, "roll/pitch rate gain (1/s)")
    kp_yaw: float = _p("controller", 1.0, "yaw angle gain (1/s^2)")
    kd_yaw: float = _p("controller", 2.0, "yaw rate gain (1/s)")
    ki_xy: float = _p("controller", 0.0, "lateral integral gain (1/s^3; 0 = the paper's PD)")
    ki_z: float = _p("controller", 0.0, "vertical integral gain (1/s^3; 0 = the paper's PD)")
    allocation: str = _p("controller", "nominal",
                         "after an engine-out: nominal (eight engines) or aware (the seven left)")
    i_limit_m_s2: float = _p("controller", 1.0, "anti-windup: |ki * integral| at most this (m/s^2)")
    estimator: str = _p("controller", "none", "none (raw measurement) or kalman (a filter per axis)")
    kalman_accel_m_s2: float = _p("controller", 0.1, "kalman: sigma of the unmodelled acceleration (m/s^2)")
    kalman_ang_accel_rad_s2: float = _p("controller", 0.1,
                                        "kalman: sigma of the unmodelled angular acceleration (rad/s^2)")
    # [noise]
    noise_model: str = _p("noise", "measurement", "measurement (sensors) or process (the flown state)")
    sensor_snr_db: float = _p("noise", math.inf, "SNR of the measured state (dB, inf = none)")
    thruster_snr_db: float = _p("noise", math.inf, "SNR of the thrusters (dB, inf = none)")
    position_sigma_m: float | None = _p("noise", None, "absolute position noise (m), overrides SNR")
    velocity_sigma_m_s: float | None = _p("noise", None, "absolute velocity noise (m/s)")
    angle_sigma_rad: float | None = _p("noise", None, "absolute Euler angle noise (rad)")
    rate_sigma_rad_s: float | None = _p("noise", None, "absolute body rate noise (rad/s)")
    thrust_sigma_n: float | None = _p("noise", None, "absolute thrust noise per engine (N)")
    position_bias_m: tuple[float, float, float] = _p("noise", (0.0, 0.0, 0.0), "position sensor bias (m)")
    velocity_bias_m_s: tuple[float, float, float] = _p("noise", (0.0, 0.0, 0.0), "velocity sensor bias (m/s)")
    angle_bias_rad: tuple[float, float, float] = _p("noise", (0.0, 0.0, 0.0),
                                                    "Euler angle sensor bias, roll pitch yaw (rad)")
    rate_bias_rad_s: tuple[float, float, float] = _p("noise", (0.0, 0.0, 0.0), "body rate sensor bias (rad/s)")
    sensor_latency_s: float = _p("noise", 0.0, "an update reads the state this much earlier (s)")
    # [initial]: the start state is the trajectory's start plus these
    position_error_m: tuple[float, float, float] = _p("initial", (0.0, 0.0, 0.0), "initial position error (m)")
    velocity_error_m_s: tuple[float, float, float] = _p("initial", (0.0, 0.0, 0.0),
                                                        "initial velocity error (m/s)")
    attitude_error_deg: tuple[float, float, float] = _p("initial", (0.0, 0.0, 0.0),
                                                        "initial attitude error, ZXY roll pitch yaw (deg)")
    rate_error_deg_s: tuple[float, float, float] = _p("initial", (0.0, 0.0, 0.0),
                                                      "initial body rate error (deg/s)")
    # [environment]: drag acts only in moving air (a wind or a gust), so still air is the paper's vehicle
    wind_m_s: tuple[float, float, float] = _p("environment", (0.0, 0.0, 0.0), "constant wind, inertial (m/s)")
    gust_sigma_m_s: float = _p("environment", 0.0, "Gauss-Markov gust sigma per axis (m/s)")
    gust_tau_s: float = _p("environment", 2.0, "Gauss-Markov gust correlation time (s)")
    air_density_kg_m3: float = _p("environment", 0.020, "air density (kg/m^3; Mars surface)")
    drag_area_m2: float = _p("environment", 10.0, "drag coefficient times area, C_d A (m^2)")
    # identity
    seed: int = field(default=0, metadata={"table": None, "doc": "seed of the run's noise"})

    def __post_init__(self) -> None:
        for name in ELEMENTS:
            object.__setattr__(self, name, as_vector(name, getattr(self, name)))
        for name in MATRIX_FIELDS:
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, tuple(tuple(float(v) for v in row) for row in value))
        problems = validate(self)
        if problems:
            raise ParamError(*problems[0])

    @property
    def noise_free(self) -> bool:
        """True when no noise group has a sigma (SNR inf and no absolute sigma, or a sigma of 0)."""
        groups = ((self.position_sigma_m, self.sensor_snr_db), (self.velocity_sigma_m_s, self.sensor_snr_db),
                  (self.angle_sigma_rad, self.sensor_snr_db), (self.rate_sigma_rad_s, self.sensor_snr_db),
                  (self.thrust_sigma_n, self.thruster_snr_db))
        return all(sigma == 0.0 if sigma is not None else math.isinf(snr) for sigma, snr in groups)

    def identity(self, seed: bool = True) -> dict[str, Any]:
        """The fields that differ from their defaults (and the seed): what run and case ids hash,
        so that a new parameter added at its default changes no stored id."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if (f.name == "seed" and seed) or (f.name != "seed" and getattr(self, f.name) != f.default)}

    def replace(self, **changes: Any) -> RunParams:
        """A copy with some fields changed (validated again)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(changes)
        return RunParams(**values)


def as_vector(name: str, value: Any) -> Any:
    """A vector parameter as its tuple of floats (a scalar gives every element; misalignment_deg
    stays 8 rows of 2); a value of the wrong shape is kept for ``validate`` to name."""
    n = len(ELEMENTS[name])
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        flat = (float(value),) * n
    else:
        try:
            flat = tuple(float(v) for row in value for v in (row if isinstance(row, (tuple, list)) else (row,)))
        except (TypeError, ValueError):
            return value
        if len(flat) != n or (name == "misalignment_deg" and not all(
                isinstance(r, (tuple, list)) and len(r) == 2 for r in value)):
            return value
    return tuple(zip(flat[0::2], flat[1::2])) if name == "misalignment_deg" else flat


def elements(name: str, value: Any) -> tuple[float, ...]:
    """The numbers of a vector parameter's value, in the order of ``ELEMENTS[name]``."""
    return tuple(v for row in value for v in row) if name == "misalignment_deg" else tuple(value)


def from_elements(name: str, values: tuple[float, ...]) -> tuple:
    """A vector parameter's value from its numbers in ``ELEMENTS[name]`` order: the inverse of
    ``elements`` (misalignment_deg as 8 rows of 2)."""
    return tuple(zip(values[0::2], values[1::2])) if name == "misalignment_deg" else tuple(values)


def stored_columns(name: str) -> tuple[str, ...]:
    """The store columns of a parameter: ``{name}_{element}`` per element of a vector, else its name."""
    return tuple(f"{name}_{e}" for e in ELEMENTS[name]) if name in ELEMENTS else (name,)


class ParamError(ValueError):
    """A parameter value that no run can use; ``name`` is the parameter at fault."""

    def __init__(self, name: str, message: str) -> None:
        super().__init__(f"{name}: {message}")
        self.name = name
        self.message = message


PARAM_DEFAULTS = {f.name: f.default for f in fields(RunParams)}


def parameter_fields() -> dict[str, Any]:
    """The spec parameters (every field but the seed), by name."""
    return {f.name: f for f in fields(RunParams) if f.metadata["table"] is not None}


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and not math.isnan(x) and not math.isinf(x)


def nominal_touchdown_s(p: RunParams) -> float:
    """When the reference reaches the leg height: T1 + (h1 - leg_height_m) / v_td (docs/model.md)."""
    return p.approach_s + (p.terminal_altitude_m - p.leg_height_m) / p.touchdown_speed_m_s


def descent_problems(p: RunParams) -> list[tuple[str, str]]:
    """What makes a descent of valid numbers unable to land: legs taller than the start, a final
    descent that starts below the legs, a flight that ends before the reference reaches the ground."""
    start_z = p.start_m[2]
    if p.leg_height_m >= start_z:
        return [("leg_height_m", f"must be below the start altitude start_m z = {start_z:g}, got {p.leg_height_m:g}")]
    if p.terminal_altitude_m < p.leg_height_m:
        return [("terminal_altitude_m", f"must be at least leg_height_m = {p.leg_height_m:g} (the final descent "
                                        f"starts above the ground), got {p.terminal_altitude_m:g}")]
    reach = nominal_touchdown_s(p)
    if p.duration_s < reach * (1.0 - 1e-12):
        return [("duration_s", f"is {p.duration_s:g} s, shorter than the nominal touchdown at {reach:g} s "
                               "(approach_s + (terminal_altitude_m - leg_height_m) / touchdown_speed_m_s)")]
    return []


def validate(p: RunParams) -> list[tuple[str, str]]:
    """Every (parameter, problem) that makes ``p`` unusable; empty when it is valid."""
    problems: list[tuple[str, str]] = []

    def need(ok: bool, name: str, message: str) -> None:
        if not ok:
            problems.append((name, message))

    positive = ("duration_s", "mass_kg", "thrust_max_n", "gravity_m_s2", "isp_s", "engine_radius_m",
                "mass_scale", "period_s", "radius_m", "tilt_limit_deg", "error_limit_m", "i_limit_m_s2",
                "kalman_accel_m_s2", "kalman_ang_accel_rad_s2", "approach_s", "touchdown_speed_m_s",
                "leg_height_m", "landing_radius_m")
    for name in positive:
        value = getattr(p, name)
        need(_finite(value) and value > 0, name, f"must be a finite number > 0, got {value!r}")
    for name in ("inertia_kg_m2", "inertia_scale"):
        value = getattr(p, name)
        need(len(value) == 3 and all(_finite(v) and v > 0 for v in value), name,
             f"must be 3 finite numbers > 0, got {list(value)!r}")
    for name in CAMPAIGN_VECTORS:
        value, n = getattr(p, name), len(ELEMENTS[name])
        shape = "8 rows of 2 angles" if name == "misalignment_deg" else f"{n} numbers (or one for all)"
        ok = isinstance(value, tuple) and len(value) == (8 if name == "misalignment_deg" else n)
        need(ok and all(_finite(v) for v in elements(name, value)), name, f"must be {shape}, finite, got {value!r}")
    need(all(_finite(v) and v >= 0 for v in p.thrust_scale) if isinstance(p.thrust_scale, tuple) else True,
         "thrust_scale", f"must be >= 0 per engine, got {p.thrust_scale!r}")
    if isinstance(p.misalignment_deg, tuple) and all(isinstance(r, tuple) for r in p.misalignment_deg):
        need(all(abs(v) < 90 for v in elements("misalignment_deg", p.misalignment_deg)), "misalignment_deg",
             "angles must be below 90 deg")
    need(isinstance(p.engine_out, int) and not isinstance(p.engine_out, bool) and -1 <= p.engine_out <= 7,
         "engine_out", f"must be an engine index 0..7, or -1 for none, got {p.engine_out!r}")
    for name in ("engine_out_s", "actuator_tau_s", "actuator_delay_s", "sensor_latency_s", "gust_sigma_m_s",
                 "air_density_kg_m3", "drag_area_m2"):
        value = getattr(p, name)
        need(_finite(value) and value >= 0, name, f"must be a finite number >= 0, got {value!r}")
    still = isinstance(p.wind_m_s, tuple) and all(w == 0.0 for w in p.wind_m_s) and p.gust_sigma_m_s == 0.0
    for name in ("air_density_kg_m3", "drag_area_m2"):
        need(not still or getattr(p, name) == PARAM_DEFAULTS[name], name,
             "acts only through drag, which the vehicle feels only in moving air: set wind_m_s or "
             "gust_sigma_m_s too (in still air the run is the paper's vehicle, without drag)")
    need(_finite(p.gust_tau_s) and p.gust_tau_s > 0, "gust_tau_s", f"must be a finite number > 0, got {p.gust_tau_s!r}")
    need(isinstance(p.fuel_depletion, bool), "fuel_depletion", f"must be true or false, got {p.fuel_depletion!r}")
    need(p.allocation in ALLOCATIONS, "allocation",
         f"must be one of {', '.join(ALLOCATIONS)}, got {p.allocation!r}")
    if not problems:
        true_j = [a * b for a, b in zip(p.inertia_kg_m2, p.inertia_scale)]
        for name, j in (("inertia_kg_m2", p.inertia_kg_m2), ("inertia_scale", true_j)):
            need(all(j[i] + j[(i + 1) % 3] >= j[(i + 2) % 3] for i in range(3)), name,
                 f"gives principal inertia {[round(v, 3) for v in j]} that breaks the triangle "
                 "inequality (each moment must be at most the sum of the other two)")
    for name in ("dynamics_hz", "attitude_hz", "position_hz"):
        value = getattr(p, name)
        need(isinstance(value, int) and value > 0, name, f"must be a whole number > 0, got {value!r}")
    if not problems:
        need(p.dynamics_hz % p.attitude_hz == 0, "attitude_hz",
             f"must divide dynamics_hz = {p.dynamics_hz}, got {p.attitude_hz}")
        need(p.attitude_hz % p.position_hz == 0, "position_hz",
             f"must divide attitude_hz = {p.attitude_hz} (position updates fall on attitude "
             f"updates), got {p.position_hz}")
        need(round(p.duration_s * p.dynamics_hz) >= 1, "duration_s", "is shorter than one step")
    for name in ("thrust_min_n", "altitude_m", "engine_height_m", "engine_spread_deg", "engine_cant_deg"):
        value = getattr(p, name)
        need(_finite(value), name, f"must be a finite number, got {value!r}")
    need(_finite(p.thrust_min_n) and p.thrust_min_n >= 0, "thrust_min_n", "must be >= 0")
    if _finite(p.thrust_min_n) and _finite(p.thrust_max_n):
        need(p.thrust_min_n < p.thrust_max_n, "thrust_min_n",
             f"must be below thrust_max_n = {p.thrust_max_n}, got {p.thrust_min_n}")
    need(_finite(p.altitude_m) and p.altitude_m > 0, "altitude_m", "must be > 0 (the ground is z = 0)")
    need(_finite(p.terminal_altitude_m), "terminal_altitude_m",
         f"must be a finite number, got {p.terminal_altitude_m!r}")
    if p.trajectory == "descent" and not problems:
        problems += descent_problems(p)
    need(p.tilt_limit_deg < 180 if _finite(p.tilt_limit_deg) else True, "tilt_limit_deg", "must be < 180")
    for name in ("weight", "kp_xy", "kd_xy", "kp_z", "kd_z", "kp_att", "kd_att", "kp_yaw", "kd_yaw", "ki_xy", "ki_z"):
        value = getattr(p, name)
        need(_finite(value) and value >= 0, name, f"must be a finite number >= 0, got {value!r}")
    for name in ("sensor_snr_db", "thruster_snr_db"):
        value = getattr(p, name)
        need(isinstance(value, (int, float)) and not math.isnan(value) and value != -math.inf, name,
             f"must be a number of dB or inf (no noise), got {value!r}")
    for name in ("position_sigma_m", "velocity_sigma_m_s", "angle_sigma_rad", "rate_sigma_rad_s",
                 "thrust_sigma_n"):
        value = getattr(p, name)
        need(value is None or (_finite(value) and value >= 0), name,
             f"must be a finite number >= 0, got {value!r}")
    need(p.controller in CONTROLLER_KINDS, "controller",
         f"must be one of {', '.join(CONTROLLER_KINDS)}, got {p.controller!r}")
    need(p.trajectory in TRAJECTORY_KINDS, "trajectory",
         f"must be one of {', '.join(TRAJECTORY_KINDS)}, got {p.trajectory!r}")
    need(p.noise_model in NOISE_MODELS, "noise_model",
         f"must be one of {', '.join(NOISE_MODELS)}, got {p.noise_model!r}")
    need(p.estimator in ESTIMATORS, "estimator",
         f"must be one of {', '.join(ESTIMATORS)}, got {p.estimator!r}")
    need(p.engine_geometry in ENGINE_GEOMETRIES, "engine_geometry",
         f"must be one of {', '.join(ENGINE_GEOMETRIES)}, got {p.engine_geometry!r}")
    if p.engine_geometry == "custom":
        for name in MATRIX_FIELDS:
            value = getattr(p, name)
            need(value is not None and len(value) == 8 and all(len(r) == 3 for r in value), name,
                 "must be 8 rows of [x, y, z] with engine_geometry = \"custom\"")
    need(isinstance(p.seed, int) and p.seed >= 0, "seed", f"must be a whole number >= 0, got {p.seed!r}")
    return problems
