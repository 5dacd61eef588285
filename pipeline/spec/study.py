"""What a validated study is: ``Spec`` and the tables it holds (the design tables' own
dataclasses among them), as ``load_spec`` returns them.

Plain frozen dataclasses with the few properties read off them; reading and checking the
file is ``pipeline/spec/load.py``'s, and nothing here imports it.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipeline.sim.codes import OSCILLATION_MIN_FLOWN_S
from pipeline.spec.dispersions import Dispersion
from pipeline.spec.keys import IMPORTANCE_KEYS, SUBSET_KEYS
from pipeline.vocabulary import METRICS

SPEC_METRICS = [*METRICS, "t_end_s"]
"""What a requirement, a [stopping] target or a design may name: every metric and the flight's end."""
MARGIN_REQUIREMENTS = {"gm_db_min": 6.0, "pm_deg_min": 25.0}
"""The margins every study judges unless it says otherwise: the classical 6 dB, and a phase margin
below the classical 30 deg, which the paper's own lateral loops miss (29.4 deg nominal, 26.4 deg at
worst over the campaign's mass and inertia box; docs/choices.md, "Margins"): a default must
not fail a healthy vehicle. A study that asks for 30 writes pm_deg_min = 30 (studies/campaign.toml)."""
DEFAULT_REQUIREMENTS = {"mse_z_max": 1.0, "max_tilt_deg_max": 30.0, "osc_tilt_deg_max": 3.0, **MARGIN_REQUIREMENTS}
DESCENT_REQUIREMENTS = {"td_vz_m_s_max": 1.5, "td_vh_m_s_max": 0.5, "td_tilt_deg_max": 5.0, "td_rate_deg_s_max": 10.0,
                        "td_miss_m_max": 2.0}  # a legged lander's gear limits (docs/model.md, "Descent and touchdown")


def default_requirements(kinds: set[str]) -> dict[str, float]:
    """The default requirements of a study whose cases fly these trajectory kinds: a descent's add
    its touchdown limits (judged only on the runs that have the metric)."""
    return {**DEFAULT_REQUIREMENTS, **(DESCENT_REQUIREMENTS if "descent" in kinds else {})}


def trajectory_kinds(fixed: dict[str, Any], sweep: dict[str, list[Any]]) -> set[str]:
    """The trajectory kinds a study's cases fly (swept, fixed, or the default circle)."""
    return set(sweep.get("trajectory", [fixed.get("trajectory", "circle")]))
MEASURED_FROM_S = {"osc_tilt_deg": OSCILLATION_MIN_FLOWN_S}  # empty (NaN) for a run that flew less


@dataclass(frozen=True)
class Correlation:
    """The correlation rho of the normal scores of two dispersed parameters (Gaussian copula)."""

    a: str
    b: str
    rho: float


@dataclass(frozen=True)
class Stopping:
    """Sequential stopping: add ``batch`` replicates to every open case until its targets hold."""

    batch: int
    max_replicates: int
    p_fail_halfwidth: float | None
    mean_halfwidth: tuple[tuple[str, float], ...]  # (metric, 95% t half-width of its mean)
    claim: tuple[float, float] | None  # (reliability, confidence): close once shown or refuted


@dataclass(frozen=True)
class Sensitivity:
    """Variance-based sensitivity over the dispersions: a Saltelli design of n (d + 2) runs per case."""

    method: str
    n: int


@dataclass(frozen=True)
class RareEvent:
    """A small failure probability by subset simulation (samples_per_level, p0, max_levels, and
    the independent replications whose spread gives the interval) or importance sampling
    (samples, search_budget). Failure: any of the conditions (metric, above, threshold),
    ``metric > threshold`` when above, or a run that did not end ok."""

    method: str
    conditions: tuple[tuple[str, bool, float], ...]
    samples_per_level: int = 0
    p0: float = 0.0
    max_levels: int = 0
    samples: int = 0
    search_budget: int = 0
    replications: int = 0

    @property
    def replication_runs(self) -> int:
        """The most runs one subset simulation can take: every level."""
        return self.samples_per_level * (self.max_levels + 1)

    @property
    def max_runs(self) -> int:
        """The most runs a case can take: every level of every replication, or the search and
        the samples."""
        if self.method == "importance":
            return self.search_budget + self.samples
        return self.replications * self.replication_runs

    def settings(self) -> dict[str, Any]:
        """The method's keys and values, as a spec writes them."""
        keys = IMPORTANCE_KEYS if self.method == "importance" else SUBSET_KEYS
        return {k: getattr(self, k) for k in keys}

    def describe(self) -> str:
        """The failure event as the spec writes it."""
        return " or ".join(f"{m} {'>' if above else '<'} {t:g}" for m, above, t in self.conditions)


@dataclass(frozen=True)
class WorstCase:
    """The dispersions' box searched for the extreme of one metric, within ``budget`` runs per case."""

    metric: str
    maximize: bool
    budget: int


@dataclass(frozen=True)
class Verify:
    """[verify]: the reliability `pipeline verify` checks, the confidence of its statements, and
    whether `--strict` may pass a verdict on an approximate bound (a [rare_event] interval)."""

    reliability: float = 0.99
    confidence: float = 0.95
    accept_approximate: bool = False


@dataclass(frozen=True)
class Spec:
    """A validated study: fixed parameters, the sweep, dispersions, requirements and traces."""

    path: Path
    name: str
    description: str
    seed: int
    replicates: int
    fixed: dict[str, Any]  # parameter -> value, from the parameter tables (snr_db resolved)
    sweep: dict[str, list[Any]]  # parameter -> values, in the spec's order
    dispersions: tuple[Dispersion, ...]
    requirements: dict[str, float]
    trace_hz: int
    trace_replicates: int
    sampler: str = "random"  # how replicate r's dispersion draw is made (keys.SAMPLERS)
    correlations: tuple[Correlation, ...] = ()
    stopping: Stopping | None = None  # then replicates = max_replicates, and each case stops early
    sensitivity: Sensitivity | None = None  # then replicates = n (d + 2), the Saltelli design's rows
    rare_event: RareEvent | None = None  # then replicates = its most runs per case
    worst_case: WorstCase | None = None  # then replicates = budget
    verify: Verify = Verify()  # what `pipeline verify` checks (a [stopping] claim's own, when it has one)

    @property
    def adaptive(self) -> bool:
        """A design whose next runs depend on the last ones' results (pipeline/expand/adaptive.py)."""
        return bool(self.rare_event or self.worst_case)

    def case_values(self) -> list[dict[str, Any]]:
        """Every combination of the sweep (full factorial), in the spec's order."""
        names = list(self.sweep)
        return [dict(zip(names, combo)) for combo in itertools.product(*self.sweep.values())]
