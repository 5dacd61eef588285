"""Whole runs of the simulator: hover, the circle, noise, seeds, divergence and perturbations."""

import math

import numpy as np
import pandas as pd
import pytest

from pipeline.sim import ParamError, RunParams, simulate
from pipeline.sim.codes import TRACE_COLUMNS
from pipeline.vocabulary import TOUCHDOWN_METRICS

CONTROLLERS = ["linear", "geometric", "weighted_geometric"]
G = 3.711


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_hover_without_noise_holds_position_at_98729_n(controller):
    r = simulate(RunParams(controller=controller, trajectory="hover", duration_s=20.0), trace_hz=10)
    assert r.status == "ok" and r.cause == ""
    assert r.metrics["max_err_m"] < 1e-9
    thrusts = r.trace[[f"thrust_{i}" for i in range(8)]].to_numpy()
    np.testing.assert_allclose(thrusts, 987.29, atol=0.005)
    # fuel of a hover: the canted engines burn m g t / (cos 20 deg Isp g0)
    expected = 2000 * G * 20 / (math.cos(math.radians(20.0)) * 220 * 9.80665)
    assert r.metrics["fuel_kg"] == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_each_controller_tracks_the_circle(controller):
    r = simulate(RunParams(controller=controller))
    assert r.status == "ok"
    assert r.metrics["t_end_s"] == pytest.approx(100.0)
    assert r.metrics["max_err_m"] < 5.0  # the velocity jump at t = 0
    assert r.metrics["final_err_m"] < 1.0
    assert 10.0 < r.metrics["max_tilt_deg"] < 30.0  # the paper: within +-20 deg or so
    assert r.metrics["mse_x"] < 1.0 and r.metrics["mse_y"] < 1.0


def test_vertical_error_orders_linear_geometric_weighted():
    mse_z = {c: simulate(RunParams(controller=c)).metrics["mse_z"] for c in CONTROLLERS}
    assert mse_z["linear"] > mse_z["geometric"] > mse_z["weighted_geometric"]


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_perturbed_mass_gives_the_pd_steady_offset(controller):
    """A PD law without integral action settles g dm/m / Kp_z below the target."""
    p = RunParams(controller=controller, trajectory="hover", mass_scale=1.1, duration_s=60.0)
    r = simulate(p, trace_hz=10)
    offset = r.trace["z"].iloc[-1] - p.altitude_m
    assert offset == pytest.approx(-G * 0.1 / p.kp_z, rel=1e-6)


def test_same_seed_is_bit_identical_and_another_seed_differs():
    p = RunParams(controller="geometric", sensor_snr_db=40.0, thruster_snr_db=40.0, duration_s=20.0, seed=7)
    a, b = simulate(p, trace_hz=20), simulate(p, trace_hz=20)
    np.testing.assert_equal(a.metrics, b.metrics)  # NaN (osc_tilt_deg below 40 s) equal to NaN
    assert a.trace.equals(b.trace)
    c = simulate(p.replace(seed=8))
    assert c.metrics["mse_z"] != a.metrics["mse_z"]


def test_noise_degrades_tracking_and_each_group_can_be_set_apart():
    base = RunParams(controller="weighted_geometric", duration_s=30.0, seed=3)
    clean = simulate(base).metrics["mse_z"]
    sensor = simulate(base.replace(sensor_snr_db=20.0)).metrics["mse_z"]
    thruster = simulate(base.replace(thruster_snr_db=20.0)).metrics["mse_z"]
    absolute = simulate(base.replace(position_sigma_m=0.5)).metrics["mse_z"]
    assert sensor > 10 * clean and absolute > 10 * clean
    assert thruster > 1.5 * clean  # eight engines average out much of it
    assert len({sensor, thruster, absolute}) == 3


def test_unstable_gains_are_caught_as_diverged():
    r = simulate(RunParams(controller="linear", kp_xy=1.0))
    assert r.status == "diverged"
    assert r.cause == "tilt limit exceeded"
    assert r.metrics["t_end_s"] < 100.0
    assert r.metrics["max_tilt_deg"] > 80.0
    assert math.isnan(r.metrics.pop("osc_tilt_deg"))  # it flew less than 40 s
    assert all(math.isnan(r.metrics.pop(m)) for m in TOUCHDOWN_METRICS)  # a circle has no touchdown
    assert all(math.isfinite(v) for v in r.metrics.values())


def test_falling_below_the_ground_is_diverged():
    r = simulate(RunParams(trajectory="hover", altitude_m=0.5, mass_scale=1.5, duration_s=30.0))
    assert (r.status, r.cause) == ("diverged", "altitude below 0")


def test_low_thrust_limit_saturates_the_velocity_jump():
    r = simulate(RunParams(controller="linear", thrust_max_n=1100.0, duration_s=20.0))
    assert 0.0 < r.metrics["sat_frac"] < 1.0
    assert simulate(RunParams(controller="linear", duration_s=20.0)).metrics["sat_frac"] == 0.0


def test_trace_columns_and_rate():
    r = simulate(RunParams(duration_s=10.0), trace_hz=20)
    assert list(r.trace.columns) == list(TRACE_COLUMNS)
    assert len(r.trace) == 200
    np.testing.assert_allclose(np.diff(r.trace["t"]), 0.05)
    assert simulate(RunParams(duration_s=1.0)).trace is None


def test_a_coarser_dynamics_rate_changes_little():
    fine = simulate(RunParams(controller="geometric", duration_s=30.0)).metrics["mse_x"]
    coarse = simulate(RunParams(controller="geometric", duration_s=30.0, dynamics_hz=1000)).metrics["mse_x"]
    assert coarse == pytest.approx(fine, rel=1e-3)


@pytest.mark.parametrize("change,name", [
    ({"attitude_hz": 7}, "attitude_hz"),
    ({"position_hz": 3}, "position_hz"),
    ({"mass_kg": -1.0}, "mass_kg"),
    ({"thrust_min_n": 4000.0}, "thrust_min_n"),
    ({"inertia_scale": (1.0, 0.0, 1.0)}, "inertia_scale"),
    ({"controller": "pid"}, "controller"),
    ({"kp_z": float("nan")}, "kp_z"),
])
def test_invalid_parameters_name_the_parameter(change, name):
    with pytest.raises(ParamError) as err:
        RunParams(**change)
    assert err.value.name == name


def test_an_inertia_no_rigid_body_can_have_is_refused():
    with pytest.raises(ParamError, match="triangle inequality") as err:
        RunParams(inertia_scale=(0.7, 0.7, 1.3))
    assert err.value.name == "inertia_scale"


def test_explicit_engine_rows_fly_like_the_generated_msl_geometry():
    from pipeline.sim.engines import msl_engines

    e = msl_engines()
    custom = RunParams(engine_geometry="custom", engine_positions_m=e.positions.tolist(),
                       engine_directions=e.directions.tolist(), duration_s=10.0, sensor_snr_db=40.0)
    generated = RunParams(duration_s=10.0, sensor_snr_db=40.0)
    np.testing.assert_equal(simulate(custom).metrics, simulate(generated).metrics)
    with pytest.raises(ParamError) as err:
        RunParams(engine_geometry="custom")
    assert err.value.name == "engine_positions_m"


def mixed_runs() -> list:
    """Eleven runs of one timing that differ in everything else, two of them diverging."""
    runs = []
    for i, controller in enumerate(CONTROLLERS * 3):
        runs.append(RunParams(controller=controller, duration_s=8.0, seed=i, mass_scale=0.9 + 0.03 * i,
                              inertia_scale=(1.0, 1.0 + 0.02 * i, 1.0), sensor_snr_db=[math.inf, 40.0, 25.0][i % 3],
                              thruster_snr_db=[math.inf, 30.0][i % 2], trajectory=["circle", "hover"][i % 2],
                              radius_m=8.0 + i))
    runs[3] = RunParams(controller="linear", kp_xy=1.0, duration_s=8.0)  # tilts past 80 deg at 4.9 s
    runs.append(RunParams(duration_s=8.0, mass_scale=1e-300))  # not finite at the first step
    runs.append(RunParams(duration_s=8.0, kd_xy=0.05, position_sigma_m=0.2, seed=99))
    return runs


@pytest.mark.parametrize("size", [1, 3, 4, 5, 8, 11])
def test_a_run_in_a_batch_is_bit_for_bit_the_run_flown_alone(size):
    from pipeline.sim.flight import simulate_batch

    runs = mixed_runs()[:size]
    together = simulate_batch(runs, trace_hz=10)
    for p, r in zip(runs, together):
        alone = simulate(p, trace_hz=10)
        np.testing.assert_equal((r.status, r.cause, r.metrics), (alone.status, alone.cause, alone.metrics))
        pd.testing.assert_frame_equal(r.trace, alone.trace)
    if size == 11:
        assert {r.cause for r in together} >= {"state not finite", "tilt limit exceeded", ""}


def test_a_state_that_is_not_finite_stops_the_run_uncounted():
    r = simulate(RunParams(mass_scale=1e-300, duration_s=1.0))
    assert (r.status, r.cause) == ("diverged", "state not finite")
    assert r.metrics["t_end_s"] == pytest.approx(1 / 5000)  # the first step
    assert r.metrics["mse_z"] == 0.0 and r.metrics["max_err_m"] == 0.0  # the step is not counted


def test_the_noise_draws_come_in_the_documented_order():
    """docs/choices.md, "Noise draws": every update's 12 sensor normals, then every update's 8
    thruster normals, from default_rng(seed); process noise continues from the same generator."""
    from pipeline.sim.flight import prepare, timing

    p = RunParams(duration_s=1.0, seed=5, sensor_snr_db=40.0, thruster_snr_db=40.0, noise_model="process")
    lane = prepare(p, timing(p, 0))
    rng = np.random.default_rng(5)
    n = 10  # attitude updates in 1 s at 10 Hz
    np.testing.assert_array_equal(lane["sensor_z"], rng.standard_normal((n, 12)))
    np.testing.assert_array_equal(lane["thrust_z"], rng.standard_normal((n, 8)))
    assert lane["rng"].bit_generator.state == rng.bit_generator.state  # where the process noise goes on


def test_the_lane_loop_vectorises():
    """The dynamics step over the lanes of a batch compiles to SIMD code (a batch then costs well
    under W runs flown alone); an effect function inlined into it can silently stop that (numba's
    max and min did, called from metrics.accumulate)."""
    import re

    from pipeline.sim import lanes as ln
    from pipeline.sim.kernel import advance, advance_descent

    for loop in (advance, advance_descent):
        A, N = np.zeros(ln.ROWS * ln.W), np.zeros(ln.NOISE * ln.W)
        loop(A, N, 0, 0, 1, ln.W, 2e-4)
        assert re.search(r"<\d+ x double>", loop.inspect_llvm(loop.signatures[0]))
