"""Per-run random draws of parameters: uniform, normal and truly truncated normal (scipy.stats).

Every draw is a uniform from the parameter's own stream of the replicate's
seed, mapped through the distribution's inverse CDF.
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


def first_draws(dispersions: tuple[Dispersion, ...], seeds: list[int]) -> dict[str, np.ndarray]:
    """The first joint draw of every replicate (replicates x width per dispersion), the inverse
    CDFs applied once to all replicates."""
    return {d.name: d.values(np.array([d.uniforms(seed, 1)[0] for seed in seeds])) for d in dispersions}


def draw(dispersions: tuple[Dispersion, ...], run_seed: int, t: int) -> dict[str, np.ndarray]:
    """Try t (0 first) of the joint draw of one replicate."""
    return {d.name: d.values(d.uniforms(run_seed, t + 1)[t]) for d in dispersions}


def as_parameters(draws: dict[str, np.ndarray], dispersions: tuple[Dispersion, ...]) -> dict[str, object]:
    """A joint draw as run parameters: floats, or 3-tuples for per-axis vectors."""
    return {d.name: tuple(float(v) for v in draws[d.name]) if d.per_axis else float(draws[d.name][0])
            for d in dispersions}
