"""The named layouts of what the kernel reads and writes, each defined once.

A batch (``Batch``) is a tuple of arrays, one row (or block) per run; the
position of each number in a row is named here, beside the tuple whose order
it follows (``Body``, ``Gains``, ``Limits``), and so are the kernel's outputs:
the slots of a lane's metrics (``pipeline.vocabulary.KERNEL_OUTPUTS``) and of a
trace row (``codes.TRACE_COLUMNS``). Plain integers at module level: numba
freezes a module's globals into compile-time constants, so ``row[MASS]`` costs
what ``row[0]`` did; ``as_body``, ``as_gains`` and ``as_limits`` read a row as its tuple. tests/test_layouts.py checks that every name indexes what it
names. The per-step table of a batch (states, held wrench, running metrics) is
laid out in ``pipeline/sim/lanes.py``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from pipeline.sim.codes import TRACE_COLUMNS
from pipeline.vocabulary import KERNEL_OUTPUTS


class Timing(NamedTuple):
    """Step counts of one run: total, per attitude update, per position update, per trace row."""

    n_steps: int
    steps_per_attitude: int
    steps_per_position: int
    steps_per_trace: int  # 0: no trace
    dt: float


class Body(NamedTuple):
    """Mass properties of a vehicle: the true plant or the controllers' nominal model."""

    mass: float
    jxx: float
    jyy: float
    jzz: float
    gravity: float


class Gains(NamedTuple):
    """Controller gains (attitude gains normalised by inertia), the weighting w and integral action."""

    kp_xy: float
    kd_xy: float
    kp_z: float
    kd_z: float
    kp_att: float
    kd_att: float
    kp_yaw: float
    kd_yaw: float
    weight: float
    ki_xy: float
    ki_z: float
    i_limit: float  # |ki * integral| at most this (m/s^2)


class Limits(NamedTuple):
    """Thrust limits, divergence thresholds and the engines' exhaust velocity Isp g0."""

    thrust_min: float
    thrust_max: float
    cos_tilt_limit: float
    error_limit: float
    exhaust_velocity: float


# a row of Batch.plant and Batch.model: the Body's fields, in its order
MASS = Body._fields.index("mass")
JXX = Body._fields.index("jxx")
JYY = Body._fields.index("jyy")
JZZ = Body._fields.index("jzz")
GRAVITY = Body._fields.index("gravity")
BODY_SIZE = len(Body._fields)

# a row of Batch.gains: the Gains' fields, in its order
KP_XY = Gains._fields.index("kp_xy")
KD_XY = Gains._fields.index("kd_xy")
KP_Z = Gains._fields.index("kp_z")
KD_Z = Gains._fields.index("kd_z")
KP_ATT = Gains._fields.index("kp_att")
KD_ATT = Gains._fields.index("kd_att")
KP_YAW = Gains._fields.index("kp_yaw")
KD_YAW = Gains._fields.index("kd_yaw")
WEIGHT = Gains._fields.index("weight")
KI_XY = Gains._fields.index("ki_xy")
KI_Z = Gains._fields.index("ki_z")
I_LIMIT = Gains._fields.index("i_limit")
GAINS_SIZE = len(Gains._fields)

# a row of Batch.limits: the Limits' fields, in its order
THRUST_MIN = Limits._fields.index("thrust_min")
THRUST_MAX = Limits._fields.index("thrust_max")
COS_TILT_LIMIT = Limits._fields.index("cos_tilt_limit")
ERROR_LIMIT = Limits._fields.index("error_limit")
EXHAUST_VELOCITY = Limits._fields.index("exhaust_velocity")
LIMITS_SIZE = len(Limits._fields)

@njit(cache=True)
def as_body(row: np.ndarray) -> Body:
    """A row of ``Batch.plant`` or ``Batch.model`` as its Body."""
    return Body(row[MASS], row[JXX], row[JYY], row[JZZ], row[GRAVITY])


@njit(cache=True)
def as_gains(row: np.ndarray) -> Gains:
    """A row of ``Batch.gains`` as its Gains."""
    return Gains(row[KP_XY], row[KD_XY], row[KP_Z], row[KD_Z], row[KP_ATT], row[KD_ATT], row[KP_YAW],
                 row[KD_YAW], row[WEIGHT], row[KI_XY], row[KI_Z], row[I_LIMIT])


@njit(cache=True)
def as_limits(row: np.ndarray) -> Limits:
    """A row of ``Batch.limits`` as its Limits."""
    return Limits(row[THRUST_MIN], row[THRUST_MAX], row[COS_TILT_LIMIT], row[ERROR_LIMIT],
                  row[EXHAUST_VELOCITY])


# a row of Batch.trajectory_params: the circle's (radius, period, altitude), then the descent's start
# (x, y, altitude), approach time, terminal altitude, touchdown speed and leg height
TRAJECTORY_PARAMS = ("radius", "period", "altitude", "start_x", "start_y", "start_z", "approach",
                     "terminal_altitude", "touchdown_speed", "leg_height")
RADIUS, PERIOD, ALTITUDE = range(3)
START = TRAJECTORY_PARAMS.index("start_x")  # x, y, z
APPROACH = TRAJECTORY_PARAMS.index("approach")
TERMINAL_ALTITUDE = TRAJECTORY_PARAMS.index("terminal_altitude")
TOUCHDOWN_SPEED = TRAJECTORY_PARAMS.index("touchdown_speed")
LEG_HEIGHT = TRAJECTORY_PARAMS.index("leg_height")

# the measurement vector (docs/model.md, "Measurement noise"): four sensor groups of three measured elements
SENSOR_GROUPS = ("position", "velocity", "angles", "rates")  # angles: ZXY Euler; rates: body
GROUP_SIZE = 3
MEASURED_POSITION, MEASURED_VELOCITY, MEASURED_ANGLES, MEASURED_RATES = (GROUP_SIZE * g for g in
                                                                         range(len(SENSOR_GROUPS)))
MEASUREMENT_SIZE = GROUP_SIZE * len(SENSOR_GROUPS)

# the reference a trajectory writes: desired position, velocity and acceleration (3 each), then yaw
DESIRED_POSITION, DESIRED_VELOCITY, DESIRED_ACCELERATION, DESIRED_YAW = 0, 3, 6, 9
REFERENCE_SIZE = 10

# a row of Batch.noise_relative and Batch.noise_absolute: the sensor groups, then the thrusters
NOISE_GROUPS = SENSOR_GROUPS + ("thrusters",)
POSITION_NOISE, VELOCITY_NOISE, ANGLE_NOISE, RATE_NOISE, THRUST_NOISE = range(len(NOISE_GROUPS))
N_SENSOR_GROUPS = len(SENSOR_GROUPS)

# a row of Batch.process (docs/model.md, "Process noise"): on (1/0), then the relative level and the
# absolute sigma (-1: unset) of the groups that process noise perturbs
PROCESS_GROUPS = (POSITION_NOISE, VELOCITY_NOISE, RATE_NOISE)
PROCESS_ON = 0
PROCESS_RELATIVE = 1
PROCESS_ABSOLUTE = PROCESS_RELATIVE + len(PROCESS_GROUPS)
PROCESS_SIZE = PROCESS_ABSOLUTE + len(PROCESS_GROUPS)

# a row of Batch.estimator (docs/model.md, "State estimator"): on (1/0), the sigma of the unmodelled
# acceleration and angular acceleration
ESTIMATOR_ON, Q_ACCEL, Q_ANGULAR = range(3)
ESTIMATOR_SIZE = 3

# a row of Batch.actuators (docs/model.md, "Campaign dispersions"): each engine's delivered / commanded
# thrust, the engine that fails (-1: none) and the dynamics step it fails at, the transport delay
# in dynamics steps, the lag's time constant (s; 0: none) and fuel depletion on (1/0)
THRUST_SCALE = 0  # 8 slots, engine by engine
ENGINE_OUT = 8
FAIL_STEP = 9
DELAY_STEPS = 10
LAG_TAU = 11
FUEL_ON = 12
ACTUATOR_SIZE = 13

# a row of Batch.sensor_bias and Batch.initial: in the measurement's layout (MEASURED_POSITION ...),
# the sensors' constant offsets and the start state's errors (angles ZXY in rad, body rates in rad/s)

# a row of Batch.air (docs/model.md, "Wind, gusts and drag"): the constant wind (3, inertial), the gust's
# sigma and its per-update factor exp(-h / tau), and 1/2 rho C_d A (0 in still air)
WIND, GUST_SIGMA, GUST_A, DRAG_K = 0, 3, 4, 5
AIR_SIZE = 6


class Batch(NamedTuple):
    """Up to W runs of one timing, one row (or block) per run: everything the kernel reads."""

    controller: np.ndarray  # (L,) CONTROLLER_KINDS code
    trajectory: np.ndarray  # (L,) TRAJECTORY_KINDS code
    trajectory_params: np.ndarray  # (L, 10) TRAJECTORY_PARAMS
    plant: np.ndarray  # (L, BODY_SIZE) Body of the true vehicle
    model: np.ndarray  # (L, BODY_SIZE) Body the controllers are designed with
    gains: np.ndarray  # (L, GAINS_SIZE) Gains
    limits: np.ndarray  # (L, LIMITS_SIZE) Limits
    pinv: np.ndarray  # (L, 8, 4) allocation pseudo-inverse
    directions: np.ndarray  # (L, 8, 3) engine force directions
    arms: np.ndarray  # (L, 8, 3) engine torque per newton
    noise_relative: np.ndarray  # (L, 5) 10^(-SNR/20) of the NOISE_GROUPS
    noise_absolute: np.ndarray  # (L, 5) absolute sigma of the NOISE_GROUPS, -1 where unset
    sensor_z: np.ndarray  # (L, updates, MEASUREMENT_SIZE) standard normals of the measurements
    thrust_z: np.ndarray  # (L, updates, 8) standard normals of the thrusters
    process: np.ndarray  # (L, PROCESS_SIZE) process noise (docs/model.md, "Process noise")
    estimator: np.ndarray  # (L, ESTIMATOR_SIZE) Kalman filter (docs/model.md, "State estimator")
    pinv_out: np.ndarray  # (L, 8, 4) the allocation from the engine's failure on ("aware": seven columns)
    actuators: np.ndarray  # (L, ACTUATOR_SIZE) thrust scale, engine-out, delay, lag, fuel (Campaign dispersions)
    sensor_bias: np.ndarray  # (L, MEASUREMENT_SIZE) constant offsets of the measurement
    latency_steps: np.ndarray  # (L,) int64: an update measures the state this many steps earlier
    initial: np.ndarray  # (L, MEASUREMENT_SIZE) errors of the start state
    air: np.ndarray  # (L, AIR_SIZE) wind, gust and drag


# a lane's outputs (pipeline.vocabulary.KERNEL_OUTPUTS): the metrics, then how and when it ended
MSE_X = KERNEL_OUTPUTS.index("mse_x")
MSE_Y = KERNEL_OUTPUTS.index("mse_y")
MSE_Z = KERNEL_OUTPUTS.index("mse_z")
MAX_TILT_DEG = KERNEL_OUTPUTS.index("max_tilt_deg")
SAT_FRAC = KERNEL_OUTPUTS.index("sat_frac")
FUEL_KG = KERNEL_OUTPUTS.index("fuel_kg")
MAX_ERR_M = KERNEL_OUTPUTS.index("max_err_m")
FINAL_ERR_M = KERNEL_OUTPUTS.index("final_err_m")
OSC_TILT_DEG = KERNEL_OUTPUTS.index("osc_tilt_deg")
TD_TIME_S = KERNEL_OUTPUTS.index("td_time_s")  # then td_vz_m_s ... td_miss_m, in TOUCHDOWN_METRICS order
TD_VZ_M_S = KERNEL_OUTPUTS.index("td_vz_m_s")
TD_VH_M_S = KERNEL_OUTPUTS.index("td_vh_m_s")
TD_TILT_DEG = KERNEL_OUTPUTS.index("td_tilt_deg")
TD_RATE_DEG_S = KERNEL_OUTPUTS.index("td_rate_deg_s")
TD_X_M = KERNEL_OUTPUTS.index("td_x_m")
TD_Y_M = KERNEL_OUTPUTS.index("td_y_m")
TD_MISS_M = KERNEL_OUTPUTS.index("td_miss_m")
STATUS_CODE = KERNEL_OUTPUTS.index("status_code")
T_END_S = KERNEL_OUTPUTS.index("t_end_s")
N_OUTPUTS = len(KERNEL_OUTPUTS)

# a trace row (codes.TRACE_COLUMNS): time, then blocks that start at these columns
TRACE_TIME = TRACE_COLUMNS.index("t")
TRACE_POSITION = TRACE_COLUMNS.index("x")  # x, y, z
TRACE_DESIRED = TRACE_COLUMNS.index("x_d")  # x_d, y_d, z_d
TRACE_ANGLES = TRACE_COLUMNS.index("phi")  # phi, theta, psi
TRACE_DESIRED_ANGLES = TRACE_COLUMNS.index("phi_d")  # phi_d, theta_d, psi_d
TRACE_THRUSTS = TRACE_COLUMNS.index("thrust_0")  # thrust_0 ... thrust_7
TRACE_SIZE = len(TRACE_COLUMNS)
