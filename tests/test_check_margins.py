"""`pipeline check-margins` and what it rests on: every loop's gain margin against the edge of
stability that the flown vehicle finds when that loop's gains are scaled (docs/model.md, "The flown
edge of stability")."""

import math

import numpy as np
import pandas as pd
import pytest

from analysis.margins.filtered import steady_gain
from analysis.margins.flown import (EARLY_S, FLIGHT_S, FILTER_SCALE, GROUPS, POINTS, REFINE_ROUNDS, STEP_DB,
                                    WINDOW_S, Verdict, flown_edges, hover_flight, narrowed, next_grid, verdict)
from analysis.margins.linearise import run_loops
from analysis.margins.table import margins_table
from conftest import cli
from pipeline.sim import RunParams
from pipeline.store.row import parameter_values

CONTROLLERS = ("linear", "geometric", "weighted_geometric")
PAIRED = ((0.8, 0.8), (1.0, 1.0), (1.25, 1.25))  # (true mass, true inertia) / nominal

SPEC = """
[study]
name = "edges"
seed = 3
replicates = 1
[trajectory]
kind = "hover"
[sweep]
controller = ["linear", "geometric"]
mass_scale = [0.8, 1.25]
"""


@pytest.mark.slow
def test_every_loops_gain_margin_is_within_half_a_db_of_the_edge_the_flown_vehicle_finds():
    """Each controller at true mass and inertia 0.8, 1 and 1.25 of nominal, and two runs that fly
    the Kalman filter with integral action: the stored gm_db of every loop (analysis/margins.parquet's
    numbers) against the bisected edge of its gains' flights. Before the lateral loops had their
    law's mass effect and the canted engines' force, x was 3 dB off at 0.8 (linear law)."""
    plants = [RunParams(controller=c, trajectory="hover", mass_scale=m, inertia_scale=j)
              for c in CONTROLLERS for m, j in PAIRED]
    plants += [RunParams(controller="linear", estimator="kalman", sensor_snr_db=20.0, thruster_snr_db=20.0,
                         ki_z=0.2, ki_xy=0.02, mass_scale=0.8, inertia_scale=1.25),
               RunParams(controller="weighted_geometric", estimator="kalman", sensor_snr_db=30.0,
                         thruster_snr_db=30.0, mass_scale=1.25, inertia_scale=0.8)]
    runs = pd.DataFrame([{"run_id": str(i), **parameter_values(p)} for i, p in enumerate(plants)])
    gm = margins_table(runs, jobs=1).set_index(["run_id", "loop"])["gm_db"]
    for i, edges in enumerate(flown_edges(plants, jobs=2)):
        for group in GROUPS:
            edge = edges[group.name]
            assert edge.lost_db - edge.stable_db < 0.05, (i, group.name, edge)
            for loop in group.loops:
                assert edge.db == pytest.approx(gm[(str(i), loop)], abs=0.5), (plants[i], loop, edge)


@pytest.mark.slow
def test_the_command_prints_each_gain_groups_edge_beside_gm_db_and_stores_nothing(write_spec, tmp_path):
    spec = write_spec(SPEC)
    done = cli("check-margins", str(spec), "--sample", "1", "--jobs", "2", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith("edges: 1 sampled plants, each flown as a 600 s hover")
    for group in ("lateral", "vertical", "attitude", "yaw"):
        assert sum(f" {group} " in line for line in lines) == 1, done.stdout
    assert lines[-1].startswith("largest |flown edge - gm_db|: ")
    assert float(lines[-1].split(": ")[1].split(" dB")[0]) < 0.5
    assert list(tmp_path.iterdir()) == [spec]


@pytest.mark.parametrize("args, text", [
    (["--sample", "0"], "argument --sample: must be >= 1, got 0"),
    (["--jobs", "two"], "argument --jobs: must be a whole number, got 'two'"),
])
def test_bad_options_exit_2_naming_the_option(write_spec, tmp_path, args, text):
    spec = write_spec(SPEC)
    done = cli("check-margins", str(spec), *args, cwd=tmp_path)
    assert done.returncode == 2 and text in done.stderr
    assert list(tmp_path.iterdir()) == [spec]


def test_a_bad_spec_exits_2_naming_the_key_and_writes_nothing(write_spec, tmp_path):
    spec = write_spec(SPEC.replace('kind = "hover"', 'kind = "hoover"'))
    done = cli("check-margins", str(spec), cwd=tmp_path)
    assert done.returncode == 2 and "trajectory" in done.stderr and "hoover" in done.stderr
    assert list(tmp_path.iterdir()) == [spec]
    missing = cli("check-margins", str(tmp_path / "none.toml"), cwd=tmp_path)
    assert missing.returncode == 2 and "none.toml" in missing.stderr


def trace(error: np.ndarray, t: np.ndarray) -> pd.DataFrame:
    """A flight's trace at hover whose x error is ``error``, every other error zero."""
    zero = np.zeros_like(t)
    return pd.DataFrame({"t": t, "x": error, "x_d": zero, "y": zero, "y_d": zero, "z": 20.0 + zero,
                         "z_d": 20.0 + zero, "phi": zero, "theta": zero, "psi": zero})


def test_a_flight_is_lost_when_an_error_grows_tenfold_diverges_or_saturates():
    t = np.arange(0.0, FLIGHT_S, 0.1)
    wobble = np.sin(2.0 * np.pi * 0.3 * t)
    for growth, lost in ((9.0, False), (11.0, True)):
        # a spread that grows exponentially by ``growth`` from the early window to the last
        rate = math.log(growth) / (FLIGHT_S - WINDOW_S - EARLY_S)
        v = verdict("ok", "", 0.0, trace(1e-4 * wobble * np.exp(rate * t), t))
        assert v.lost is lost and (v.why.startswith("x grew") if lost else v.why == ""), (growth, v)
    assert verdict("ok", "", 0.0, trace(1e-4 * wobble, t)) == Verdict(False, "")  # stationary
    assert verdict("diverged", "tilt limit exceeded", 0.0, None) == Verdict(True, "diverged (tilt limit exceeded)")
    assert verdict("ok", "", 0.01, None) == Verdict(True, "saturated")


@pytest.mark.parametrize("edge_db", [0.7, 9.3, 17.55, 45.1])
def test_the_search_brackets_an_edge_to_within_a_fortieth_of_a_db(edge_db):
    """The scan and the refinement against an oracle flight that is lost past ``edge_db``, and
    kept again far past it (a bounded limit cycle that no growth shows), which must not count."""
    def fly(grid):
        return [Verdict(edge_db < db < edge_db + 6.0, "lost") for db in grid]

    edge, refined, rounds = None, 0, 0
    while (grid := next_grid(edge, refined)) is not None:
        assert len(grid) == POINTS and (edge is None or edge.lost_db is None or
                                        edge.stable_db < grid.min() <= grid.max() < edge.lost_db)
        refined += edge is not None and edge.lost_db is not None
        edge, rounds = narrowed(edge, grid, fly(grid)), rounds + 1
    assert edge.stable_db < edge_db < edge.lost_db and edge.lost_db - edge.stable_db == pytest.approx(
        STEP_DB / (POINTS + 1) ** REFINE_ROUNDS)
    assert rounds == int(edge_db // (STEP_DB * POINTS)) + 1 + REFINE_ROUNDS


def test_a_search_lost_at_its_own_gains_or_never_lost_says_so():
    lost = narrowed(None, next_grid(None, 0), [Verdict(True, "saturated")] * POINTS)
    assert lost.stable_db is None and lost.db == -math.inf and next_grid(lost, 0) is None
    edge = None
    while (grid := next_grid(edge, 0)) is not None:
        edge = narrowed(edge, grid, [Verdict(False, "")] * POINTS)
    assert edge.lost_db is None and edge.db == math.inf and edge.stable_db == 46.0


def test_a_filtered_runs_test_hover_flies_the_filter_its_loops_were_built_with():
    """Sensor sigmas and filter process noise times FILTER_SCALE: the same steady-state gain (a
    function of their ratio), so the test hover's loops are the run's, at a tiny excitation."""
    p = RunParams(estimator="kalman", sensor_snr_db=25.0, thruster_snr_db=25.0, mass_scale=1.1, ki_z=0.1)
    flight = hover_flight(p)
    assert flight.trajectory == "hover" and flight.duration_s == FLIGHT_S and math.isinf(flight.sensor_snr_db)
    assert flight.kalman_accel_m_s2 == pytest.approx(FILTER_SCALE * p.kalman_accel_m_s2)
    np.testing.assert_allclose(steady_gain(0.1, 0.1 * FILTER_SCALE, 4e-2 * FILTER_SCALE ** 2, 1e-3 * FILTER_SCALE ** 2),
                               steady_gain(0.1, 0.1, 4e-2, 1e-3), rtol=1e-9)
    ours, flown = run_loops(parameter_values(p)), run_loops(parameter_values(flight))
    for name in ours:
        np.testing.assert_allclose(flown[name].closed(), ours[name].closed(), rtol=1e-7, atol=1e-12, err_msg=name)
