"""Stability margins of one sampled-data loop, with python-control and a spectral-radius check.

python-control's ``stability_margins`` misses the gain margin of these loops
(a double pole at z = 1 and the phase crossing at the Nyquist frequency,
z = -1): it returns ~1e-10 or inf. The gain margin reported here is therefore
found by bisection on a gain factor g applied to the loop, as the g at which
the closed loop's spectral radius reaches 1; the library's value is kept
beside it (``gm_db_control``). A loop stable only within a band of gains (integral
action) has a lower gain margin too, the factor below 1 where it loses stability
(``gm_low_db``), found the same way. Phase margin and gain crossover come from the
library. The disk margin is computed only for a stable closed loop, on a
frequency grid that reaches pi/T.
"""

from __future__ import annotations

import math
import warnings

import control
import numpy as np
from scipy import signal

from analysis.margins.grid import BISECTIONS, GAIN_CEILING, GAIN_FLOOR, SCAN_POINTS, disk_grid, refined
from analysis.margins.loops import Loop


def spectral_radius(A: np.ndarray) -> float:
    """The largest eigenvalue magnitude: the closed loop is stable when it is below 1."""
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def stable_at(loop: Loop, gain: float) -> bool:
    """Is the closed loop stable with the loop gain scaled by ``gain``?"""
    return spectral_radius(loop.closed(gain)) < 1.0


def edge(loop: Loop, end: float) -> float | None:
    """The factor between 1 and ``end`` (geometric scan, then bisection) at which the closed
    loop's stability first differs from its stability at 1; None if it never does."""
    stable = stable_at(loop, 1.0)
    grid = np.geomspace(1.0, end, SCAN_POINTS)
    flip = next((i for i in range(1, len(grid)) if stable_at(loop, grid[i]) != stable), None)
    if flip is None:
        return None
    lo, hi = grid[flip - 1], grid[flip]  # same side as g = 1, other side
    for _ in range(BISECTIONS):
        mid = math.sqrt(lo * hi)
        if stable_at(loop, mid) == stable:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


def gain_margin(loop: Loop) -> tuple[float, float]:
    """(factor, phase-crossover rad/s) at which the closed loop's spectral radius crosses 1.

    A stable loop gives the factor > 1 that destabilises it (inf if none up to
    GAIN_CEILING); an unstable loop gives the factor < 1 that would stabilise it
    (0 if none), so its gain margin in dB is negative.
    """
    stable = stable_at(loop, 1.0)
    g = edge(loop, GAIN_CEILING if stable else 1.0 / GAIN_CEILING)
    if g is None:
        return (math.inf if stable else 0.0), math.nan
    eig = np.linalg.eigvals(loop.closed(g))
    crossing = eig[np.argmin(np.abs(np.abs(eig) - 1.0))]
    return g, abs(float(np.angle(crossing))) / loop.T


def lower_gain_margin(loop: Loop) -> float:
    """The factor < 1 at which a stable loop loses stability (integral action makes a loop stable
    only within a band of gains), searched down to GAIN_FLOOR; NaN if none, or if unstable."""
    if not stable_at(loop, 1.0):
        return math.nan
    g = edge(loop, GAIN_FLOOR)
    return math.nan if g is None else g


def disk_margin(L: control.StateSpace, T: float, crossovers: tuple[float, ...]) -> float:
    """python-control's balanced disk margin on ``disk_grid``, refined about its worst frequency."""
    grid = disk_grid(T, crossovers)
    alphas = control.disk_margins(L, grid, returnall=True)[0]
    k = int(np.argmin(alphas))
    return float(min(alphas[k], control.disk_margins(L, refined(grid, k))[0]))


FRD_POINTS = 1000  # log-spaced up to the Nyquist frequency: crossovers to within 0.01 deg (tests)


def library_form(loop: Loop) -> control.TransferFunction | control.FrequencyResponseData:
    """What ``stability_margins`` is given: the loop's transfer function (from scipy: the library's
    own state-space conversion costs as much again), or for a loop with cancelling pole-zero
    pairs its frequency response."""
    if loop.cancelling:
        return frequency_response(loop)
    num, den = signal.ss2tf(loop.A, loop.B, loop.K, np.zeros((1, 1)))
    return control.tf(num[0], den, dt=loop.T)


def frequency_response(loop: Loop) -> control.FrequencyResponseData:
    """L(e^(jwT)) = K (zI - A)^-1 B on a log grid up to pi/T, as python-control frequency-response
    data: for loops whose transfer has cancelling pole-zero pairs (a filter's), where the roots of
    its polynomials, which ``stability_margins`` would take, lose the crossings."""
    w = np.geomspace(1e-3, np.pi / loop.T, FRD_POINTS, endpoint=False)
    n = len(loop.A)
    resolvent = np.exp(1j * w * loop.T)[:, None, None] * np.eye(n) - loop.A
    L = (loop.K @ np.linalg.solve(resolvent, np.broadcast_to(loop.B, (len(w), n, 1))))[:, 0, 0]
    return control.frd(L, w, dt=loop.T)


def loop_margins(loop: Loop) -> dict[str, float | bool]:
    """gm_db, gm_low_db, pm_deg, crossovers, delay and disk margins and stability of one loop."""
    L = control.ss(loop.A, loop.B, loop.K, 0, dt=loop.T)
    stable = spectral_radius(loop.closed()) < 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the library warns on the very cases it gets wrong
        gm_lib, pm, _, _, wgc, _ = control.stability_margins(library_form(loop))
    factor, wpc = gain_margin(loop)
    low = lower_gain_margin(loop)
    pm = float(pm) if np.isfinite(pm) else math.nan
    wgc = float(wgc) if np.isfinite(wgc) and wgc > 0 else math.nan
    delay = math.radians(pm) / wgc if stable and pm > 0 and np.isfinite(wgc) else math.nan
    disk = disk_margin(L, loop.T, (wgc, wpc)) if stable else math.nan
    return {
        "gm_db": 20.0 * math.log10(factor) if factor > 0 else -math.inf,
        "gm_low_db": 20.0 * math.log10(low) if low > 0 else math.nan,
        "gm_db_control": 20.0 * math.log10(gm_lib) if np.isfinite(gm_lib) and gm_lib > 0 else math.inf,
        "pm_deg": pm,
        "wgc_rad_s": wgc,
        "wpc_rad_s": wpc,
        "delay_margin_s": delay,
        "disk_margin": disk,
        "stable": bool(stable),
    }
