"""Per-run random draws of parameters: uniform, normal and truly truncated normal (scipy.stats)."""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from functools import cached_property
from typing import Iterator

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


def draw_all(dispersions: tuple[Dispersion, ...], run_seed: int, tries: int) -> Iterator[dict[str, object]]:
    """Up to ``tries`` successive joint draws for one replicate, made as they are asked for.

    The caller takes the first valid one, conditioning on physical validity (e.g. an
    inertia that a rigid body can have) by rejection: true truncation, never clipping.
    """
    columns: dict[str, np.ndarray] = {}
    for d in dispersions:
        size = (tries, 3) if d.per_axis else (tries,)
        columns[d.name] = d.frozen.rvs(size=size, random_state=d.stream(run_seed))
    for i in range(tries):
        yield {name: (tuple(float(v) for v in values[i]) if values.ndim == 2 else float(values[i]))
               for name, values in columns.items()}
