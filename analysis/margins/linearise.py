"""The six linearised loops of a run, from its stored columns: the raw loops (``loops.py``), or
with the Kalman filter on, those of ``filtered.py``."""

from __future__ import annotations

from analysis.margins.filtered import filtered_loops
from analysis.margins.loops import Loop, raw_loops


def run_loops(p: dict[str, float]) -> dict[str, Loop]:
    """The six loops of one run from its stored columns (nominal values, scales, gains, rates;
    the filter's settings when it flies the Kalman filter)."""
    return filtered_loops(p) if p.get("estimator", "none") == "kalman" else raw_loops(p)
