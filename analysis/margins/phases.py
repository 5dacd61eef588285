"""The vehicle whose margins a run reports: at its start, and with ``fuel_depletion`` also at its end.

A hover burns the thrust m g, so the true mass falls as m' = -m g / (Isp g0): m_end = m0
exp(-g t_end / (Isp g0)) at the planned end of the flight (the rocket equation; 316.1 kg of the
nominal 2000 kg in 100 s on Mars), and the true inertia scales with it. The lighter vehicle has
the larger loop gains (J_nom / J_true, m_nom / m_true): its gain margins are the smaller.
"""

from __future__ import annotations

import math

from pipeline.sim.flight import G0
from pipeline.vocabulary import INERTIA_AXES


def burns_fuel(p: dict) -> bool:
    """True when the run's true mass falls with the fuel it burns."""
    value = p.get("fuel_depletion", False)
    return bool(value) if value is not None and not (isinstance(value, float) and math.isnan(value)) else False


def end_mass_ratio(p: dict) -> float:
    """m_end / m0 of a hover over the run's planned duration."""
    return math.exp(-p["gravity_m_s2"] * p["duration_s"] / (p["isp_s"] * G0))


def at_end(p: dict) -> dict:
    """The run's columns with the true mass and inertia at the end of its flight."""
    r = end_mass_ratio(p)
    return {**p, "mass_scale": p["mass_scale"] * r, **{f"inertia_scale_{a}": p[f"inertia_scale_{a}"] * r
                                                        for a in INERTIA_AXES}}
