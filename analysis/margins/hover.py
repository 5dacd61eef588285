"""The flown vehicle about hover, as its loops see it: the gains of the linearisation of docs/model.md,
"Linearised stability margins".

At trim the vertical PD has settled where the thrust is m_true g, so a tilt
theta gives the lateral acceleration g theta whatever the mass. How much tilt a
commanded acceleration asks for depends on the law: the linear law divides by
g; the geometric laws take the direction of m_nom (a + g a3), whose vertical
part at trim is m_true g, so they carry m_nom / m_true. The moment that tilts
the vehicle also pushes it sideways: the pseudo-inverse allocation constrains
u1 and the three moments only, so the canted engines that make a pitch moment
M give a lateral body force k M along x (and a roll moment one along -y).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from analysis.margins.effectiveness import effectiveness
from pipeline.sim.engines import EngineSet, msl_engines


@dataclass(frozen=True)
class LateralPlant:
    """One lateral axis about hover (x with pitch, y with roll, the sign of roll turned so that
    both read alike), per unit of what its controller commands."""

    attitude_gain: float  # angular acceleration per unit commanded: E J_nom / J_true (effectiveness.py)
    gravity: float  # lateral acceleration per radian of tilt: the trim thrust is m_true g
    cant: float  # lateral acceleration per unit commanded angular acceleration: k J_nom / m_true
    tilt_per_accel: float  # commanded tilt per unit commanded acceleration (rad s^2 / m)
    filter_accel: float  # the filter's lateral acceleration per radian of estimated tilt: u1 / m_nom


def engines(p: dict) -> EngineSet:
    """The engines of a run from its stored columns: the generated `msl` geometry or the custom
    rows (JSON text)."""
    if p["engine_geometry"] == "custom":
        return EngineSet(np.array(json.loads(p["engine_positions_m"])), np.array(json.loads(p["engine_directions"])))
    return msl_engines(p["engine_radius_m"], p["engine_height_m"], p["engine_spread_deg"], p["engine_cant_deg"])


def cant_force(p: dict) -> tuple[float, float]:
    """(k_roll, k_pitch): the body force along -y per unit roll moment and along x per unit pitch
    moment commanded that the flown engines make (N per N m); 0.206 per metre for the `msl` engines."""
    return effectiveness(p, engines(p)).cant


def is_linear(p: dict) -> bool:
    """True for the linear law; the geometric and weighted geometric laws linearise alike."""
    return p["controller"] == "linear"


def lateral_plant(p: dict, axis: str) -> LateralPlant:
    """The x (with pitch) or y (with roll) axis of a run about hover, from its stored columns."""
    inertia = "yy" if axis == "x" else "xx"
    eff = effectiveness(p, engines(p))
    k = eff.cant[1 if axis == "x" else 0]
    g, m_ratio = p["gravity_m_s2"], p["mass_scale"]  # m_true / m_nom
    j_nom = p[f"inertia_kg_m2_{inertia}"]
    return LateralPlant(
        attitude_gain=eff.moments[1 if axis == "x" else 0] / p[f"inertia_scale_{inertia}"],
        gravity=g,
        cant=k * j_nom / (p["mass_kg"] * m_ratio),
        tilt_per_accel=1.0 / g if is_linear(p) else 1.0 / (m_ratio * g),
        filter_accel=m_ratio * g,
    )

