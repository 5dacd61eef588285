"""Stability margins of one sampled-data loop with python-control, the engine of record.

Phase margin and gain crossover come from python-control's ``stability_margins``
and the disk margin from its ``disk_margins``. The library misses the gain margin
of these loops (``gain.py``), so the gain margins reported are the spectral-radius
ones of ``gain.gain_margins`` on a stack of one loop; the library's value is kept
beside them (``gm_db_control``). The disk margin is computed only for a stable
closed loop, on a frequency grid that reaches pi/T (``grid.disk_margin``).
"""

from __future__ import annotations

import math
import warnings

import control
import numpy as np
from scipy import signal

from analysis.margins import gain, grid
from analysis.margins.loops import Loop


def disk_margin(L: control.StateSpace, T: float, crossovers: tuple[float, ...]) -> float:
    """python-control's balanced disk margin on ``grid.disk_grid``, refined about its worst frequency."""
    return grid.disk_margin(lambda w: control.disk_margins(L, w, returnall=True)[0], T, crossovers)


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
    stable = loop.stable()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the library warns on the very cases it gets wrong
        gm_lib, pm, _, _, wgc, _ = control.stability_margins(library_form(loop))
    factors, wpcs, lows = gain.gain_margins(lambda g, rows: np.array([loop.closed(f) for f in g]),
                                            np.array([loop.T]), np.array([stable]))
    factor, wpc, low = float(factors[0]), float(wpcs[0]), float(lows[0])
    pm = float(pm) if np.isfinite(pm) else math.nan
    wgc = float(wgc) if np.isfinite(wgc) and wgc > 0 else math.nan
    delay = math.radians(pm) / wgc if stable and pm > 0 and np.isfinite(wgc) else math.nan
    disk = disk_margin(L, loop.T, (wgc, wpc)) if stable else math.nan
    return {
        "gm_db": gain.gain_db(factor),
        "gm_low_db": gain.lower_gain_db(low),
        "gm_db_control": 20.0 * math.log10(gm_lib) if np.isfinite(gm_lib) and gm_lib > 0 else math.inf,
        "pm_deg": pm,
        "wgc_rad_s": wgc,
        "wpc_rad_s": wpc,
        "delay_margin_s": delay,
        "disk_margin": disk,
        "stable": bool(stable),
    }
