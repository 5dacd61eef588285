"""The batched margins where python-control gives up on its polynomials (issue 29, item 8).

python-control's ``stability_margins`` warns of "numerical inaccuracy in 'poly'" and falls back
to a frequency response on loops of high order, sampled fast, with lightly damped modes. The
batched path must see the same loops and give python-control's columns there; its phase margins
are held to an independent computation too: the gain crossings of L(e^(jwT)) = K (zI - A)^-1 B,
evaluated from the state space on a dense log grid and each refined by scipy's brentq.
"""

from __future__ import annotations

import math
import warnings

import control
import numpy as np
import pytest
from conftest import examples
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq
from scipy.signal import cont2discrete

from analysis.margins.batched import characteristic, many_margins, stack, trusted
from analysis.margins.compute import library_form, loop_margins
from analysis.margins.linearise import run_loops
from analysis.margins.loops import Loop
from pipeline.sim import ParamError, RunParams
from pipeline.store.row import parameter_values

S = control.tf("s")


def sampled(G: control.TransferFunction, T: float) -> Loop:
    """The unity-feedback loop of the plant G sampled with a zero-order hold every T seconds."""
    ss = control.ss(G)
    A, B, C, *_ = cont2discrete((ss.A, ss.B, ss.C, ss.D), T, method="zoh")
    return Loop(A, B, C, T)


def modes(frequencies: list[float], damping: float, gain: float) -> control.TransferFunction:
    """gain times a product of unit-gain second-order modes of these natural frequencies."""
    G = gain
    for w in frequencies:
        G = G * w ** 2 / (S ** 2 + 2 * damping * w * S + w ** 2)
    return G


def response(loop: Loop, w: np.ndarray) -> np.ndarray:
    """L(e^(jwT)) from the state space, at every frequency of ``w``."""
    w = np.atleast_1d(w)
    n = len(loop.A)
    res = np.exp(1j * w * loop.T)[:, None, None] * np.eye(n) - loop.A
    return (loop.K @ np.linalg.solve(res, np.broadcast_to(loop.B, (len(w), n, 1))))[:, 0, 0]


def true_phase_margin(loop: Loop) -> tuple[float, float]:
    """(pm_deg, wgc_rad_s): of every gain crossing below the Nyquist frequency (a sign change of
    |L| - 1 on 200 000 log-spaced points, refined by brentq), the one of smallest |pm|."""
    w = np.geomspace(1e-4, math.pi / loop.T, 200_000, endpoint=False)
    g = np.abs(response(loop, w)) - 1.0
    best = (math.inf, math.nan)
    for j in np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:])):
        wc = brentq(lambda x: abs(response(loop, x)[0]) - 1.0, w[j], w[j + 1], xtol=1e-14)
        pm = math.degrees(np.angle(response(loop, wc)[0])) % 360.0 - 180.0
        if abs(pm) < abs(best[0]):
            best = (pm, wc)
    return best


def gives_up(loop: Loop) -> bool:
    """Does python-control's ``stability_margins`` fall back from its polynomials on this loop?"""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        control.stability_margins(library_form(loop))
    return any("numerical inaccuracy" in str(c.message) for c in caught)


def is_trusted(loop: Loop) -> bool:
    """Does the batched path take this loop's polynomials (``batched.trusted``)?"""
    A, BK, _ = stack([loop])
    den = characteristic(A)
    return bool(trusted(characteristic(A - BK) - den, den)[0])


def assert_python_controls(fast: dict, lib: dict, where: object) -> None:
    """Every column of the batched margins against python-control's (compute.loop_margins), each
    to its own tolerance: angles to 0.01 deg, frequencies and the disk margin to 1e-3 relative,
    gains to 0.01 dB; empty where the library's is empty."""
    assert fast["stable"] == lib["stable"], where
    for col, tol in (("pm_deg", {"abs": 0.01}), ("wgc_rad_s", {"rel": 1e-3}), ("wpc_rad_s", {"rel": 1e-3}),
                     ("gm_db", {"abs": 0.01}), ("gm_low_db", {"abs": 0.01}), ("gm_db_control", {"abs": 0.01}),
                     ("disk_margin", {"rel": 1e-3}), ("delay_margin_s", {"rel": 1e-3})):
        a, b = fast[col], lib[col]
        if math.isnan(b) or math.isinf(b):
            assert a == b or (math.isnan(a) and math.isnan(b)), (where, col, a, b)
        else:
            assert a == pytest.approx(b, **tol), (where, col, a, b)


def test_two_modes_at_1_and_100_rad_s_sampled_at_1_ms_have_26_36_deg_at_2_329_rad_s():
    """The plant of the issue: python-control gives up on its polynomials, and the batched
    transcription of them found no crossover at all (pm NaN)."""
    loop = sampled(modes([1.0, 100.0], 0.5, 5.0), 1e-3)
    assert gives_up(loop) and not is_trusted(loop)
    fast = many_margins([loop])[0]
    pm, wgc = true_phase_margin(loop)
    assert (round(pm, 2), round(wgc, 3)) == (26.36, 2.329)
    assert fast["pm_deg"] == pytest.approx(pm, abs=1e-4) and fast["wgc_rad_s"] == pytest.approx(wgc, rel=1e-6)
    assert_python_controls(fast, loop_margins(loop), "two modes")


@pytest.mark.parametrize("pole, damping, gain", [(0.1, 0.2, 3.0), (0.1, 0.5, 10.0)])
def test_third_order_plants_sampled_at_10_ms_get_their_true_phase_margin(pole, damping, gain):
    """A real pole and a mode at 1 rad/s: the polynomials' phase margins were 0.02 and 0.04 deg off."""
    loop = sampled(gain * pole / (S + pole) * modes([1.0], damping, 1.0), 0.01)
    assert gives_up(loop)
    fast = many_margins([loop])[0]
    pm, wgc = true_phase_margin(loop)
    assert fast["pm_deg"] == pytest.approx(pm, abs=1e-4) and fast["wgc_rad_s"] == pytest.approx(wgc, rel=1e-6)
    assert_python_controls(fast, loop_margins(loop), (pole, damping, gain))


@settings(max_examples=examples(40), deadline=None)
@given(st.lists(st.floats(0.3, 300.0), min_size=1, max_size=3), st.floats(0.05, 0.7), st.floats(0.3, 8.0),
       st.sampled_from([1e-4, 1e-3, 1e-2]))
def test_lightly_damped_fast_sampled_plants_get_python_controls_margins(frequencies, damping, gain, T):
    """High order, sampled fast, lightly damped: stacked together, as the margins table stacks
    the loops of one size, every loop gets python-control's columns."""
    loops = [sampled(modes(frequencies, damping, g), T) for g in (gain, gain / 3)]
    for i, (loop, fast) in enumerate(zip(loops, many_margins(loops))):
        if gives_up(loop):
            assert not is_trusted(loop)
        assert_python_controls(fast, loop_margins(loop), (frequencies, damping, gain, T, i))


def test_every_lander_loop_python_control_gives_up_on_takes_its_route():
    """The lander's own loops, drawn (gains, mass, integral action, engine lag and delay): some are
    of the kind python-control falls back on, and none of those is left to the batched
    polynomials (each gets loop_margins' columns, python-control's route)."""
    rng = np.random.default_rng(0)
    checked, gave_up = 0, 0
    while checked < 24:
        try:
            p = parameter_values(RunParams(
                controller=str(rng.choice(["linear", "geometric"])), mass_scale=rng.uniform(0.5, 1.5),
                kp_xy=rng.uniform(0.02, 1.0), kd_xy=rng.uniform(0.1, 2.5), kp_z=rng.uniform(0.2, 2.0),
                kd_z=rng.uniform(0.5, 3.0), ki_xy=float(rng.choice([0.0, 0.01, 0.05])),
                ki_z=float(rng.choice([0.0, 0.05, 0.3])), actuator_tau_s=float(rng.choice([0.0, 0.02, 0.05])),
                actuator_delay_s=float(rng.choice([0.0, 0.02]))))
        except ParamError:
            continue
        checked += 1
        loops = [l for l in run_loops(p).values() if not l.cancelling]
        for loop, fast in zip(loops, many_margins(loops)):
            if gives_up(loop):
                gave_up += 1
                assert not is_trusted(loop)
                assert_python_controls(fast, loop_margins(loop), p)
    assert gave_up >= 1, "no drawn lander loop is of the kind python-control gives up on: the check is empty"
