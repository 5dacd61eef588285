"""Per-run random draws of parameters: uniform, normal and truly truncated normal (scipy.stats).

Every draw maps a uniform through the distribution's inverse CDF; where the
uniforms come from (each parameter's own stream of the replicate's seed, or a
design) is ``pipeline/expand/design.py``'s business.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import stats

DISTRIBUTIONS = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "truncnorm": ("mean", "std", "low", "high"),
}


@dataclass(frozen=True)
class Dispersion:
    """A distribution of one parameter; ``per_axis`` draws the three axes of a vector apart."""

    name: str
    dist: str
    args: tuple[tuple[str, float], ...]  # (argument, value) in DISTRIBUTIONS order
    per_axis: bool = False

    @cached_property
    def frozen(self) -> stats.rv_continuous:
        """The scipy.stats distribution (made once: freezing costs more than a draw)."""
        a = dict(self.args)
        if self.dist == "uniform":
            return stats.uniform(a["low"], a["high"] - a["low"])
        if self.dist == "normal":
            return stats.norm(a["mean"], a["std"])
        lo, hi = (a["low"] - a["mean"]) / a["std"], (a["high"] - a["mean"]) / a["std"]
        return stats.truncnorm(lo, hi, loc=a["mean"], scale=a["std"])

    def stream(self, run_seed: int) -> np.random.Generator:
        """This parameter's own random stream for a run: adding a dispersion moves no other draw."""
        key = zlib.crc32(self.name.encode())
        return np.random.default_rng(np.random.SeedSequence(run_seed, spawn_key=(1, key)))

    @property
    def width(self) -> int:
        """Uniforms per draw: 3 for a per-axis vector, else 1."""
        return 3 if self.per_axis else 1

    def uniforms(self, run_seed: int, tries: int) -> np.ndarray:
        """The first ``tries`` draws' uniforms of a run (tries x width): its stream, in order, so
        that try t is the same however many are asked for."""
        return self.stream(run_seed).random((tries, self.width))

    def values(self, u: np.ndarray) -> np.ndarray:
        """Draws from the distribution by its inverse CDF (a truncated normal through its own ppf:
        true truncation)."""
        return self.frozen.ppf(u)


def as_parameters(values: np.ndarray, dispersions: tuple[Dispersion, ...]) -> dict[str, object]:
    """One joint draw (its columns in dispersion order) as run parameters: floats, or 3-tuples
    for per-axis vectors."""
    out: dict[str, object] = {}
    i = 0
    for d in dispersions:
        part = values[i:i + d.width]
        out[d.name] = tuple(float(v) for v in part) if d.per_axis else float(part[0])
        i += d.width
    return out
