"""The flown stability edge of each gain group: what a gain margin promises, checked in the simulator.

A loop's gain margin says that scaling its gains (kp and kd, and ki with
integral action: its whole feedback) by 10^(GM/20) puts the flown vehicle at
the edge of stability. The simulator's gains come in groups, each shared by
the loops of its axes (kp_xy flies both x and y): scaling a group flies all of
its loops at once, so its flown edge is that of the first of them to go.

Each plant is flown as a test hover (``hover_flight``): its vehicle, engines,
law, gains, rates and estimator, at rest at its altitude for FLIGHT_S seconds,
excited by a thruster noise of EXCITATION_N. Its sensors are exact; a run that
flies the Kalman filter gets its modelled sensor sigmas and filter process
noise all times FILTER_SCALE, which leaves the filter's steady-state gain (a
function of their ratio) and so its loops as they are, and the excitation tiny.

A flight has lost stability when it diverged (docs/model.md, "Status and divergence"), saturated an
engine (a loop that the tiny excitation drives into the limits is growing), or
when the spread (standard deviation) of any of the six errors (x, y, z about
their targets; roll, pitch, yaw) over its last WINDOW_S seconds is GROWTH
times that over WINDOW_S seconds from EARLY_S on. A loop below its edge, driven
by white noise from rest, only builds up to its stationary spread: over 600 s
that stays below tenfold of its early spread even at a spectral radius of 1,
and a loop above its edge grows tenfold once its spectral radius passes ~1.002
(about 0.1 dB for the lateral loops; the others grow far faster).

The edge is found in two stages, POINTS flights side by side per round: a scan
up from 0 dB in STEP_DB steps to the first loss, so that the flight judged lost
is never more than STEP_DB past the edge (a loop far past it can settle into a
bounded limit cycle before the early window, which no growth test sees), then
REFINE_ROUNDS rounds of POINTS flights inside the bracket.
"""

from __future__ import annotations

import math
from contextlib import ExitStack
from dataclasses import dataclass

import numpy as np

from analysis.margins.filtered import nominal_variances
from analysis.margins.linearise import run_loops
from pipeline.sim.params import RunParams
from pipeline.store.row import parameter_values
from pipeline.vocabulary import POSITION_AXES

FLIGHT_S = 600.0  # the test hover's length (s)
EARLY_S = 5.0  # the early window starts here (s)
WINDOW_S = 20.0  # each window's length (s)
GROWTH = 10.0  # this much growth of any error's spread from the early window to the last is a loss
EXCITATION_N = 0.1  # thruster noise sigma of the test hover (N per engine, every attitude update)
FILTER_SCALE = 1e-4  # a filtered run's sensor sigmas and filter process noise, times this
POINTS = 8  # flights per round: one batch of the kernel (W lanes)
STEP_DB = 2.0  # the scan's step; a lateral loop 2 dB past its edge has a spectral radius of ~1.045
SCAN_ROUNDS = 3  # the scan reaches 0 to TOP_DB
TOP_DB = STEP_DB * (POINTS * SCAN_ROUNDS - 1)  # 46 dB
REFINE_ROUNDS = 2  # 2 dB / 9 / 9: the edge within +-0.012 dB
SIGNALS = POSITION_AXES + ("phi", "theta", "psi")  # the trace's positions and Euler angles
MODEL_BISECTIONS = 21  # the model's edge: the flights' scan, then bisection to 1e-6 dB


@dataclass(frozen=True)
class GainGroup:
    """Gains the simulator shares between the loops of some axes."""

    name: str
    loops: tuple[str, ...]  # the margins' loops that these gains close
    gains: tuple[str, ...]  # RunParams fields scaled together


GROUPS = (GainGroup("lateral", ("x", "y"), ("kp_xy", "kd_xy", "ki_xy")),
          GainGroup("vertical", ("z",), ("kp_z", "kd_z", "ki_z")),
          GainGroup("attitude", ("roll", "pitch"), ("kp_att", "kd_att")),
          GainGroup("yaw", ("yaw",), ("kp_yaw", "kd_yaw")))


@dataclass(frozen=True)
class Verdict:
    """How one flight ended for the edge: lost or not, and why (empty when kept)."""

    lost: bool
    why: str


@dataclass(frozen=True)
class Edge:
    """The flown edge of a gain group: the highest factor (dB) flown stable below the lowest flown
    lost, and why that one was lost. ``stable_db`` is None when 0 dB was lost already; ``lost_db``
    None while nothing has been lost (up to TOP_DB at the end)."""

    stable_db: float | None
    lost_db: float | None
    why: str

    @property
    def db(self) -> float:
        """The edge's estimate: the middle of its bracket; -inf or inf outside the range flown."""
        if self.stable_db is None:
            return -math.inf
        if self.lost_db is None:
            return math.inf
        return (self.stable_db + self.lost_db) / 2.0


def model_edge(p: RunParams, group: GainGroup) -> float:
    """The factor (dB) at which the model's six loops, the group's gains scaled, first lose
    stability: what the flown edge should be. For the lateral, vertical and yaw gains it is the
    least gm_db of the group's loops; the attitude gains also move the lateral loops, which then
    go first by a few hundredths of a dB. -inf when unstable at 0 dB, inf when stable to TOP_DB."""
    def stable(db: float) -> bool:
        return all(loop.stable() for loop in run_loops(parameter_values(scaled(p, group, db))).values())

    grid = STEP_DB * np.arange(POINTS * SCAN_ROUNDS)  # the flights' scan
    first = next((i for i, db in enumerate(grid) if not stable(db)), None)
    if first is None or first == 0:
        return math.inf if first is None else -math.inf
    lo, hi = float(grid[first - 1]), float(grid[first])
    for _ in range(MODEL_BISECTIONS):
        mid = (lo + hi) / 2.0
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return (lo + hi) / 2.0


def hover_flight(p: RunParams) -> RunParams:
    """The hover that flies run ``p``'s vehicle and controller for the edge (module docstring)."""
    sigmas, filtered = [0.0] * 4, {}
    if p.estimator == "kalman":
        sigmas = [FILTER_SCALE * math.sqrt(v) for v in nominal_variances(parameter_values(p))]
        filtered = dict(kalman_accel_m_s2=FILTER_SCALE * p.kalman_accel_m_s2,
                        kalman_ang_accel_rad_s2=FILTER_SCALE * p.kalman_ang_accel_rad_s2)
    return p.replace(trajectory="hover", duration_s=FLIGHT_S, noise_model="measurement",
                     sensor_snr_db=math.inf, thruster_snr_db=math.inf, position_sigma_m=sigmas[0],
                     velocity_sigma_m_s=sigmas[1], angle_sigma_rad=sigmas[2], rate_sigma_rad_s=sigmas[3],
                     thrust_sigma_n=EXCITATION_N, **filtered)


def scaled(p: RunParams, group: GainGroup, db: float) -> RunParams:
    """``p`` with the group's gains times 10^(db/20)."""
    factor = 10.0 ** (db / 20.0)
    return p.replace(**{g: getattr(p, g) * factor for g in group.gains})


def spread(t: np.ndarray, error: np.ndarray, start: float) -> float:
    """The standard deviation of an error over [start, start + WINDOW_S)."""
    return float(np.std(error[(t >= start) & (t < start + WINDOW_S)]))


def verdict(status: str, cause: str, sat_frac: float, trace) -> Verdict:
    """Lost or kept, from a flight's status, saturation and trace (module docstring)."""
    if status != "ok":
        return Verdict(True, f"diverged ({cause})")
    if sat_frac > 0.0:
        return Verdict(True, "saturated")
    t = trace["t"].to_numpy()
    growth = {}
    for s in SIGNALS:
        error = trace[s].to_numpy() - (trace[f"{s}_d"].to_numpy() if s in POSITION_AXES else 0.0)
        early, late = spread(t, error, EARLY_S), spread(t, error, FLIGHT_S - WINDOW_S)
        growth[s] = late / early if early > 0.0 else (math.inf if late > 0.0 else 1.0)
    worst = max(growth, key=growth.get)
    lost = growth[worst] >= GROWTH
    return Verdict(lost, f"{worst} grew {growth[worst]:.3g}x" if lost else "")


def fly(flights: list[RunParams]) -> list[Verdict]:
    """Fly one batch of test hovers side by side, traced at the attitude rate."""
    from pipeline.sim import simulate_batch

    results = simulate_batch(flights, trace_hz=flights[0].attitude_hz)
    return [verdict(r.status, r.cause, r.metrics["sat_frac"], r.trace) for r in results]


def next_grid(edge: Edge | None, refined: int) -> np.ndarray | None:
    """The factors (dB) of the next round: the scan's next POINTS steps until a flight is lost,
    then POINTS inside the bracket; None when done (REFINE_ROUNDS refined, 0 dB lost, or nothing
    lost up to TOP_DB)."""
    if edge is None or edge.lost_db is None:
        done = 0 if edge is None else int(round(edge.stable_db / STEP_DB)) + 1
        return None if done >= POINTS * SCAN_ROUNDS else STEP_DB * np.arange(done, done + POINTS)
    if edge.stable_db is None or refined >= REFINE_ROUNDS:
        return None
    return np.linspace(edge.stable_db, edge.lost_db, POINTS + 2)[1:-1]


def narrowed(edge: Edge | None, grid: np.ndarray, verdicts: list[Verdict]) -> Edge:
    """The bracket after a round: its first flight lost and the flight below it (or the old
    bracket's ends), so that a flight kept above a lost one never moves the edge up."""
    first = next((i for i, v in enumerate(verdicts) if v.lost), None)
    old = edge or Edge(None, None, "")
    if first is None:
        return Edge(float(grid[-1]), old.lost_db, old.why)
    return Edge(float(grid[first - 1]) if first > 0 else old.stable_db, float(grid[first]), verdicts[first].why)


def flown_edges(plants: list[RunParams], jobs: int = 2, groups: tuple[GainGroup, ...] = GROUPS
                ) -> list[dict[str, Edge]]:
    """The flown edge of each gain group of every plant (its test hover), in ``jobs`` threads."""
    from joblib import Parallel, delayed

    from pipeline.execute.runner import backend_config

    keys = [(i, group) for i in range(len(plants)) for group in groups]
    base = [hover_flight(p) for p in plants]
    edges: dict[tuple[int, GainGroup], Edge | None] = {k: None for k in keys}
    refined = {k: 0 for k in keys}
    with ExitStack() as stack:
        backend_config(stack, "threads", jobs, None)
        for _ in range(SCAN_ROUNDS + REFINE_ROUNDS):
            grids = {k: next_grid(edges[k], refined[k]) for k in keys}
            todo = [k for k in keys if grids[k] is not None]
            done = Parallel()(delayed(fly)([scaled(base[i], group, db) for db in grids[(i, group)]])
                              for i, group in todo)
            for k, verdicts in zip(todo, done):
                refined[k] += edges[k] is not None and edges[k].lost_db is not None
                edges[k] = narrowed(edges[k], grids[k], verdicts)
    return [{group.name: edges[(i, group)] for group in groups} for i in range(len(plants))]
