"""Margins that follow the flown vehicle (docs/model.md, "Lag, delay and the flown engines"): the engines' lag, the loop
delay (actuator delay + sensor latency, fractional samples included), an engine-out's moment
effectiveness and the end mass of a fuel burn, each against a closed form or an independent computation."""

import math
import warnings

import control
import numpy as np
import pandas as pd
import pytest
from scipy.signal import cont2discrete

from analysis.margins.compute import loop_margins
from analysis.margins.linearise import run_loops
from analysis.margins.loops import Loop
from analysis.margins.table import margins_table
from pipeline.sim import RunParams, simulate
from pipeline.sim.engines import msl_engines
from pipeline.store.row import parameter_values

KP, KD, T = 4.0, 3.6, 0.1  # the nominal attitude loop (docs/model.md, "The loops")


def loops(**changes) -> dict[str, Loop]:
    return run_loops(parameter_values(RunParams(**changes)))


def margins(name: str, **changes) -> dict:
    return loop_margins(loops(**changes)[name])


def response(loop: Loop, w: np.ndarray) -> np.ndarray:
    """L(e^(jwT)) = K (zI - A)^-1 B."""
    z = np.exp(1j * w * loop.T)
    return np.array([(loop.K @ np.linalg.solve(zi * np.eye(len(loop.A)) - loop.A, loop.B))[0, 0] for zi in z])


def test_the_paper_loops_are_unchanged_when_every_campaign_parameter_is_at_its_default():
    roll = loops()["roll"]  # the ZOH double integrator of docs/model.md, "The loops", to the last bit
    assert np.array_equal(roll.A, np.array([[1.0, T], [0.0, 1.0]]))
    assert np.array_equal(roll.B, np.array([[T * T / 2.0], [T]]))
    assert np.array_equal(roll.K, np.array([[KP, KD]]))
    assert margins("roll")["gm_db"] == pytest.approx(20 * math.log10(2 / (KD * T)), abs=1e-6)


@pytest.mark.parametrize("name", ["roll", "yaw", "z"])
def test_a_whole_sample_delay_lowers_the_delay_margin_by_itself_at_the_same_crossover(name):
    """z^-n leaves |L| and so the crossover as they are and turns the phase there by w_c D."""
    base = margins(name)
    T_loop = 0.5 if name == "z" else 0.1
    for n in (1, 2) if name != "z" else (1,):  # two 0.5 s samples are past the vertical loop's 0.60 s
        m = margins(name, actuator_delay_s=n * T_loop)
        # to the precision of the |L| = 1 polynomial's roots, whose degree the delay raises
        assert m["wgc_rad_s"] == pytest.approx(base["wgc_rad_s"], rel=1e-4)
        assert m["delay_margin_s"] == pytest.approx(base["delay_margin_s"] - n * T_loop, abs=1e-5)
        assert m["pm_deg"] == pytest.approx(base["pm_deg"] - math.degrees(base["wgc_rad_s"] * n * T_loop), abs=1e-3)
    assert not margins("z", actuator_delay_s=2 * 0.5)["stable"]


def fine_lifted_roll(delay_fine_steps: int, N: int, tau: float = 0.0) -> Loop:
    """An independent model of the delayed roll loop: the plant (behind the lag) sampled at T/N with
    an integer delay of fine steps, the command held over N fine steps, lifted to T."""
    Ac = np.array([[0.0, 1.0], [0.0, 0.0]])
    Bc = np.array([[0.0], [1.0]])
    if tau > 0:
        Ac = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0 / tau]])
        Bc = np.array([[0.0], [0.0], [1.0 / tau]])
    Phi, Gam, *_ = cont2discrete((Ac, Bc, np.zeros((1, len(Ac))), np.zeros((1, 1))), T / N, method="zoh")
    nx, k = len(Ac), delay_fine_steps
    M = np.zeros((nx + k, nx + k))
    Nin = np.zeros((nx + k, 1))
    M[:nx, :nx] = Phi
    M[:nx, nx + k - 1:] = Gam  # the oldest command of the line drives the plant
    M[nx + 1:, nx:nx + k - 1] = np.eye(k - 1)
    Nin[nx, 0] = 1.0
    A = np.linalg.matrix_power(M, N)
    B, v = np.zeros_like(Nin), Nin
    for _ in range(N):  # sum_{j<N} M^j Nin
        B, v = B + v, M @ v
    K = np.zeros((1, nx + k))
    K[0, :2] = KP, KD
    return Loop(A, B, K, T)


@pytest.mark.parametrize("delay_s, fine_steps", [(0.03, 3), (0.1234, 617), (0.25, 25)])
def test_a_fractional_delay_gives_the_loop_of_a_finer_sampling_with_a_whole_delay(delay_s, fine_steps):
    """The modified z-transform against lifting: at T/N the delay is whole (N = 10, or 5000 Hz)."""
    N = 5000 // 10 if fine_steps == 617 else 10
    ours = loops(actuator_delay_s=delay_s)["roll"]
    theirs = fine_lifted_roll(fine_steps, N)
    w = np.geomspace(0.05, 31.0, 40)
    assert np.allclose(response(ours, w), response(theirs, w), rtol=1e-8, atol=1e-10)
    assert ours.stable() == theirs.stable()


def critical_delay(name: str, hz: int = 5000) -> float:
    """The least delay (s, in dynamics steps) at which the loop loses stability: bisection."""
    lo, hi = 0, int(0.6 * hz)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if loops(actuator_delay_s=mid / hz)[name].stable() else (lo, mid)
    return hi / hz


@pytest.mark.parametrize("name", ["roll", "yaw"])
def test_the_delay_that_destabilises_the_loop_is_its_delay_margin(name):
    """Fractional delays included: for a crossover far below pi/T the ZOH loop's delay margin
    predicts the delay that flies it to the edge within a percent."""
    m = margins(name)
    assert critical_delay(name) == pytest.approx(m["delay_margin_s"], rel=0.01)


def test_a_fractional_delay_turns_the_phase_by_about_wc_d():
    base = margins("roll")
    for D in (0.03, 0.0617, 0.1234):
        m = margins("roll", actuator_delay_s=D)
        assert m["pm_deg"] == pytest.approx(base["pm_deg"] - math.degrees(base["wgc_rad_s"] * D), abs=0.3)


def test_sensor_latency_is_a_loop_delay_and_both_round_to_dynamics_steps():
    """Every update reads the same old measurement: the loops of a latency are those of an equal
    command delay, and latency and delay add."""
    for name in ("roll", "z", "x"):
        a = loops(actuator_delay_s=0.06)[name]
        b = loops(actuator_delay_s=0.02, sensor_latency_s=0.04)[name]
        c = loops(actuator_delay_s=0.06 + 0.4e-4, dynamics_hz=5000)[name]  # 0.2 steps: rounds away
        for other in (b, c):
            assert np.allclose(response(a, np.array([0.5, 2.0])), response(other, np.array([0.5, 2.0])),
                               rtol=1e-12)


def library_margins(tf: control.TransferFunction) -> tuple[float, float]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, pm, _, _, wgc, _ = control.stability_margins(tf)
    return pm, wgc


@pytest.mark.parametrize("tau, delay_samples", [(0.02, 0), (0.05, 0), (0.05, 1)])
def test_a_lag_matches_the_library_sampling_of_its_continuous_loop(tau, delay_samples):
    """kp P(z) + kd P'(z), each python-control's ZOH sampling of g / (s^2 (tau s + 1)) and
    g / (s (tau s + 1)), times z^-n."""
    angle = control.sample_system(control.tf([1.0], [tau, 1.0, 0.0, 0.0]), T, method="zoh")
    rate = control.sample_system(control.tf([1.0], [tau, 1.0, 0.0]), T, method="zoh")
    L = (KP * angle + KD * rate) * control.tf([1.0], [1.0] + [0.0] * delay_samples, dt=T)
    pm, wgc = library_margins(L)
    m = margins("roll", actuator_tau_s=tau, actuator_delay_s=delay_samples * T)
    assert m["pm_deg"] == pytest.approx(pm, abs=1e-6)
    assert m["wgc_rad_s"] == pytest.approx(wgc, rel=1e-6)


@pytest.mark.parametrize("tau", [0.01, 0.02, 0.05])
def test_a_lag_turns_the_phase_at_crossover_by_about_atan_wc_tau(tau):
    base = margins("roll")
    m = margins("roll", actuator_tau_s=tau)
    assert m["pm_deg"] == pytest.approx(base["pm_deg"] - math.degrees(math.atan(base["wgc_rad_s"] * tau)), abs=0.5)


def test_a_lag_agrees_with_a_fine_sampling_of_the_lagged_plant():
    ours = loops(actuator_tau_s=0.03, actuator_delay_s=0.037)["roll"]
    theirs = fine_lifted_roll(37, 100, tau=0.03)  # 1 kHz, a whole delay of 37 fine steps
    w = np.geomspace(0.05, 31.0, 30)
    assert np.allclose(response(ours, w), response(theirs, w), rtol=1e-7, atol=1e-10)


def test_a_nominal_allocation_that_loses_engine_0_keeps_the_diagonal_of_b_true_b_plus():
    """E = B_out B+ = I - b_0 b+_0 (column 0 of B, row 0 of B+): each loop's gain is its diagonal,
    so the double integrator's gain margin is 2 / (kd T E_ii)."""
    e = msl_engines()
    B, Bp = e.allocation_matrix(), e.allocation_pinv()
    E = [1.0 - B[i, 0] * Bp[0, i] for i in range(4)]
    assert E[0] == pytest.approx(7 / 8)  # every engine carries 1/8 of u1
    out = loops(engine_out=0, engine_out_s=40.0)
    for name, i, kd in (("roll", 1, KD), ("pitch", 2, KD), ("yaw", 3, 2.0)):
        assert loop_margins(out[name])["gm_db"] == pytest.approx(20 * math.log10(2 / (kd * T * E[i])), abs=1e-6)
    assert loop_margins(out["z"])["gm_db"] == pytest.approx(
        margins("z")["gm_db"] - 20 * math.log10(E[0]), abs=1e-6)


def test_an_aware_allocation_restores_the_moments_and_a_failure_after_the_flight_changes_nothing():
    nominal = {k: loop_margins(v) for k, v in loops().items()}
    aware = loops(engine_out=0, engine_out_s=40.0, allocation="aware")
    for name in ("roll", "pitch", "yaw", "z"):
        assert loop_margins(aware[name])["gm_db"] == pytest.approx(nominal[name]["gm_db"], abs=1e-6)
    late = loops(engine_out=0, engine_out_s=200.0)  # the 100 s flight ends first
    for name, loop in late.items():
        assert loop_margins(loop)["gm_db"] == nominal[name]["gm_db"]


def test_fuel_depletion_gives_the_margins_at_the_end_mass_the_flown_vehicle_reaches():
    """The end mass is the flown vehicle's: a 100 s hover of the canted msl engines burns 334.5 kg
    (m0 (1 - exp(-g t / (Isp g0 cos 20 deg)))), as the kernel's fuel_kg says to 1e-5; on the
    circle, with a scaled or a failed engine, within 1e-3. J follows the mass, so the attitude
    gain margin falls by -20 log10(m_end / m0) = 1.59 dB."""
    from analysis.margins.phases import end_mass_ratio
    from pipeline.sim import simulate

    r = math.exp(-3.711 * 100.0 / (220.0 * 9.80665 * math.cos(math.radians(20.0))))
    assert 2000.0 * (1.0 - r) == pytest.approx(334.5, abs=0.05)
    for kw, tol in ((dict(trajectory="hover"), 1e-5), (dict(), 1e-3),
                    (dict(trajectory="hover", engine_out=2, engine_out_s=40.0, allocation="aware"), 1e-5),
                    (dict(trajectory="hover", thrust_scale=(0.98, 1.02, 1.0, 0.99, 1.01, 1.0, 0.98, 1.02)), 1e-5)):
        p = RunParams(fuel_depletion=True, dynamics_hz=1000, **kw)
        flown = 1.0 - simulate(p).metrics["fuel_kg"] / 2000.0
        assert end_mass_ratio(parameter_values(p)) == pytest.approx(flown, rel=tol), kw
    r = end_mass_ratio(parameter_values(RunParams(fuel_depletion=True)))  # the default circle's
    runs = pd.DataFrame([{**parameter_values(RunParams(fuel_depletion=f)), "run_id": f"r{f:d}"} for f in (False, True)])
    m = margins_table(runs, jobs=1).set_index(["run_id", "loop"])
    burn, still = m.loc["r1"], m.loc["r0"]
    assert burn.loc["roll", "gm_db_end"] == pytest.approx(20 * math.log10(2 * r / (KD * T)), abs=1e-6)
    assert burn.loc["roll", "gm_db"] - burn.loc["roll", "gm_db_end"] == pytest.approx(-20 * math.log10(r), abs=1e-6)
    assert bool(burn.loc["x", "stable_end"]) and burn.loc["x", "gm_db_end"] < burn.loc["x", "gm_db"]
    start = [c for c in m.columns if not c.endswith("_end")]
    pd.testing.assert_frame_equal(burn[start], still[start])  # the start: the run without fuel burn
    assert still.filter(like="_end").isna().all().all()  # a run without fuel burn has no end margins


def test_the_table_groups_runs_by_their_campaign_parameters():
    runs = pd.DataFrame([{**parameter_values(RunParams(**c)), "run_id": f"r{i}"} for i, c in
                         enumerate([{}, {"actuator_delay_s": 0.1}, {"engine_out": 3, "engine_out_s": 40.0}])])
    m = margins_table(runs, jobs=1).set_index(["run_id", "loop"])["delay_margin_s"]
    assert m.loc[("r1", "roll")] == pytest.approx(m.loc[("r0", "roll")] - 0.1, abs=1e-9)
    assert m.loc[("r2", "roll")] != m.loc[("r0", "roll")]


def attitude_delay_margin(T: float = 0.1, kp: float = 4.0, kd: float = 3.6) -> float:
    """PM / w_gc of the nominal roll loop, from its transfer function alone: the double integrator
    held over T, L(z) = (kp (T^2 / 2 (z - 1) + T^2) + kd T (z - 1)) / (z - 1)^2, swept densely
    for |L| = 1 (numpy only; no project code, no python-control)."""
    w = np.linspace(0.05, math.pi / T, 400_001)
    z = np.exp(1j * w * T)
    L = (kp * (T * T / 2 * (z - 1) + T * T) + kd * T * (z - 1)) / (z - 1) ** 2
    i = int(np.argmax(np.abs(L) < 1.0))  # the first sample past the gain crossover
    wc = np.interp(0.0, [np.log(abs(L[i])), np.log(abs(L[i - 1]))], [w[i], w[i - 1]])
    pm = math.pi + np.angle(L[i])
    return float(pm / wc)


def smallest_delay_margin(law: str) -> float:
    return min(loop_margins(l)["delay_margin_s"] for l in loops(controller=law).values())


@pytest.mark.slow
@pytest.mark.parametrize("law", ["linear", "geometric", "weighted_geometric"])
@pytest.mark.parametrize("split", [(1.0, 0.0), (0.0, 1.0), (0.4, 0.6)], ids=["delay", "latency", "both"])
def test_a_delay_below_the_smallest_delay_margin_flies_stable_and_one_above_it_does_not(law, split):
    """The check of docs/model.md, "The flown edge of stability", by the flown vehicle: check-margins'
    test hover (600 s, excited by thruster noise, judged by the growth of its errors' spread:
    analysis/margins/flown.py) holds with 0.8 x
    the smallest delay margin of the nominal loops (the attitude loops', 0.29 s) and loses
    stability with 1.25 x it, whether the delay is the engines' (actuator_delay_s), the sensors'
    (sensor_latency_s) or shared between them: the loops see their sum."""
    from analysis.margins.flown import fly, hover_flight

    D = smallest_delay_margin(law)
    assert D == pytest.approx(attitude_delay_margin(), abs=1e-3)
    actuator, sensor = split
    below, above = fly([hover_flight(RunParams(controller=law, actuator_delay_s=f * D * actuator,
                                               sensor_latency_s=f * D * sensor)) for f in (0.8, 1.25)])
    assert not below.lost, below.why
    assert above.lost
