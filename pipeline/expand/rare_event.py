"""``[rare_event]``: what the two estimators share (pipeline/expand/subset.py,
pipeline/expand/importance.py): the failure event as OpenTURNS sees it, the limit state it
calls, and the estimate they return. The joint distribution they explore is
``pipeline/spec/joint.py``'s ``openturns_distribution``.

OpenTURNS calls the limit state for batches of points, and each batch is flown as ordinary
runs. Whatever the limit state raises (a replay that reached runs the store lacks, Ctrl-C)
comes back out of OpenTURNS as a RuntimeError of its own, or not at all (MultiFORM ends a
search whose function raised as if the search had failed): ``LimitState`` keeps the
exception so that the estimator raises it as it was, never an estimate built on a gap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from pipeline.spec.study import RareEvent, Spec

BIG = 1e300  # a failed run's limit-state value: far on the failure side


@dataclass
class RareResult:
    """A case's failure probability estimate; an empty p_fail says why in ``note``."""

    p_fail: float
    cov: float
    levels: int
    thresholds: list[list[float]]  # subset simulation: each replication's levels
    n_runs: int
    ci_lo: float = math.nan
    ci_hi: float = math.nan
    note: str = ""
    n_independent: int = 0  # the independent replications (subset) or samples (importance) the interval rests on
    interval: str = ""  # how the interval was made
    design_points: list[dict[str, float]] = field(default_factory=list)  # importance sampling's centres
    betas: list[float] = field(default_factory=list)  # their distances from the standard space's origin


class LimitState:
    """A batch function for OpenTURNS that remembers the first exception it raised."""

    def __init__(self, batch: Callable[[np.ndarray], list[list[float]]]) -> None:
        self.batch = batch
        self.raised: BaseException | None = None

    def __call__(self, X) -> list[list[float]]:
        """The limit-state values of the points X (a point per row)."""
        try:
            return self.batch(np.array(X))
        except BaseException as err:
            self.raised = self.raised or err
            raise

    def reraise(self, *expected: type[BaseException]) -> None:
        """Raise what the batch function raised, unless it is of an ``expected`` type."""
        if self.raised is not None and not isinstance(self.raised, expected):
            raise self.raised


def limit_value(row: dict, conditions: tuple[tuple[str, bool, float], ...]) -> float:
    """The value whose exceedance of the event's threshold is failure. One condition: the metric
    itself. Several: the largest relative margin, max of +-(metric - threshold) / |threshold|
    (failure above 0). A run that did not end ok is a failure."""
    (metric, above, _), = conditions[:1]
    if row["status"] != "ok":
        return BIG if above or len(conditions) > 1 else -BIG
    if len(conditions) == 1:
        return float(row[metric])
    return max((1 if up else -1) * (float(row[m]) - t) / abs(t) for m, up, t in conditions)


def in_failure_set(row: dict, r: RareEvent) -> bool:
    """True for a run in a [rare_event]'s failure set."""
    above, threshold = event_threshold(r)
    value = limit_value(row, r.conditions)
    return value > threshold if above else value < threshold


def event_threshold(r: RareEvent) -> tuple[bool, float]:
    """(failure above?, threshold) of the value ``limit_value`` gives."""
    if len(r.conditions) == 1:
        return r.conditions[0][1], r.conditions[0][2]
    return True, 0.0


def threshold_event(spec: Spec, limit: LimitState, joint):
    """The failure event of [rare_event] as OpenTURNS sees it: the limit state over the joint
    distribution, beyond the threshold."""
    import openturns as ot

    d = sum(disp.width for disp in spec.dispersions)
    output = ot.CompositeRandomVector(ot.PythonFunction(d, 1, func_sample=limit), ot.RandomVector(joint))
    above, threshold = event_threshold(spec.rare_event)
    return ot.ThresholdEvent(output, ot.Greater() if above else ot.Less(), threshold)
