"""Beyond the paper: process noise, the oscillation metric and integral action (docs/model.md, "Process noise",
"Oscillation", "Integral action"); bad
options of those and of the estimator."""

import math

import numpy as np
import pytest

from analysis.margins.batched import many_margins
from analysis.margins.compute import loop_margins
from analysis.margins.hover import lateral_plant
from analysis.margins.linearise import run_loops
from analysis.margins.loops import double_integrator, lateral
from pipeline.cli import main
from pipeline.sim import RunParams, simulate
from pipeline.store.row import parameter_values

CONTROLLERS = ("linear", "geometric", "weighted_geometric")
PAPER_90DB = {"linear": 1.18, "geometric": 5.1, "weighted_geometric": 6.3}  # MSE z at 90 dB / noise-free
NOMINAL = parameter_values(RunParams())


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_process_noise_reproduces_the_papers_growth_at_90_db(controller):
    clean = simulate(RunParams(controller=controller))
    zero = simulate(RunParams(controller=controller, noise_model="process"))
    np.testing.assert_equal(zero.metrics, clean.metrics)  # no noise: the noise-free run, bit for bit (NaN equal)
    noisy = [simulate(RunParams(controller=controller, noise_model="process", sensor_snr_db=90.0,
                                thruster_snr_db=90.0, seed=s)).metrics["mse_z"] for s in range(6)]
    ratio = np.mean(noisy) / clean.metrics["mse_z"]
    assert ratio == pytest.approx(PAPER_90DB[controller], rel=0.3)
    measured = simulate(RunParams(controller=controller, sensor_snr_db=90.0, thruster_snr_db=90.0, seed=0))
    assert measured.metrics["mse_z"] / clean.metrics["mse_z"] < 1.01  # the measurement model barely moves


def test_process_noise_perturbs_the_flown_state_not_the_measurement():
    p = RunParams(trajectory="hover", noise_model="process", sensor_snr_db=40.0, duration_s=5.0, seed=3)
    r = simulate(p, trace_hz=10)
    assert r.metrics["max_err_m"] > 1e-3  # the state itself wanders
    again = simulate(p, trace_hz=10)
    np.testing.assert_equal(again.metrics, r.metrics)  # from the run's own generator: reproducible
    assert simulate(p.replace(seed=4)).metrics["max_err_m"] != r.metrics["max_err_m"]


def test_oscillation_is_zero_on_the_circle_and_degrees_in_a_limit_cycle():
    for c in CONTROLLERS:
        assert simulate(RunParams(controller=c)).metrics["osc_tilt_deg"] < 0.05
    # the gains study's kd_xy = 2.5 cells: margins say unstable, the geometric laws cycle, end ok
    cycle = simulate(RunParams(controller="geometric", kd_xy=2.5, sensor_snr_db=80.0, thruster_snr_db=80.0))
    assert cycle.status == "ok" and cycle.metrics["osc_tilt_deg"] >= 3.0
    x_loop = run_loops({**NOMINAL, "kd_xy": 2.5})["x"]
    assert not loop_margins(x_loop)["stable"]


def test_oscillation_is_the_tilt_spread_over_the_last_20_seconds():
    r = simulate(RunParams(controller="geometric", kd_xy=2.5, duration_s=60.0), trace_hz=10)
    t = r.trace
    tilt = np.degrees(np.arccos(np.cos(t["phi"]) * np.cos(t["theta"])))  # b3 . a3 = cos phi cos theta
    last = tilt[t["t"] >= 60.0 - 20.0]
    assert r.metrics["osc_tilt_deg"] == pytest.approx(math.sqrt(2) * np.std(last), rel=1e-9)


def test_integral_action_removes_the_offset_of_a_15_percent_mass_error():
    pd_law = simulate(RunParams(trajectory="hover", mass_scale=1.15)).metrics["mse_z"]
    pid = simulate(RunParams(trajectory="hover", mass_scale=1.15, ki_z=0.2)).metrics["mse_z"]
    assert pd_law >= 10 * pid
    # the clamp: |ki int e| <= i_limit; a 15% mass error needs g 0.15 = 0.56 m/s^2, a 0.2 limit leaves an offset
    clamped = simulate(RunParams(trajectory="hover", mass_scale=1.15, ki_z=0.2, i_limit_m_s2=0.2,
                                 duration_s=100.0), trace_hz=10)
    offset = clamped.trace["z"].iloc[-1] - 20.0
    assert offset == pytest.approx(-(3.711 * 0.15 - 0.2) / 0.64, rel=1e-3)  # kp_z e = g dm - limit


def test_the_vertical_loop_with_integral_action_has_the_hand_derived_closed_loop():
    b, kp, kd, ki, T = 1.0 / 1.1, 0.64, 1.44, 0.2, 0.5
    c, d, a = b * T * T / 2, b * T, kp + ki * T
    # state (z, v, I_(k-1)), u = -(kp + ki T) z - kd v + ki I_(k-1), I_k = I_(k-1) - T z
    by_hand = np.array([[1 - c * a, T - c * kd, c * ki], [-d * a, 1 - d * kd, d * ki], [-T, 0.0, 1.0]])
    loop = double_integrator(b, kp, kd, T, ki)
    np.testing.assert_allclose(loop.closed(), by_hand, atol=1e-15)
    assert loop_margins(loop)["stable"] == bool(np.max(np.abs(np.linalg.eigvals(by_hand))) < 1)
    loops = run_loops({**NOMINAL, "mass_scale": 1.1, "ki_z": ki, "ki_xy": 0.02})
    assert loops["z"].A.shape == (3, 3) and loops["x"].A.shape == (5, 5)
    # the integrator costs phase: less phase margin than the PD loop
    assert loop_margins(loops["z"])["pm_deg"] < loop_margins(double_integrator(b, kp, kd, T))["pm_deg"]


def test_the_margins_of_loops_with_integral_action_agree_with_python_control():
    from test_margins import assert_same_margins

    x = lateral_plant(NOMINAL, "x")
    loops = [loop for ki in (0.05, 0.2, 0.6) for loop in (
        double_integrator(1.0, 0.64, 1.44, 0.5, ki), lateral(x, 4.0, 3.6, 0.16, 0.72, 0.1, 0.5, ki / 10))]
    for loop, fast in zip(loops, many_margins(loops)):
        assert_same_margins(fast, loop_margins(loop), str(loop.A.shape))


@pytest.mark.parametrize("text,key", [
    ("[controller]\nki_z = -0.1\n", "controller.ki_z"),
    ("[controller]\ni_limit_m_s2 = 0.0\n", "controller.i_limit_m_s2"),
    ('[noise]\nmodel = "procces"\n', "noise.model"),
    ('[noise]\nmodle = "process"\n', "noise.modle"),
    ('[controller]\nestimator = "kalmann"\n', "controller.estimator"),
    ("[controller]\nkalman_accel_m_s2 = 0.0\n", "controller.kalman_accel_m_s2"),
    ("[controller]\nkalman_ang_accel_rad_s2 = -1.0\n", "controller.kalman_ang_accel_rad_s2"),
])
def test_bad_fidelity_options_exit_2_naming_the_key(tmp_path, capsys, text, key):
    spec = tmp_path / "bad.toml"
    spec.write_text('[study]\nname = "bad"\n' + text)
    assert main(["expand", str(spec)]) == 2
    assert key in capsys.readouterr().err
    assert not (tmp_path / "data").exists()
