"""Stability margins against hand-derived values, the library pitfall, and the simulator."""

import math
import warnings
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from conftest import examples
from scipy import signal

from analysis.margins.compute import loop_margins
from analysis.margins.hover import LateralPlant, cant_force, lateral_plant
from analysis.margins.linearise import run_loops
from analysis.margins.loops import double_integrator, lateral
from analysis.margins.table import margins_table
from pipeline.sim import ParamError, RunParams, simulate
from pipeline.store.row import parameter_values


def plant(**changes) -> dict:
    """The stored columns of a run with these parameters: what the loops are built from."""
    return parameter_values(RunParams(**changes))


NOMINAL = plant()


def frequency_sweep_pm(loop, n=200_001) -> float:
    """Phase margin from a dense sweep of L(e^{jwT}) = K (zI - A)^-1 B up to the Nyquist frequency."""
    w = np.linspace(1e-4, math.pi / loop.T, n)
    z = np.exp(1j * w * loop.T)
    A, B, K = loop.A, loop.B, loop.K
    L = np.array([(K @ np.linalg.solve(zi * np.eye(len(A)) - A, B))[0, 0] for zi in z[::50]])
    i = np.argmin(np.abs(np.abs(L) - 1.0))
    return 180.0 + math.degrees(np.angle(L[i]))


def test_nominal_roll_loop_gain_margin_is_2_over_kd_t():
    m = loop_margins(run_loops(NOMINAL)["roll"])
    assert m["stable"]
    assert m["gm_db"] == pytest.approx(20 * math.log10(2 / (3.6 * 0.1)), abs=1e-6)  # 14.89 dB
    assert m["gm_db"] == pytest.approx(14.89, abs=0.005)
    assert m["wpc_rad_s"] == pytest.approx(math.pi / 0.1)  # the crossing is at z = -1


def test_python_control_misses_that_gain_margin_and_we_do_not_report_its_value():
    m = loop_margins(run_loops(NOMINAL)["roll"])
    assert m["gm_db_control"] < -100  # the library's ~1e-10, the documented pitfall
    assert abs(m["gm_db"] - m["gm_db_control"]) > 100


def test_phase_margin_matches_a_frequency_sweep():
    for name in ("roll", "z", "x"):
        loop = run_loops(NOMINAL)[name]
        assert loop_margins(loop)["pm_deg"] == pytest.approx(frequency_sweep_pm(loop), abs=0.2), name


def test_a_root_near_the_unit_circle_where_the_gain_is_not_1_is_no_crossover():
    """The |L| = 1 polynomial of this integral lateral loop has a root within python-control's
    filter of the circle at 0.096 rad/s where |L| is 4.8: the stored path once took it for the
    crossover (pm 32.4 deg). A dense sweep finds one crossover, at 0.628 rad/s, pm 43.4 deg."""
    from analysis.margins.batched import many_margins

    loop = run_loops(plant(controller="geometric", mass_scale=1.5, inertia_scale=(1.5, 1.0, 1.0), kp_xy=0.0625,
                           kd_xy=1.0, ki_xy=0.01))["y"]
    fast = many_margins([loop])[0]
    assert fast["pm_deg"] == pytest.approx(frequency_sweep_pm(loop), abs=0.2)
    assert fast["wgc_rad_s"] == pytest.approx(0.628, abs=1e-3)


def test_the_disk_margin_sees_the_dip_where_a_root_nears_the_circle():
    """Such a root marks a dip of 1 / |S - 1/2| (here 0.130 at 0.160 rad/s) that the coarse grid
    misses when it is seeded at the crossovers alone (it then gave 0.235): the least of a dense
    sweep is the stored disk margin."""
    from analysis.margins.batched import many_margins

    loop = run_loops(plant(controller="geometric", mass_scale=1.25, kp_xy=0.0234375, kd_xy=2.0, ki_xy=0.05))["x"]
    n = 200_000
    w = np.geomspace(1e-5, math.pi / loop.T, n)
    res = np.exp(1j * w * loop.T)[:, None, None] * np.eye(len(loop.A)) - loop.A
    L = (loop.K @ np.linalg.solve(res, np.broadcast_to(loop.B, (n, len(loop.A), 1))))[:, 0, 0]
    dense = float(np.min(1.0 / np.abs(1.0 / (1.0 + L) - 0.5)))
    assert dense == pytest.approx(0.1302, abs=1e-4)
    assert many_margins([loop])[0]["disk_margin"] == pytest.approx(dense, rel=1e-4)


def test_lateral_gain_margin_agrees_with_the_library_away_from_nyquist():
    m = loop_margins(run_loops(NOMINAL)["x"])
    assert m["gm_db"] == pytest.approx(m["gm_db_control"], abs=1e-6)
    assert m["wpc_rad_s"] < math.pi / 0.5


def test_a_loop_made_unstable_on_purpose_is_flagged():
    loop = double_integrator(1.0, 4.0, 25.0, 0.1)  # Kd T = 2.5 > 2
    m = loop_margins(loop)
    assert m["stable"] is False
    assert m["gm_db"] == pytest.approx(20 * math.log10(2 / 2.5), abs=1e-6)  # negative: reduce the gain
    assert math.isnan(m["disk_margin"])


def test_a_heavier_true_inertia_raises_the_gain_margin_by_its_ratio():
    m = loop_margins(run_loops({**NOMINAL, "inertia_scale_xx": 1.2})["roll"])
    assert m["gm_db"] == pytest.approx(20 * math.log10(2 * 1.2 / 0.36), abs=1e-6)


def test_lifting_the_inner_loop_equals_five_inner_steps():
    kp, kd, T, g, b, c = 4.0, 3.6, 0.1, 3.711, 1 / 1.1, 0.18
    loop = lateral(LateralPlant(b, g, c, 1 / (1.2 * g), 1.2 * g), kp, kd, 0.16, 0.72, T, 0.5)
    x0, theta_d = np.array([0.3, -0.1, 0.02, 0.01]), 0.05
    # step the sampled plant at 10 Hz by hand: (x, v, theta, q) with the commanded angular
    # acceleration held; x'' = g theta + c alpha (the canted engines), theta'' = b alpha
    x = x0.copy()
    for _ in range(5):
        acc = kp * (theta_d - x[2]) - kd * x[3]
        th, q = x[2], x[3]
        x = np.array([x[0] + x[1] * T + g * (th * T**2 / 2 + q * T**3 / 6 + b * acc * T**4 / 24) + c * acc * T**2 / 2,
                      x[1] + g * (th * T + q * T**2 / 2 + b * acc * T**3 / 6) + c * acc * T,
                      th + q * T + b * acc * T**2 / 2, q + b * acc * T])
    np.testing.assert_allclose(loop.A @ x0 + loop.B[:, 0] * theta_d, x, atol=1e-12)
    np.testing.assert_allclose(loop.K, [[0.16 / (1.2 * g), 0.72 / (1.2 * g), 0.0, 0.0]], rtol=1e-15)


def test_margins_predict_what_the_simulator_does():
    rows = []
    for kp_xy in (0.16, 1.0):
        p = RunParams(controller="linear", kp_xy=kp_xy)
        rows.append({"run_id": f"k{kp_xy}", **parameter_values(p), "status": simulate(p).status})
    runs = pd.DataFrame(rows)
    m = margins_table(runs, jobs=1)
    stable = m.groupby("run_id")["stable"].all()
    assert stable["k0.16"] and runs.loc[0, "status"] == "ok"
    assert not stable["k1.0"] and runs.loc[1, "status"] == "diverged"
    assert set(m["loop"]) == {"roll", "pitch", "yaw", "z", "x", "y"}


def test_disk_margin_grid_finds_the_sharp_peak_of_a_lightly_damped_loop():
    """A loop with PM ~ 0.1 deg: its |S| peak is narrower than any coarse grid step."""
    import control

    loop = run_loops({**NOMINAL, "kp_xy": 0.6, "kd_xy": 1.4})["x"]
    m = loop_margins(loop)
    assert m["stable"] and m["pm_deg"] < 5.0
    L = control.ss(loop.A, loop.B, loop.K, 0, dt=loop.T)
    dense = control.disk_margins(L, np.geomspace(1e-3 * math.pi / loop.T, math.pi / loop.T, 20000))[0]
    assert m["disk_margin"] == pytest.approx(dense, rel=0.01)


def swept_crossover(loop, n=100_000) -> tuple[float, float, float]:
    """The most critical gain crossover (smallest |PM|) of a dense log sweep of L(e^{jwT}) up to
    the Nyquist frequency, each |L| = 1 sign change refined linearly, and the least disk margin
    1 / |S - 1/2| on the sweep: (pm_deg, wgc_rad_s, disk_margin)."""
    w = np.geomspace(1e-5, math.pi / loop.T, n)
    res = np.exp(1j * w * loop.T)[:, None, None] * np.eye(len(loop.A)) - loop.A
    L = (loop.K @ np.linalg.solve(res, np.broadcast_to(loop.B, (n, len(loop.A), 1))))[:, 0, 0]
    d = np.abs(L) - 1.0
    best = (math.inf, math.nan)
    for i in np.flatnonzero(np.sign(d[:-1]) != np.sign(d[1:])):
        f = d[i] / (d[i] - d[i + 1])
        pm = (math.degrees(np.angle(L[i] + f * (L[i + 1] - L[i]))) % 360.0) - 180.0
        if abs(pm) < abs(best[0]):
            best = (pm, w[i] + f * (w[i + 1] - w[i]))
    return (*best, float(np.min(1.0 / np.abs(1.0 / (1.0 + L) - 0.5))))


def swept_phase_crossings(loop, n=100_000) -> np.ndarray:
    """|L| at every phase crossover (L real and negative) of a dense log sweep of L(e^{jwT}) up to
    the Nyquist frequency, each sign change of Im L refined linearly."""
    w = np.geomspace(1e-5, math.pi / loop.T, n)
    res = np.exp(1j * w * loop.T)[:, None, None] * np.eye(len(loop.A)) - loop.A
    L = (loop.K @ np.linalg.solve(res, np.broadcast_to(loop.B, (n, len(loop.A), 1))))[:, 0, 0]
    i = np.flatnonzero(np.sign(L.imag[:-1]) != np.sign(L.imag[1:]))
    f = L.imag[i] / (L.imag[i] - L.imag[i + 1])
    at = L[i] + f * (L[i + 1] - L[i])
    return np.abs(at[at.real < 0])


def assert_same_margins(fast: dict, lib: dict, where: str, loop=None) -> None:
    """The batched margins of a loop against python-control's (compute.loop_margins). Where the
    two phase margins differ, a dense frequency sweep of ``loop`` decides: the batched one must be
    the sweep's (python-control's polynomial route can take a root near the unit circle where |L|
    is not 1 for a crossover), and the crossover columns are then held to the sweep."""
    assert fast["stable"] == lib["stable"], where
    if loop is not None and math.isfinite(lib["pm_deg"]) and abs(fast["pm_deg"] - lib["pm_deg"]) > 0.1:
        pm, wgc, disk = swept_crossover(loop)
        assert fast["pm_deg"] == pytest.approx(pm, abs=0.1), (where, "pm_deg against the sweep", fast["pm_deg"], pm)
        assert fast["wgc_rad_s"] == pytest.approx(wgc, rel=1e-3), (where, "wgc against the sweep")
        # the disk margin's search starts at other frequencies then: the sweep's least, to 1%
        if fast["stable"]:
            assert fast["disk_margin"] == pytest.approx(disk, rel=0.01), (where, "disk_margin", fast["disk_margin"], disk)
        lib = {**lib, **{c: fast[c] for c in ("pm_deg", "wgc_rad_s", "delay_margin_s", "disk_margin")}}
    if loop is not None and fast["stable"] and fast["disk_margin"] != pytest.approx(lib["disk_margin"], rel=1e-6):
        # the batched search also starts where a root nears the circle, and so can find a dip the
        # library's search (started at its crossovers) misses: the sweep's least decides, to 1%
        disk = swept_crossover(loop)[2]
        assert fast["disk_margin"] == pytest.approx(disk, rel=0.01), (where, "disk_margin", fast["disk_margin"], disk)
        lib = {**lib, "disk_margin": fast["disk_margin"]}
    # the delay margin is PM / w_gc: PM's 0.1 deg over w_gc (two crossovers a hair apart may swap)
    delay_tol = math.radians(0.1) / lib["wgc_rad_s"] if math.isfinite(lib["wgc_rad_s"]) else 1e-4
    for col, tol in (("gm_db", 0.01), ("gm_low_db", 0.01), ("pm_deg", 0.1), ("wgc_rad_s", 1e-6),
                     ("wpc_rad_s", 1e-6), ("delay_margin_s", delay_tol), ("disk_margin", 1e-6)):
        a, b = fast[col], lib[col]
        if math.isnan(b) or math.isinf(b):
            assert a == b or (math.isnan(a) and math.isnan(b)), (where, col, a, b)
        else:
            assert a == pytest.approx(b, abs=tol, rel=tol), (where, col, a, b)
    a, b = fast["gm_db_control"], lib["gm_db_control"]
    if math.isfinite(b) and b > -100:
        assert a == pytest.approx(b, abs=0.01), (where, "gm_db_control", a, b)
    elif b == math.inf and math.isfinite(a) and a > -100 and loop is not None:
        # python-control found its polynomial route inaccurate and fell back to a frequency response
        # that misses this phase crossover: a dense sweep must have it at the batched gain
        gains = swept_phase_crossings(loop)
        assert np.any(np.isclose(gains, 10.0 ** (-a / 20.0), rtol=1e-3)), (where, "gm_db_control", a, gains)
    else:  # the library's documented pitfall (a round-off gain at z = 1, or inf): the pitfall here too
        assert a == math.inf or a < -100, (where, "gm_db_control", a, b)


def closed_loop_stable(loop, gain: float) -> bool:
    """python-control's verdict: every pole of the loop, scaled by ``gain``, under unit negative
    feedback (control.feedback) inside the unit circle."""
    import control

    L = control.ss(loop.A, loop.B, gain * loop.K, 0, dt=loop.T)
    return bool(np.all(np.abs(control.poles(control.feedback(L, 1))) < 1.0))


def assert_gain_margins_are_python_controls_edges(m: dict, loop, where: str) -> None:
    """gm_db and gm_low_db where python-control's closed loop changes stability: just inside each
    margin (toward gain 1) it is as stable as at gain 1, just outside it is not. A loop whose
    closed-loop poles sit on the unit circle to round-off at gain 1 has no edge to compare
    (kd T = kp T^2 / 2 makes det(A - g B K) = 1 at every gain g: the poles never leave the circle);
    it is not asymptotically stable, and must not be called stable."""
    if abs(np.max(np.abs(np.linalg.eigvals(loop.A - loop.B @ loop.K))) - 1.0) < 1e-9:
        assert not m["stable"], where
        return
    assert closed_loop_stable(loop, 1.0) == m["stable"], where
    for col in ("gm_db", "gm_low_db"):
        if math.isfinite(m[col]):
            factor, out = 10.0 ** (m[col] / 20.0), 1e-6 * math.copysign(1.0, m[col])
            assert closed_loop_stable(loop, factor * (1.0 - out)) == m["stable"], (where, col)
            assert closed_loop_stable(loop, factor * (1.0 + out)) != m["stable"], (where, col)


def test_batched_margins_agree_with_python_control_over_the_gain_grid():
    from analysis.margins.batched import many_margins

    plants = [{**NOMINAL, "kp_xy": kp, "kd_xy": kd} for kp in (0.02, 0.1, 0.25, 0.6, 1.0)
              for kd in (0.1, 0.36, 0.72, 1.5, 2.5)]
    plants += [{**NOMINAL, "kp_att": kp, "kd_att": kd, "kp_z": kp / 4, "kd_z": kd / 2}
               for kp in (1.0, 20.0, 60.0) for kd in (0.5, 15.0, 25.0)]
    loops = [(i, name, loop) for i, p in enumerate(plants) for name, loop in run_loops(p).items()]
    fast = many_margins([l for _, _, l in loops])
    stable = [m["stable"] for m in fast]
    assert any(stable) and not all(stable)
    for (i, name, loop), m in zip(loops, fast):
        assert_same_margins(m, loop_margins(loop), f"plant {i} {name}")
        assert_gain_margins_are_python_controls_edges(m, loop, f"plant {i} {name}")


@settings(max_examples=examples(60), deadline=None)
@example("geometric", 1.5, 1.5, 1.0, 1.0, 0.0625, 1.0, 1.0, 1.0, 0.01, 0.0)  # a root near the circle, no crossing
@example("linear", 1.125, 1.0, 1.25, 1.0, 0.875, 0.25, 1.0, 1.0, 0.01, 0.0)  # the library's poly route gives up
@example("linear", 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 0.5, 0.0, 0.0)  # z's poles on the circle at every gain
@given(st.sampled_from(["linear", "geometric", "weighted_geometric"]), st.floats(0.5, 1.5), st.floats(0.5, 1.5),
       st.floats(0.5, 1.5), st.floats(0.5, 1.5), st.floats(0.02, 1.0), st.floats(0.1, 2.5), st.floats(0.2, 2.0),
       st.floats(0.5, 3.0), st.sampled_from([0.0, 0.01, 0.05]), st.sampled_from([0.0, 0.05, 0.3]))
def test_batched_margins_agree_with_python_control_on_drawn_plants(law, m, jx, jy, jz, kp_xy, kd_xy, kp_z, kd_z,
                                                                   ki_xy, ki_z):
    from analysis.margins.batched import many_margins

    try:
        p = plant(controller=law, mass_scale=m, inertia_scale=(jx, jy, jz), kp_xy=kp_xy, kd_xy=kd_xy, kp_z=kp_z,
                  kd_z=kd_z, ki_xy=ki_xy, ki_z=ki_z)
    except ParamError:
        assume(False)  # not a rigid body (the triangle inequality): no run has it
    loops = run_loops(p)
    for (name, loop), fast in zip(loops.items(), many_margins(list(loops.values()))):
        assert_same_margins(fast, loop_margins(loop), name, loop)
        assert_gain_margins_are_python_controls_edges(fast, loop, name)


@pytest.mark.parametrize("snr,ki", [(40.0, 0.0), (20.0, 0.2)])
def test_the_margins_of_filtered_loops_are_python_controls(snr, ki):
    """Every loop of runs that fly the Kalman filter, off nominal: the stored path (many_margins)
    gives python-control's phase margin on the loop's own state space and its closed loop's edges."""
    import control
    from analysis.margins.batched import many_margins

    p = plant(controller="geometric", estimator="kalman", sensor_snr_db=snr, thruster_snr_db=snr, mass_scale=0.85,
              inertia_scale=(1.2, 0.9, 1.1), ki_z=ki, ki_xy=ki / 10)
    loops = run_loops(p)
    for (name, loop), m in zip(loops.items(), many_margins(list(loops.values()))):
        w = np.geomspace(1e-3, np.pi / loop.T, 6000, endpoint=False)
        frd = control.frd(control.ss(loop.A, loop.B, loop.K, 0, dt=loop.T), w)
        _, pm, _, _, wgc, _ = control.stability_margins(frd)
        assert m["pm_deg"] == pytest.approx(pm, abs=0.01) and m["wgc_rad_s"] == pytest.approx(wgc, rel=1e-3), name
        assert_gain_margins_are_python_controls_edges(m, loop, name)
    assert math.isfinite(loop_margins(loops["z"])["gm_low_db"]) == (ki > 0)


@pytest.mark.parametrize("ki_z, ki_xy", [(0.2, 0.0), (0.6, 0.0), (0.0, 0.05), (0.0, 0.1)])
def test_gm_low_db_of_an_integral_loop_is_where_a_scan_below_gain_1_loses_stability(ki_z, ki_xy):
    """An independent scan of python-control's closed loop (control.feedback) down from gain 1,
    and python-control's own gain margins of the transfer (stability_margins, returnall): the
    lower one is the factor below 1 at which the loop loses stability."""
    import control

    name = "z" if ki_z else "x"
    loop = run_loops(plant(controller="linear", ki_z=ki_z, ki_xy=ki_xy))[name]
    m = loop_margins(loop)
    assert m["stable"] and m["gm_low_db"] < 0
    grid = np.geomspace(1.0, 0.05, 1500)  # 0.017 dB apart
    unstable = next(g for g in grid if not closed_loop_stable(loop, g))
    assert 20 * math.log10(unstable) <= m["gm_low_db"] < 20 * math.log10(unstable) + 0.02
    num, den = signal.ss2tf(loop.A, loop.B, loop.K, np.zeros((1, 1)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gms = control.stability_margins(control.tf(num[0], den, dt=loop.T), returnall=True)[0]
    assert min(abs(20 * math.log10(g) - m["gm_low_db"]) for g in gms if 0 < g < 1) < 1e-6


def test_a_pd_loop_has_no_lower_gain_margin_and_a_small_one_fails_the_requirement():
    for name, loop in run_loops(NOMINAL).items():
        assert math.isnan(loop_margins(loop)["gm_low_db"]), name
    rows = pd.DataFrame([{"run_id": str(ki), **plant(ki_z=ki)} for ki in (0.2, 0.6)])
    z = margins_table(rows, jobs=1).set_index(["run_id", "loop"]).loc[[("0.2", "z"), ("0.6", "z")]]
    assert (z["gm_db"] > 6).all() and (z["pm_deg"] > 30).all() and z["stable"].all()
    assert z["gm_low_db"].iloc[0] < -6 < z["gm_low_db"].iloc[1]  # continuous-time estimate: ki / (kp kd)
    assert list(z["meets_requirement"]) == [True, False]


def independent_cant_force() -> np.ndarray:
    """The msl engines' body force per (u1, M1, M2, M3): their directions (docs/model.md, "Engines")
    times numpy's pseudo-inverse of tests/reference_model.py's allocation matrix."""
    from reference_model import msl_allocation

    c = math.radians(20.0)
    alpha = np.radians(45.0 + 90.0 * (np.arange(8) // 2))
    directions = np.column_stack([-math.sin(c) * np.cos(alpha), -math.sin(c) * np.sin(alpha), np.full(8, math.cos(c))])
    return directions.T @ np.linalg.pinv(msl_allocation())


def test_the_canted_engines_push_sideways_0_206_newtons_per_newton_metre():
    """The check value of docs/model.md, "Control allocation", from its engine formulas
    (tests/reference_model.py) and numpy's pseudo-inverse; a geometry without cant makes no lateral force."""
    force = independent_cant_force()
    k_roll, k_pitch = cant_force(NOMINAL)
    assert k_pitch == pytest.approx(force[0, 2], rel=1e-12) and k_roll == pytest.approx(-force[1, 1], rel=1e-12)
    assert k_pitch == pytest.approx(0.206, abs=5e-4) and k_roll == pytest.approx(0.206, abs=5e-4)
    assert cant_force(plant(engine_cant_deg=0.0)) == (0.0, 0.0)


@pytest.mark.parametrize("mass", [0.8, 1.25])
def test_only_the_geometric_laws_lateral_loops_carry_the_mass_ratio(mass):
    """Without the canted engines' force (no cant), closed forms: the linear law commands tilt =
    a / g and the trim thrust is m_true g, so its x loop does not move with the true mass; the
    geometric laws command the direction of m_nom (a + g a3), so theirs gains 20 log10 of it."""
    def gm(law: str, m: float) -> float:
        return loop_margins(run_loops(plant(controller=law, mass_scale=m, engine_cant_deg=0.0))["x"])["gm_db"]

    assert gm("linear", mass) == pytest.approx(gm("linear", 1.0), abs=1e-9)
    for law in ("geometric", "weighted_geometric"):
        assert gm(law, mass) == pytest.approx(gm("linear", 1.0) + 20 * math.log10(mass), abs=1e-9)


def independent_lateral_gm_db(k_per_m: float, g: float = 3.711, J: float = 1500.0, m: float = 2000.0,
                              kp_att: float = 4.0, kd_att: float = 3.6, kp: float = 0.16, kd: float = 0.72,
                              T_in: float = 0.1, n: int = 5) -> float:
    """The nominal linear law's x loop from docs/model.md's equations alone: (x, v, theta, omega)
    with x'' = g theta + (k J / m) alpha, theta'' = alpha, held over T_in by scipy's ZOH, the inner
    PD closed, the tilt target held over n inner steps, the outer PD at T_in n; the gain factor at
    which the closed loop's spectral radius reaches 1, by bisection."""
    Ac = np.array([[0, 1, 0, 0], [0, 0, g, 0], [0, 0, 0, 1], [0, 0, 0, 0.0]])
    Bc = np.array([[0.0], [k_per_m * J / m], [0.0], [1.0]])
    Ad, Bd, *_ = signal.cont2discrete((Ac, Bc, np.eye(4), np.zeros((4, 1))), T_in, method="zoh")
    M = Ad - Bd @ np.array([[0, 0, kp_att, kd_att]])
    A2 = np.linalg.matrix_power(M, n)
    B2 = sum(np.linalg.matrix_power(M, j) for j in range(n)) @ Bd * kp_att
    K = np.array([[kp / g, kd / g, 0, 0]])

    def stable(c: float) -> bool:
        return max(abs(np.linalg.eigvals(A2 - c * B2 @ K))) < 1.0

    lo, hi = 1.0, 1.1
    while stable(hi):
        lo, hi = hi, hi * 1.1
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return 20 * math.log10(lo)


def test_the_canted_engines_force_leads_the_lateral_loop():
    """The moment that tilts the vehicle also pushes it the way the tilt will: more margin than the
    same loop without it, each as an independent build of the loop gives it (k from the engine
    geometry, scipy's ZOH): 0.77 dB."""
    k = float(independent_cant_force()[0, 2])
    with_cant = loop_margins(run_loops(NOMINAL)["x"])
    without = loop_margins(lateral(replace(lateral_plant(NOMINAL, "x"), cant=0.0), 4.0, 3.6, 0.16, 0.72, 0.1, 0.5))
    assert with_cant["gm_db"] == pytest.approx(independent_lateral_gm_db(k), abs=1e-6)
    assert without["gm_db"] == pytest.approx(independent_lateral_gm_db(0.0), abs=1e-6)
    assert with_cant["gm_db"] - without["gm_db"] == pytest.approx(0.774, abs=1e-3)
    assert with_cant["pm_deg"] > without["pm_deg"]
