"""Margins of many sampled-data loops at once: numpy over stacks of loops of one size.

The same quantities and definitions as ``compute.loop_margins``, which calls
python-control (the engine of record), computed for a whole stack of loops per
numpy call:

- ``gm_db`` and ``gm_low_db``: the spectral-radius gain margins of
  ``gain.gain_margins``, which both paths share, their scans and bisections
  run on every loop in step;
- ``pm_deg``, ``wgc_rad_s``, ``gm_db_control``: python-control's polynomial
  method of ``stability_margins`` (the roots of num(z) num(1/z) - den(z)
  den(1/z), and of num(z) den(1/z) - num(1/z) den(z), on the unit circle;
  the same root filter and the same choice of the most critical crossing);
- ``disk_margin``: ``disk_margins``' balanced disk margin, 1 / |S - 1/2|
  with S = 1 / (1 + L), searched as ``grid.disk_margin``.

Where those polynomials cannot be trusted, python-control does not use them: its
``stability_margins`` warns of "numerical inaccuracy in 'poly'" and falls back to a
frequency response when num(z) num(1/z) is tiny beside den(z) den(1/z) (its
``_likely_numerical_inaccuracy``: loops of high order, sampled fast, with lightly damped
modes). The same test, a little looser (``POLY_TRUST``), sends such loops to
``compute.loop_margins``, python-control's own route, so every column stays the library's.

tests/test_margins.py holds every column to python-control's on every loop.
"""

from __future__ import annotations

import math

import numpy as np

from analysis.margins import grid
from analysis.margins.compute import loop_margins
from analysis.margins.gain import gain_db, gain_margins, lower_gain_db, spectral_radius, stacked
from analysis.margins.loops import Loop


def stack(loops: list[Loop]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B K, T) of loops of one state size, stacked on a first axis."""
    A = np.array([l.A for l in loops])
    B = np.array([l.B for l in loops])
    K = np.array([l.K for l in loops])
    return A, B @ K, np.array([l.T for l in loops])


def characteristic(M: np.ndarray) -> np.ndarray:
    """det(zI - M) of each matrix of a stack: coefficients, highest power first."""
    lam = np.linalg.eigvals(M)
    c = np.ones((len(M), 1), dtype=complex)
    for i in range(lam.shape[1]):
        c = np.pad(c, ((0, 0), (0, 1))) - np.pad(c * lam[:, i:i + 1], ((0, 0), (1, 0)))
    return c.real


def polymul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row by row, the product of two stacks of polynomials."""
    out = np.zeros((len(a), a.shape[1] + b.shape[1] - 1))
    for i in range(a.shape[1]):
        out[:, i:i + b.shape[1]] += a[:, i:i + 1] * b
    return out


def polyval(p: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Row by row, a stack of polynomials at its row of points (Horner)."""
    out = np.zeros(z.shape, dtype=complex)
    for k in range(p.shape[1]):
        out = out * z + p[:, k:k + 1]
    return out


def roots(p: np.ndarray) -> np.ndarray:
    """The roots of each polynomial of a stack (companion eigenvalues, as numpy.roots), NaN-padded
    where a vanishing leading coefficient lowers the degree."""
    n = p.shape[1] - 1
    full = np.abs(p[:, 0]) > 1e-13 * np.max(np.abs(p), axis=1)
    out = np.full((len(p), n), np.nan, dtype=complex)
    C = np.zeros((int(full.sum()), n, n))
    C[:, 0, :] = -p[full, 1:] / p[full, :1]
    C[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    out[full] = np.linalg.eigvals(C)
    for i in np.flatnonzero(~full):
        r = np.roots(p[i])
        out[i, :len(r)] = r
    return out


def on_circle(z: np.ndarray, T: np.ndarray, eps: float, zero: bool) -> tuple[np.ndarray, np.ndarray]:
    """python-control's root filter: |z| within eps of 1, angle in [0, pi), and the frequency
    > 0 (>= 0 with ``zero``); the mask and the frequencies (rad/s)."""
    with np.errstate(invalid="ignore"):
        arg = np.angle(z)
        w = arg / T[:, None]
        keep = (np.abs(np.abs(z) - 1.0) < eps) & (arg >= 0) & (arg < np.pi) & ((w >= 0) if zero else (w > 0))
    return keep, w


UNITY_TOL = 1e-3
"""How far from 1 the loop's gain may be, on the unit circle at a root's angle, for the root to be
a gain crossover (a genuine crossing is within 1e-9 on every loop of studies/; see the tests)."""


def crosses_unity(num: np.ndarray, den: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Whether |L| is 1 on the unit circle at each root's angle: the filter ``eps ** (1/degree)``
    alone keeps roots as far as 0.1 off the circle, where |L| may be far from 1 (a crossing that
    is not one: python-control's tf path then has none, and a frequency sweep agrees)."""
    on = np.exp(1j * np.angle(z))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # a pole on the circle: |L| inf
        return np.abs(np.abs(polyval(num, on) / polyval(den, on)) - 1.0) < UNITY_TOL


POLY_TRUST = 2e-4
"""A loop's polynomials are trusted when ||num(z) num(1/z)|| >= POLY_TRUST ||den(z) den(1/z)||
(coefficient norms). python-control gives up on them below 1e-4, on its own transfer (scipy's
ss2tf), whose ratio agrees with these characteristic polynomials' to 1e-12 on the lander's loops:
twice as loose, every loop it gives up on goes its way, and a loop between the two gets the
library's polynomial route there instead of this transcription of it."""


def trusted(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """Per loop of a stack: are its polynomials fit for the roots' route (``POLY_TRUST``)?"""
    p1 = np.linalg.norm(polymul(num, num[:, ::-1]), axis=1)
    p2 = np.linalg.norm(polymul(den, den[:, ::-1]), axis=1)
    return p1 >= POLY_TRUST * p2


def crossings(num: np.ndarray, den: np.ndarray, T: np.ndarray) -> dict[str, np.ndarray]:
    """Phase margin and its crossover, and the library's gain margin, as ``stability_margins``;
    ``near``: the frequencies of the roots near the circle that are no crossover, where |1 + L|
    has a dip the disk margin's search must see (the library's route takes them for crossovers)."""
    rows = np.arange(len(num))
    rnum, rden = num[:, ::-1], den[:, ::-1]
    p2 = polymul(den, rden)
    eps = np.finfo(float).eps ** (1 / p2.shape[1])
    # a delayed loop's polynomials have roots far off the circle, where L overflows; the masks drop them
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        zc = roots(polymul(num, rnum) - p2)  # |L| = 1
        near, w = on_circle(zc, T, eps, zero=False)
        keep = near & crosses_unity(num, den, zc)  # eps is loose at high degree: a root near the circle
        pm = np.remainder(np.angle(polyval(num, zc) / polyval(den, zc), deg=True), 360.0) - 180.0
        i = np.argmin(np.where(keep, np.abs(pm), np.inf), axis=1)
        has_pm = keep[rows, i]
        zr = roots(polymul(num, rden) - polymul(rnum, den))  # L real
        keep_r, _ = on_circle(zr, T, eps, zero=True)
        Lr = polyval(num, zr) / polyval(den, zr)
        keep_r &= (Lr.real < 0) | ((Lr.real == 0) & (Lr.imag <= 0))  # numpy's complex ordering, <= 0
        gm = 1.0 / np.abs(Lr)
        score = np.where(keep_r, np.abs(np.log(gm)), np.inf)
    j = np.argmin(score, axis=1)
    has_gm = np.isfinite(score[rows, j])
    return {"pm": np.where(has_pm, pm[rows, i], math.inf), "wgc": np.where(has_pm, w[rows, i], math.nan),
            "gm": np.where(has_gm, gm[rows, j], math.inf), "near": np.where(near & ~keep, w, math.nan)}


def disk_margin(num: np.ndarray, den: np.ndarray, T: float, crossovers: tuple[float, float]) -> float:
    """The balanced disk margin min 1 / |S - 1/2| of one loop from its polynomials, searched as
    ``grid.disk_margin``."""
    def alpha(w: np.ndarray) -> np.ndarray:
        z = np.exp(1j * w * T)
        L = np.polyval(num, z) / np.polyval(den, z)
        return 1.0 / np.abs(1.0 / (1.0 + L) - 0.5)

    return grid.disk_margin(alpha, T, crossovers)


def stack_margins(loops: list[Loop]) -> list[dict[str, float | bool]]:
    """``compute.loop_margins`` of every loop of a stack of one state size: batched where its
    polynomials are ``trusted``, else python-control's own (which then falls back to a frequency
    response, as it does for any such loop)."""
    A, BK, T = stack(loops)
    den = characteristic(A)
    num = characteristic(A - BK) - den  # det(zI - A + BK) = det(zI - A) (1 + L(z)), SISO
    ok = trusted(num, den)
    out = [None if ok[i] else loop_margins(loop) for i, loop in enumerate(loops)]
    if ok.any():
        for i, m in zip(np.flatnonzero(ok), polynomial_margins(A[ok], BK[ok], T[ok], num[ok], den[ok])):
            out[i] = m
    return out


def polynomial_margins(A: np.ndarray, BK: np.ndarray, T: np.ndarray, num: np.ndarray,
                       den: np.ndarray) -> list[dict[str, float | bool]]:
    """The margins of a stack of loops (A, B K, T) whose polynomials num / den are trusted."""
    closed = A - BK
    stable = spectral_radius(closed) < 1.0
    factor, wpc, low = gain_margins(stacked(A, BK), T, stable)
    lib = crossings(num, den, T)
    out = []
    for i in range(len(A)):
        pm = float(lib["pm"][i]) if np.isfinite(lib["pm"][i]) else math.nan
        wgc = float(lib["wgc"][i]) if np.isfinite(lib["wgc"][i]) and lib["wgc"][i] > 0 else math.nan
        ok = bool(stable[i])
        out.append({
            "gm_db": gain_db(factor[i]),
            "gm_low_db": lower_gain_db(low[i]),
            "gm_db_control": 20.0 * math.log10(lib["gm"][i]) if np.isfinite(lib["gm"][i]) and lib["gm"][i] > 0
            else math.inf,
            "pm_deg": pm, "wgc_rad_s": wgc, "wpc_rad_s": float(wpc[i]),
            "delay_margin_s": math.radians(pm) / wgc if ok and pm > 0 and np.isfinite(wgc) else math.nan,
            "disk_margin": disk_margin(num[i], den[i], T[i], (wgc, float(wpc[i]), *lib["near"][i])) if ok
            else math.nan,
            "stable": ok,
        })
    return out


def many_margins(loops: list[Loop]) -> list[dict[str, float | bool]]:
    """``compute.loop_margins`` of every loop, stacked by state size; a loop whose transfer has
    cancelling pole-zero pairs (a filter's) goes to ``compute.loop_margins`` alone."""
    out: list[dict | None] = [None] * len(loops)
    for i, loop in enumerate(loops):
        if loop.cancelling:
            out[i] = loop_margins(loop)
    for n in sorted({l.A.shape[0] for l in loops if not l.cancelling}):
        idx = [i for i, l in enumerate(loops) if l.A.shape[0] == n and not l.cancelling]
        for i, m in zip(idx, stack_margins([loops[i] for i in idx])):
            out[i] = m
    return out
