"""Per-run random draws of parameters: uniform, normal and truly truncated normal.

Every draw maps a uniform through the distribution's inverse CDF; where the
uniforms come from (each parameter's own stream of the replicate's seed, or a
design) is ``pipeline/expand/draws.py``'s business. The uniform and normal
inverse CDFs are scipy.stats's own formulas (an affine map, and
``scipy.special.ndtri``), bit for bit (tests/test_expand.py); a truncated
normal takes OpenTURNS's ``TruncatedNormal`` quantile, imported only then.
Not ``scipy.stats.truncnorm``: its ppf goes through numpy's log and exp,
whose last bit depends on the CPU (numpy picks AVX-512 code where the CPU has
it), and a drawn value's last bit is in its run id: the same spec gave other
run ids on another machine. OpenTURNS computes in its own C++ with the C
library's log and exp: the same with numpy's AVX-512 code on or off
(tests/test_dispersion_machines.py), on every x86-64 CPU with FMA (AVX2 or
later; glibc and OpenBLAS pick other code without it).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from scipy import special

from pipeline.sim.params import ELEMENTS, from_elements

if TYPE_CHECKING:
    import openturns

EDGE = 1e-12
"""A draw's uniforms are kept in [EDGE, 1 - EDGE]: its values stay within those quantiles, where
the spec loader checks that the vehicle is valid (a normal's reach, 7 sigma)."""

DISTRIBUTIONS = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "truncnorm": ("mean", "std", "low", "high"),
}


@dataclass(frozen=True)
class Dispersion:
    """A distribution of one parameter; ``per_axis`` draws the elements of a vector apart (each its
    own column of a joint draw): inertia's three axes when asked, a campaign vector's always."""

    name: str
    dist: str
    args: tuple[tuple[str, float], ...]  # (argument, value) in DISTRIBUTIONS order
    per_axis: bool = False

    def ppf(self, u: np.ndarray | list[float]) -> np.ndarray:
        """The inverse CDF at ``u``, as scipy.stats computes it (``q * scale + loc``); a truncated
        normal through OpenTURNS's quantile: true truncation, no redraw."""
        a, u = dict(self.args), np.asarray(u, dtype=float)
        if self.dist == "uniform":
            return u * (a["high"] - a["low"]) + a["low"]
        if self.dist == "normal":
            return special.ndtri(u) * a["std"] + a["mean"]
        import openturns as ot

        law, mirrored = self.truncated
        q = np.array(law.computeQuantile(ot.Point((1.0 - u if mirrored else u).ravel())), dtype=float).reshape(u.shape)
        return np.clip(2.0 * a["mean"] - q, a["low"], a["high"]) if mirrored else q

    @cached_property
    def truncated(self) -> tuple[openturns.TruncatedNormal, bool]:
        """The ``openturns.TruncatedNormal`` the quantile is read from (made once, as it is asked
        often), and whether it is the mirror image about the mean: OpenTURNS computes the quantile
        from Phi(a) + u (Phi(b) - Phi(a)), which loses its digits when Phi(a) is near 1, a truncation
        above the mean (mean 1, std 0.01 in [1.09, 1.2] drew 1.2 every time); below the mean it
        keeps them, and X = 2 mean - Y, Y truncated to the mirrored bounds, is the same law."""
        import openturns as ot

        a = dict(self.args)
        if a["low"] > a["mean"]:
            return ot.TruncatedNormal(a["mean"], a["std"], 2.0 * a["mean"] - a["high"], 2.0 * a["mean"] - a["low"]), True
        return ot.TruncatedNormal(a["mean"], a["std"], a["low"], a["high"]), False

    def stream(self, run_seed: int) -> np.random.Generator:
        """This parameter's own random stream for a run: adding a dispersion moves no other draw."""
        key = zlib.crc32(self.name.encode())
        return np.random.default_rng(np.random.SeedSequence(run_seed, spawn_key=(1, key)))

    @property
    def width(self) -> int:
        """Uniforms per draw: a vector's element count when drawn per element, else 1."""
        return len(ELEMENTS[self.name]) if self.per_axis else 1

    def uniforms(self, run_seed: int, tries: int) -> np.ndarray:
        """The first ``tries`` draws' uniforms of a run (tries x width): its stream, in order, so
        that try t is the same however many are asked for."""
        return self.stream(run_seed).random((tries, self.width))


def as_parameters(values: np.ndarray, dispersions: tuple[Dispersion, ...]) -> dict[str, object]:
    """One joint draw (its columns in dispersion order) as run parameters: floats, or a vector's
    value for one drawn per element."""
    out: dict[str, object] = {}
    i = 0
    for d in dispersions:
        part = values[i:i + d.width]
        out[d.name] = from_elements(d.name, tuple(float(v) for v in part)) if d.per_axis else float(part[0])
        i += d.width
    return out
