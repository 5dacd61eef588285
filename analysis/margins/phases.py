"""The vehicle whose margins a run reports: at its start, and with ``fuel_depletion`` also at its end.

The flown vehicle makes the force m a (a = sqrt(g^2 + (rho W^2)^2) on the circle, g in hover) and
its engines burn k times that in thrust, k their thrust per newton of lift (1 / cos 20 deg for the
canted msl engines; from a failure on, that of the engines left): the true mass falls as
m' = -k m a / (Isp g0), so m_end = m0 exp(-a (k0 t_fail + k1 (t_end - t_fail)) / (Isp g0)) at the
planned end of the flight (334.5 kg of the nominal 2000 kg in a 100 s hover on Mars; 316.1 kg with
engines along the body axis: docs/model.md, "Fuel depletion"), and the true inertia scales with it. The lighter
vehicle has the larger loop gains (J_nom / J_true, m_nom / m_true): its gain margins are the smaller.
"""
from __future__ import annotations

import math

from analysis.margins.effectiveness import failed_engine, thrust_per_lift
from analysis.margins.hover import engines
from pipeline.sim.flight import G0
from pipeline.sim.params import stored_columns


def burns_fuel(p: dict) -> bool:
    """True when the run's true mass falls with the fuel it burns."""
    value = p.get("fuel_depletion", False)
    return bool(value) if value is not None and not (isinstance(value, float) and math.isnan(value)) else False


def end_mass_ratio(p: dict) -> float:
    """m_end / m0 over the run's planned duration, flying its trajectory's acceleration."""
    lateral = p["radius_m"] * (2.0 * math.pi / p["period_s"]) ** 2 if p["trajectory"] == "circle" else 0.0
    nominal, t = engines(p), p["duration_s"]
    t_fail = p["engine_out_s"] if failed_engine(p) >= 0 else t
    burn = thrust_per_lift({**p, "engine_out": -1}, nominal) * t_fail + thrust_per_lift(p, nominal) * (t - t_fail)
    return math.exp(-math.hypot(p["gravity_m_s2"], lateral) * burn / (p["isp_s"] * G0))


def at_end(p: dict) -> dict:
    """The run's columns with the true mass and inertia at the end of its flight."""
    r = end_mass_ratio(p)
    return {**p, "mass_scale": p["mass_scale"] * r, **{c: p[c] * r for c in stored_columns("inertia_scale")}}
