"""What the flown engines make of the controller's commands: the loop gain of each axis.

The controller allocates (u1, M1, M2, M3) with the pseudo-inverse B+ of its nominal engines;
the flown engines, each at its true position relative to the true centre of mass (p_i -
cg_offset), its true direction (d_i turned about body x, then body y) and its thrust scale, with
a failed engine giving nothing, realise the wrench W B+ instead of the command. The diagonal of
the 4 x 4 map (axial force and the three moments per command) is each axis's effectiveness, the
factor on its loop gain; the lateral body force per unit moment is the canted engines' push of
the lateral loops. With an engine out the nominal allocation keeps commanding all eight, so the
map loses the failed engine's column; the aware one allocates with the pseudo-inverse of the
seven left, which restores the identity as long as no engine saturates. The margins of a run
whose engine fails within its flight are those after the failure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pipeline.sim.engines import N_ENGINES, EngineSet
from pipeline.sim.params import stored_columns


@dataclass(frozen=True)
class Effectiveness:
    """The realised per commanded (u1, M1, M2, M3) on its own axis, and the canted engines' push."""

    axial: float  # vertical force per unit u1
    moments: tuple[float, float, float]  # roll, pitch, yaw moment per unit of its command
    cant: tuple[float, float]  # (k_roll, k_pitch): body force along -y per roll, along x per pitch (1/m)


def turned(d: np.ndarray, about_x_deg: float, about_y_deg: float) -> np.ndarray:
    """A direction turned by an angle about body x, then about body y."""
    a, b = math.radians(about_x_deg), math.radians(about_y_deg)
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(a), -math.sin(a)], [0.0, math.sin(a), math.cos(a)]])
    Ry = np.array([[math.cos(b), 0.0, math.sin(b)], [0.0, 1.0, 0.0], [-math.sin(b), 0.0, math.cos(b)]])
    return Ry @ Rx @ d


def vector(p: dict, name: str, default: float) -> np.ndarray:
    """A vector parameter's elements from a run's stored columns (``params.stored_columns``), its
    default where a store of older code has no such column."""
    return np.array([float(p.get(c, default)) for c in stored_columns(name)])


def gain_ratios(p: dict, eff: Effectiveness) -> tuple[list[float], float]:
    """The loops' plant gains over the nominal: each attitude axis's moment effectiveness times
    J_nom / J_true, and the axial effectiveness times m_nom / m_true."""
    j_ratio = [m / p[c] for m, c in zip(eff.moments, stored_columns("inertia_scale"))]
    return j_ratio, eff.axial / p["mass_scale"]


def failed_engine(p: dict) -> int:
    """The engine that fails within the run's flight, -1 for none."""
    out = int(p.get("engine_out", -1))
    return out if out >= 0 and p.get("engine_out_s", 0.0) < p.get("duration_s", math.inf) else -1


def delivered(p: dict) -> np.ndarray:
    """Each flown engine's thrust per newton commanded: its thrust scale, 0 once it has failed."""
    scale = vector(p, "thrust_scale", 1.0)
    out = failed_engine(p)
    if out >= 0:
        scale[out] = 0.0
    return scale


def flown_wrench(p: dict, nominal: EngineSet) -> np.ndarray:
    """The 6 x 8 body force and moment per newton of commanded thrust of each flown engine."""
    cg = vector(p, "cg_offset_m", 0.0)
    eps = vector(p, "misalignment_deg", 0.0).reshape(N_ENGINES, 2)
    d = np.array([turned(nominal.directions[i], *eps[i]) for i in range(N_ENGINES)])
    return np.vstack([d.T, np.cross(nominal.positions - cg, d).T]) * delivered(p)


def thrust_per_lift(p: dict, nominal: EngineSet) -> float:
    """The thrust the flown engines burn per newton of vertical force they make for an axial
    command: 1 / cos(cant) for the msl engines, more with a scaled or failed engine."""
    command = allocation(p, nominal)[:, 0]
    return float(delivered(p) @ command / (flown_wrench(p, nominal) @ command)[2])


def allocation(p: dict, nominal: EngineSet) -> np.ndarray:
    """The controller's 8 x 4 allocation: the nominal pseudo-inverse, or after a failure under the
    aware allocation that of the seven engines left."""
    out = failed_engine(p)
    if out < 0 or p.get("allocation", "nominal") != "aware":
        return nominal.allocation_pinv()
    B = nominal.allocation_matrix()
    B[:, out] = 0.0  # the pseudo-inverse of the seven columns, a zero row for the failed engine
    return np.linalg.pinv(B)


def is_nominal(p: dict) -> bool:
    """True when the flown engines are the nominal ones (every campaign engine parameter at its default)."""
    return (failed_engine(p) < 0 and bool(np.all(vector(p, "thrust_scale", 1.0) == 1.0))
            and bool(np.all(vector(p, "cg_offset_m", 0.0) == 0.0))
            and bool(np.all(vector(p, "misalignment_deg", 0.0) == 0.0)))


def effectiveness(p: dict, nominal: EngineSet) -> Effectiveness:
    """Each axis's realised per commanded and the canted engines' push of a run; for the nominal
    engines exactly 1 (the paper's loops) and the allocation's own push."""
    if is_nominal(p):
        per_command = nominal.directions.T @ nominal.allocation_pinv()
        return Effectiveness(1.0, (1.0, 1.0, 1.0), (float(-per_command[1, 1]), float(per_command[0, 2])))
    W = flown_wrench(p, nominal) @ allocation(p, nominal)  # 6 x 4: (force xyz, moment xyz) per command
    return Effectiveness(float(W[2, 0]), (float(W[3, 1]), float(W[4, 2]), float(W[5, 3])),
                         (float(-W[1, 1]), float(W[0, 2])))
