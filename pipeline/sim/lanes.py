"""The batch table: every per-step quantity of up to ``W`` runs, one row each, one column per run.

The kernel flies a batch of runs side by side: lane l of the batch is column
l of one flat array ``A`` of ``ROWS x W`` float64, read as ``A[row * W + l]``.
Rows sit at compile-time offsets in one array, so the compiler knows no two
rows overlap and vectorises the per-step loop over lanes (SIMD), while each
lane is computed with exactly the operations of a run flown alone: no lane
ever reads another, so a run's numbers do not depend on its batch.
"""

from __future__ import annotations

W = 8  # lanes per batch
# Each block of rows starts after the last row of the one before it, so a block is added or grown
# without renumbering the others.

# the 13 states: position, velocity (inertial), quaternion (scalar first, body to inertial), body rate
X, Y, Z, VX, VY, VZ, QW, QX, QY, QZ, P, Q, R = range(13)
# held over each step: body-frame engine force and torque, and the sum of the thrusts (fuel)
FX, FY, FZ, TX, TY, TZ, THRUST = range(R + 1, R + 8)
# the true plant: 1/m, 1/J per axis, the gyroscopic differences, gravity
INV_M, INV_JX, INV_JY, INV_JZ, JZ_JY, JX_JZ, JY_JX, GRAVITY = range(THRUST + 1, THRUST + 9)
# the desired position as a uniform circle about (0, 0, h0): (cos, sin) of the phase, advanced one
# fixed rotation per step and set exactly at every attitude update
RADIUS, ALTITUDE, COS_STEP, SIN_STEP, COS, SIN = range(GRAVITY + 1, GRAVITY + 7)
# divergence limits
COS_TILT_LIMIT, ERROR2_LIMIT = range(SIN + 1, SIN + 3)
# the run's metrics so far; STATUS 0 while it flies, then the code of its divergence; STEPS flown
SQ_X, SQ_Y, SQ_Z, MAX_ERROR2, MIN_COS_TILT, LAST_ERROR2, FUEL, STATUS, STEPS = range(ERROR2_LIMIT + 1, ERROR2_LIMIT + 10)
# process noise (docs/model.md, "Process noise"): 1 when it is on; the relative level and the absolute sigma
# (-1: unset) of position, velocity and body rate
PROCESS, REL_POS, REL_VEL, REL_RATE, ABS_POS, ABS_VEL, ABS_RATE = range(STEPS + 1, STEPS + 8)
# the engines (docs/model.md, "Campaign dispersions"): each engine's delivered command (scaled, zero once it
# has failed) and its thrust (the first-order lag's state; the command itself without a lag), the
# lag's factors over a step (exp(-dt/tau) for the state, tau/dt (1 - exp(-dt/tau)) for the step's
# mean; 0 without a lag), and the flown force direction and torque per newton, engine j at rows
# DIRECTION + 3 j ... and ARM + 3 j ...
CMD = ABS_RATE + 1  # 8 rows
THR = CMD + 8  # 8 rows
LAG_HOLD, LAG_MEAN = THR + 8, THR + 9
DIRECTION = THR + 10  # 24 rows
ARM = DIRECTION + 24  # 24 rows
# fuel depletion: the true mass now, the mass and principal inertia at the start, 1/(Isp g0) when the
# mass falls (else 0)
MASS_NOW, MASS_START, JX_START, JY_START, JZ_START, BURN = range(ARM + 24, ARM + 30)
# the air (docs/model.md, "Wind, gusts and drag"): its velocity, wind plus gust (inertial, held over each
# attitude period), and 1/2 rho C_d A of the drag (0 in still air: the paper's vehicle)
AIR_X, AIR_Y, AIR_Z, DRAG = range(BURN + 1, BURN + 5)
# the descent (docs/model.md, "Descent and touchdown"): per axis the quintic's c0, c3, c4, c5 (axis i at
# rows DESCENT + 4 i ...), the approach time T1, the terminal altitude h1, the touchdown speed and the leg
# height (-inf on the other kinds: never touching down); then the state at touchdown
DESCENT = DRAG + 1  # 12 rows
APPROACH, TERMINAL, SINK, LEG = range(DESCENT + 12, DESCENT + 16)
TD_X, TD_Y, TD_VX, TD_VY, TD_VZ, TD_COS_TILT, TD_P, TD_Q, TD_R = range(LEG + 1, LEG + 10)
ROWS = TD_R + 1
NOISE = 9  # process-noise normals per step: position, velocity, body rate
