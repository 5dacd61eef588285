"""`[requirements] defaults = false` (issue 29, item 6): only the requirements a spec writes are
judged, the choice survives the store's study.toml, and a value other than a bool is refused; and
the defaults do not fail a healthy vehicle, its margins included."""

from __future__ import annotations

import pytest

from analysis.verification import verification
from conftest import assert_refused
from pipeline.commands.run import run_study
from pipeline.spec.load import load_spec
from pipeline.spec.study import DEFAULT_REQUIREMENTS

SPEC = """
[study]
name = "{name}"
seed = 2
replicates = 4
[simulation]
duration_s = 1.0
dynamics_hz = 1000
[trajectory]
kind = "hover"
[dispersions]
mass_scale = {{ dist = "uniform", low = 0.8, high = 1.2 }}
[requirements]
defaults = {defaults}
fuel_kg_max = 1e6
"""


def test_defaults_false_leaves_only_the_requirements_the_spec_writes(write_spec):
    spec = load_spec(write_spec(SPEC.format(name="only", defaults="false")))
    assert spec.requirements == {"fuel_kg_max": 1e6}
    kept = load_spec(write_spec(SPEC.format(name="all", defaults="true"), "all"))
    assert kept.requirements == {**DEFAULT_REQUIREMENTS, "fuel_kg_max": 1e6}


def test_a_study_without_the_defaults_judges_and_freezes_only_its_own(write_spec, tmp_path):
    path = write_spec(SPEC.format(name="own", defaults="false"))
    run_study(path, tmp_path / "s", quiet=True, say=lambda s: None)
    assert load_spec(tmp_path / "s" / "study.toml").requirements == {"fuel_kg_max": 1e6}
    table = verification(tmp_path / "s", reliability=0.5, jobs=1).table
    assert set(table["requirement"]) == {"reliability", "fuel_kg_max"}  # no mse_z, tilt, oscillation, margins


@pytest.mark.parametrize("value", ['"no"', "0", "1", "[false]"])
def test_defaults_other_than_true_or_false_is_refused_naming_the_key(tmp_path, monkeypatch, value):
    monkeypatch.chdir(tmp_path)
    assert_refused(tmp_path, SPEC.format(name="bad", defaults=value), "requirements.defaults", "true or false")


HEALTHY = """
[study]
name = "healthy"
replicates = 1
[simulation]
duration_s = 1.0
dynamics_hz = 1000
[sweep]
controller = ["linear", "geometric", "weighted_geometric"]
"""


@pytest.mark.parametrize("controller", ["linear", "geometric", "weighted_geometric"])
def test_the_papers_vehicle_meets_the_default_margins_over_the_campaigns_mass_and_inertia_box(controller):
    """By python-control's stability_margins on each loop (the route the batched margins are checked
    against): GM >= 6 dB and PM >= 25 deg at the nominal vehicle and at the corners of the campaign's
    box, mass 0.9 to 1.1 and inertia 0.85 to 1.15 on every axis. The lateral loops' 29.4 deg nominal
    is why the default is not the classical 30, which the nominal vehicle would miss; 26.4 deg is the
    worst corner (the geometric laws', lighter and with more inertia)."""
    from analysis.margins.compute import loop_margins
    from analysis.margins.linearise import run_loops
    from pipeline.sim import RunParams
    from pipeline.spec.study import MARGIN_REQUIREMENTS
    from pipeline.store.row import parameter_values

    worst_pm = []
    for mass, inertia in [(1.0, 1.0), (0.9, 0.85), (0.9, 1.15), (1.1, 0.85), (1.1, 1.15)]:
        p = RunParams(controller=controller, mass_scale=mass, inertia_scale=(inertia,) * 3)
        margins = [loop_margins(loop) for loop in run_loops(parameter_values(p)).values()]
        assert all(m["stable"] for m in margins)
        assert min(m["gm_db"] for m in margins) >= MARGIN_REQUIREMENTS["gm_db_min"] == 6.0, (mass, inertia)
        worst_pm.append(min(m["pm_deg"] for m in margins))
    assert min(worst_pm) >= MARGIN_REQUIREMENTS["pm_deg_min"] == 25.0
    assert worst_pm[0] == pytest.approx(29.4, abs=0.05) and worst_pm[0] < 30.0
    assert min(worst_pm) == pytest.approx(28.6 if controller == "linear" else 26.4, abs=0.05)


def test_a_study_of_the_nominal_vehicle_with_the_default_requirements_verifies_its_margins(write_spec, tmp_path):
    path = write_spec(HEALTHY)
    run_study(path, tmp_path / "s", quiet=True, say=lambda s: None)
    table = verification(tmp_path / "s", jobs=1).table
    margins = table[table["requirement"].isin(["gm_db_min", "pm_deg_min"])]
    assert len(margins) == 6 and (margins["verdict"] == "verified").all(), margins
