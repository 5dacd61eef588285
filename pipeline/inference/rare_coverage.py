"""What the [rare_event] intervals are: approximate, and how often they held the truth when the
repo's own checks measured it. Subset simulation's is lognormal with Student's t over a few
independent replications, importance sampling's the normal interval of a weighted mean: neither
is exact, so a verdict on one rests on these measured figures, never on a nominal 95%."""

from __future__ import annotations

MEASURED = {
    "subset": "90/100 studies of a two-sided 1e-4 closed form at 3 replications x 300 runs per level, 95/100 "
              "when those hovers flew 20 s, not 10 (python -m "
              "pytest -m slow -n 0 -s tests/test_rare_coverage.py -k subset) and 36/40 on the lander case of issue 18 "
              "at 4 x 1000 (python benchmarks/rare_event_coverage.py); at other settings unmeasured",
    "importance": "97/100 studies of a two-sided 1e-4 closed form at 1000 samples, search budget 100, 94/100 "
                  "when those hovers flew 20 s, not 10 (python -m "
                  "pytest -m slow -n 0 -s tests/test_rare_coverage.py -k importance); at other settings unmeasured",
}
"""Per method, the measured coverage of its nominal 95% interval and the command that measures it."""


def approximate(method: str, how: str) -> str:
    """How a [rare_event] interval was made (``how``), labelled approximate with its measured coverage."""
    return f"approximate 95%: {how}; held the truth in {MEASURED[method]}"
