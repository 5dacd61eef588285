"""Landings (issue 30; docs/model.md, "Descent and touchdown"): the descent reference against an independent
solution of its boundary conditions, touchdown in the kernel against closed forms, and bad descent specs
refused naming their key."""

import math

import numpy as np
import pytest

from conftest import assert_refused
from pipeline.inference.requirements import fails_requirements
from pipeline.sim import RunParams, simulate
from pipeline.sim import lanes as ln
from pipeline.sim.codes import DESCENT
from pipeline.sim.flight import prepare, simulate_batch, timing
from pipeline.sim.kernel import start_descent
from pipeline.sim.layouts import REFERENCE_SIZE
from pipeline.sim.trajectories import descent_desired, desired
from pipeline.spec.study import default_requirements
from pipeline.vocabulary import TOUCHDOWN_METRICS

CONTROLLERS = ("linear", "geometric", "weighted_geometric")
DESCENDING = dict(trajectory="descent", duration_s=50.0)
T1, H1, V_TD, LEG = 40.0, 6.0, 0.75, 1.2
NOMINAL_S = T1 + (H1 - LEG) / V_TD  # 46.4 s


def boundary_solution(p0: float, p1: float, v1: float, T: float) -> np.ndarray:
    """The quintic's coefficients c0..c5 from its six boundary conditions, by numpy.linalg.solve."""
    def rows(t: float) -> list[list[float]]:
        return [[t ** k for k in range(6)], [k * t ** (k - 1) if k else 0.0 for k in range(6)],
                [k * (k - 1) * t ** (k - 2) if k > 1 else 0.0 for k in range(6)]]
    return np.linalg.solve(np.array(rows(0.0) + rows(T)), np.array([p0, 0.0, 0.0, p1, v1, 0.0]))


def reference(p: RunParams, t: float) -> np.ndarray:
    """The desired (x, y, z, vx, vy, vz, ax, ay, az, yaw) of a run at t, as the controllers read it."""
    out = np.empty(REFERENCE_SIZE)
    desired(DESCENT, t, prepare(p, timing(p, 0.0))["trajectory_params"], out)
    return out


def test_the_reference_is_the_quintic_of_its_boundary_conditions_then_a_constant_descent():
    p = RunParams(trajectory="descent", start_m=(20.0, -7.0, 30.0))
    coefficients = [boundary_solution(s, e, v, T1) for s, e, v in zip(p.start_m, (0.0, 0.0, H1), (0.0, 0.0, -V_TD))]
    for t in np.linspace(0.0, T1, 41):
        ref = reference(p, t)
        for i, c in enumerate(coefficients):
            poly = np.polynomial.Polynomial(c)
            assert ref[i] == pytest.approx(poly(t), abs=1e-9)
            assert ref[3 + i] == pytest.approx(poly.deriv(1)(t), abs=1e-9)
            assert ref[6 + i] == pytest.approx(poly.deriv(2)(t), abs=1e-9)
        assert ref[9] == 0.0
    end, after = reference(p, T1), reference(p, T1 + 1e-9)
    np.testing.assert_allclose(end[:9], after[:9], atol=1e-8)  # continuous at T1: position, velocity, acceleration
    np.testing.assert_allclose(end[:6], [0.0, 0.0, H1, 0.0, 0.0, -V_TD], atol=1e-9)
    np.testing.assert_allclose(reference(p, 50.0)[:9], [0, 0, H1 - V_TD * 10.0, 0, 0, -V_TD, 0, 0, 0])  # below ground


def test_the_kernel_evaluates_the_desired_position_of_the_reference_at_every_step():
    p = RunParams(trajectory="descent", start_m=(12.0, 3.0, 25.0), approach_s=30.0, terminal_altitude_m=4.0)
    A, lane = np.zeros(ln.ROWS * ln.W), 2
    start_descent(A, lane, DESCENT, prepare(p, timing(p, 0.0))["trajectory_params"])
    for t in np.linspace(0.0, 60.0, 121):
        np.testing.assert_allclose(descent_desired(A, lane, t), reference(p, t)[:3], atol=1e-12)


def test_a_noise_free_nominal_descent_touches_down_at_the_closed_form_time_every_law():
    results = simulate_batch([RunParams(controller=c, **DESCENDING) for c in CONTROLLERS])
    for r in results:
        m = r.metrics
        assert (r.status, r.cause) == ("ok", "")
        assert m["td_time_s"] == pytest.approx(NOMINAL_S, abs=0.01)
        assert m["td_vz_m_s"] == pytest.approx(V_TD, abs=0.005)
        assert m["td_miss_m"] < 0.02 and m["td_miss_m"] == pytest.approx(math.hypot(m["td_x_m"], m["td_y_m"]))
        assert m["td_vh_m_s"] < 0.05 and m["td_tilt_deg"] < 0.5 and m["td_rate_deg_s"] < 1.0


def test_the_vehicle_lands_at_the_commanded_rate_where_the_hard_landing_study_puts_its_boundary():
    """studies/rare_hard_landing.toml disperses touchdown_speed_m_s: td_vz_m_s > 1.5 is then nearly
    the commanded rate above 1.5, a closed form of the truncated normal."""
    speeds = (0.5, 1.5)
    for v, r in zip(speeds, simulate_batch([RunParams(touchdown_speed_m_s=v, **DESCENDING) for v in speeds])):
        assert r.metrics["td_vz_m_s"] == pytest.approx(v, abs=0.005)
        assert r.metrics["td_time_s"] == pytest.approx(T1 + (H1 - LEG) / v, abs=0.02)


@pytest.mark.parametrize("scale", [0.9, 1.1])
def test_a_heavier_or_lighter_vehicle_sags_and_touches_down_earlier_or_later(scale):
    sag = 3.711 * (scale - 1.0) / 0.64  # e = g (m_true / m_nom - 1) / Kp_z below the reference
    results = simulate_batch([RunParams(controller=c, mass_scale=scale, **DESCENDING) for c in CONTROLLERS])
    for r in results:
        assert r.metrics["td_time_s"] == pytest.approx(NOMINAL_S - sag / V_TD, abs=0.01)  # 0.773 s
        assert (r.metrics["td_time_s"] < NOMINAL_S - 0.5) == (scale > 1.0)  # heavier sags, so lands earlier


def test_a_wind_along_x_lands_the_linear_law_downwind():
    p = RunParams(controller="linear", wind_m_s=(20.0, 0.0, 0.0), **DESCENDING)
    r = simulate(p)
    assert r.status == "ok"
    force = 0.5 * p.air_density_kg_m3 * p.drag_area_m2 * 20.0 ** 2  # 1/2 rho C_d A w^2, at rest in the wind
    assert r.metrics["td_x_m"] == pytest.approx(force / (p.mass_kg * p.kp_xy), abs=0.01)  # m Kp e = F: 0.125 m


def test_a_position_bias_lands_the_vehicle_short_by_the_bias():
    for r in simulate_batch([RunParams(controller=c, position_bias_m=(0.5, 0.0, 0.0), **DESCENDING)
                             for c in CONTROLLERS]):
        assert r.metrics["td_x_m"] == pytest.approx(-0.5, abs=0.01)
        assert abs(r.metrics["td_y_m"]) < 0.01


def test_a_descent_that_cannot_land_in_time_is_no_touchdown_and_fails():
    r = simulate(RunParams(trajectory="descent", duration_s=NOMINAL_S, mass_scale=0.9))  # lands at 47.17 s
    assert (r.status, r.cause) == ("no_touchdown", "no touchdown by duration_s")
    assert r.metrics["t_end_s"] == pytest.approx(NOMINAL_S)
    assert all(math.isnan(r.metrics[m]) for m in TOUCHDOWN_METRICS)
    import pandas as pd

    row = pd.DataFrame([{"status": r.status, **r.metrics}])
    assert fails_requirements(row, {}).all()  # a failure even with no requirement


def test_a_healthy_vehicle_passes_every_default_descent_requirement_on_its_runs():
    """Noise-free and at 60 dB, every law, every default requirement judged on a run (the touchdown
    limits among them), none left unjudged. GM/PM are the hover loops' (docs/model.md): the descent
    changes none of them."""
    import pandas as pd

    from pipeline.inference.requirements import not_judged, run_requirements

    params = [RunParams(controller=c, sensor_snr_db=snr, thruster_snr_db=snr, seed=s, **DESCENDING)
              for c in CONTROLLERS for snr, s in ((math.inf, 0), (60.0, 1), (60.0, 2))]
    rows = pd.DataFrame([{"status": r.status, **r.metrics} for r in simulate_batch(params)])
    req = default_requirements({"descent"})
    touchdown = {"td_vz_m_s_max": 1.5, "td_vh_m_s_max": 0.5, "td_tilt_deg_max": 5.0, "td_rate_deg_s_max": 10.0,
                 "td_miss_m_max": 2.0}
    assert touchdown.items() <= req.items() and set(touchdown) <= set(run_requirements(req))
    assert not fails_requirements(rows, req).any()
    assert not not_judged(rows, req).any().any()


DESCENT_HEAD = '[study]\nname = "bad"\nseed = 1\nreplicates = 2\n[trajectory]\nkind = "descent"\n'


@pytest.mark.parametrize("text,key,allowed", [
    (DESCENT_HEAD + "touchdown_speed_m_s = 0.0\n", "trajectory.touchdown_speed_m_s", "> 0"),
    (DESCENT_HEAD + "touchdown_speed_m_s = -0.5\n", "trajectory.touchdown_speed_m_s", "> 0"),
    (DESCENT_HEAD + "leg_height_m = 30.0\n", "trajectory.leg_height_m", "start altitude"),
    (DESCENT_HEAD + "terminal_altitude_m = 1.0\n", "trajectory.terminal_altitude_m", "leg_height_m"),
    (DESCENT_HEAD + "[simulation]\nduration_s = 40.0\n", "simulation.duration_s", "nominal touchdown"),
    (DESCENT_HEAD + "landing_radius_m = 0.0\n", "trajectory.landing_radius_m", "> 0"),
    (DESCENT_HEAD + "landing_radius_m = -2.0\n", "trajectory.landing_radius_m", "> 0"),
    (DESCENT_HEAD + "[sweep]\nduration_s = [60.0, 45.0]\n", "sweep.duration_s", "nominal touchdown"),
], ids=["speed0", "speed<0", "legs", "terminal", "duration", "radius0", "radius<0", "swept_duration"])
def test_a_descent_that_cannot_land_is_refused_naming_its_key(tmp_path, monkeypatch, text, key, allowed):
    monkeypatch.chdir(tmp_path)
    assert_refused(tmp_path, text, key, allowed)


LANDS_BY_60 = DESCENT_HEAD + "[simulation]\nduration_s = 60.0\n[dispersions]\n"


@pytest.mark.parametrize("text,key,allowed", [
    (LANDS_BY_60 + 'touchdown_speed_m_s = { dist = "uniform", low = 0.05, high = 1.5 }\n',
     "dispersions.touchdown_speed_m_s", "nominal touchdown"),  # 0.05 m/s touches down at 136 s
    (LANDS_BY_60 + 'leg_height_m = { dist = "uniform", low = 1.0, high = 40.0 }\n',
     "dispersions.leg_height_m", "start altitude"),  # legs taller than the 30 m start
    (LANDS_BY_60 + 'terminal_altitude_m = { dist = "normal", mean = 3.0, std = 1.0 }\n',
     "dispersions.terminal_altitude_m", "at least leg_height_m"),  # 7 sigma below the legs
    (DESCENT_HEAD + '[dispersions]\nduration_s = { dist = "uniform", low = 40.0, high = 60.0 }\n',
     "dispersions.duration_s", "nominal touchdown"),
    (DESCENT_HEAD + '[dispersions]\ntouchdown_speed_m_s = { dist = "uniform", low = 0.5, high = 1.0 }\n'
     'duration_s = { dist = "uniform", low = 48.0, high = 60.0 }\n',
     "dispersions.touchdown_speed_m_s, dispersions.duration_s", "nominal touchdown"),
    (DESCENT_HEAD + '[sweep]\nleg_height_m = [1.2, 2.5]\n[dispersions]\n'
     'terminal_altitude_m = { dist = "truncnorm", mean = 6.0, std = 1.0, low = 2.0, high = 8.0 }\n',
     "dispersions.terminal_altitude_m", "leg_height_m = 2.5"),
], ids=["speed", "legs", "terminal", "duration", "corner", "second_case"])
def test_a_dispersed_descent_key_that_cannot_land_is_refused_naming_it(tmp_path, monkeypatch, text, key, allowed):
    """The corner: each alone lands beside its nominal partner (0.5 m/s by 60 s, by 48 s at 0.75 m/s), not
    together (49.6 s); the second case: 2 m is above the first case's legs, below the second's."""
    monkeypatch.chdir(tmp_path)
    assert_refused(tmp_path, text, key, allowed)


def test_a_touchdown_requirement_off_a_descent_is_said_not_judged_and_a_design_on_it_refused(tmp_path, capsys):
    from pipeline.cli import main
    from pipeline.spec.load import load_spec

    mixed = tmp_path / "mixed.toml"
    mixed.write_text('[study]\nname = "mixed"\nreplicates = 1\n[simulation]\nduration_s = 50.0\n'
                     '[sweep]\ntrajectory = ["circle", "descent"]\n')
    assert load_spec(mixed).requirements["td_vz_m_s_max"] == 1.5  # a descent case brings the gear's limits
    assert main(["expand", str(mixed)]) == 0
    assert "requirement td_vz_m_s_max = 1.5 is not judged on the runs of the circle cases" in capsys.readouterr().out
    rare = tmp_path / "rare.toml"
    rare.write_text('[study]\nname = "rare"\n[dispersions]\nmass_scale = { dist = "uniform", low = 0.9, high = 1.1 }\n'
                    '[rare_event]\nmethod = "importance"\nfailure = ["td_vz_m_s > 1.5"]\nsamples = 10\n'
                    'search_budget = 10\n')
    assert main(["expand", str(rare)]) == 2
    err = capsys.readouterr().err
    assert "rare_event.failure" in err and "no descent" in err


def test_defaults_false_drops_a_descents_default_requirements_and_the_frozen_spec_keeps_it(tmp_path):
    import tomli_w

    from pipeline.spec.document import resolved_document
    from pipeline.spec.load import load_spec

    head = '[study]\nname = "d"\nreplicates = 1\n[trajectory]\nkind = "descent"\n'
    spec_path = tmp_path / "only.toml"
    spec_path.write_text(head + "[requirements]\ndefaults = false\ntd_vz_m_s_max = 1.2\ntd_miss_m_max = 1.0\n")
    spec = load_spec(spec_path)
    assert spec.requirements == {"td_vz_m_s_max": 1.2, "td_miss_m_max": 1.0}
    frozen = tmp_path / "frozen.toml"
    frozen.write_bytes(tomli_w.dumps(resolved_document(spec)).encode())
    assert load_spec(frozen).requirements == spec.requirements
    # the circle's defaults alone, written out, are not a descent's: the frozen spec says defaults = false
    spec_path.write_text(head + "[requirements]\ndefaults = false\nmse_z_max = 1.0\nmax_tilt_deg_max = 30.0\n"
                         "osc_tilt_deg_max = 3.0\ngm_db_min = 6.0\npm_deg_min = 30.0\n")
    spec = load_spec(spec_path)
    frozen.write_bytes(tomli_w.dumps(resolved_document(spec)).encode())
    assert load_spec(frozen).requirements == spec.requirements and "td_vz_m_s_max" not in spec.requirements
    spec_path.write_text(head)
    assert load_spec(spec_path).requirements == default_requirements({"descent"})


def test_a_batch_that_mixes_descents_with_circles_and_hovers_flies_each_lane_as_alone():
    """A descending lane sends the whole batch through the descent loop (kernel.fly): the circle and the
    hover beside it must get the numbers they get alone, bit for bit (NaN equal to NaN)."""
    params = [RunParams(trajectory="circle", duration_s=50.0), RunParams(trajectory="hover", duration_s=50.0),
              RunParams(**DESCENDING), RunParams(mass_scale=1.1, **DESCENDING)]
    for together, p in zip(simulate_batch(params), params):
        alone = simulate(p)
        assert (together.status, together.cause) == (alone.status, alone.cause)
        np.testing.assert_equal(together.metrics, alone.metrics)


def test_touchdown_is_the_first_dynamics_step_at_or_below_the_leg_height():
    """A trace at the dynamics rate holds every step the vehicle flew: each above the legs, the last one
    step before touchdown and less than one step's fall (td_vz_m_s dt) above them."""
    p = RunParams(**DESCENDING)
    r = simulate(p, trace_hz=p.dynamics_hz)
    dt, last = 1.0 / p.dynamics_hz, r.trace.iloc[-1]
    assert (r.trace["z"] > LEG).all()
    assert last["t"] == pytest.approx(r.metrics["td_time_s"] - dt, abs=1e-9)
    assert 0.0 < last["z"] - LEG <= 1.01 * r.metrics["td_vz_m_s"] * dt


def test_a_descent_that_touched_down_ends_there_however_long_it_may_fly():
    """The fuel stops at touchdown: 50 s and 60 s of flight give the same run, every metric."""
    short, long = (simulate(RunParams(trajectory="descent", duration_s=d)) for d in (50.0, 60.0))
    assert short.status == long.status == "ok"
    np.testing.assert_equal(short.metrics, long.metrics)
