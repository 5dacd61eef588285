"""The exact operating characteristic of a [stopping] claim's group-sequential design, beside the
rule it replaced (one look's exact bound re-tested at every look), run by hand:

    python benchmarks/stopping_design.py [BATCH MAX RELIABILITY CONFIDENCE]

Defaults: studies/reliability_claim.toml (batch 50, max 3000, 99% at 95%). For true failure
probabilities from the claimed one down to a tenth of it: P(shown), P(refuted), expected runs.
"""

from __future__ import annotations

import sys

import numpy as np
from scipy import stats

from pipeline.inference.sequential import Design, claim_design, look_sizes, operating


def naive_design(batch: int, top: int, reliability: float, confidence: float) -> Design:
    """One look's one-sided Clopper-Pearson bounds (scipy's beta quantiles) at every look."""
    lower, upper = [], []
    for n in look_sizes(batch, top):
        f = np.arange(n + 1)
        with np.errstate(invalid="ignore"):
            low = np.where(f < n, stats.beta.ppf(1 - confidence, n - f, f + 1), 0.0)
            high = np.where(f > 0, stats.beta.ppf(confidence, n - f + 1, f), 1.0)
        shown, refuted = np.nonzero(low >= reliability)[0], np.nonzero(high < reliability)[0]
        lower.append(int(shown[-1]) if len(shown) else -1)
        upper.append(int(refuted[0]) if len(refuted) else n + 1)
    return Design(look_sizes(batch, top), tuple(lower), tuple(upper))


def main(batch: int = 50, top: int = 3000, reliability: float = 0.99, confidence: float = 0.95) -> None:
    p0 = 1.0 - reliability
    designs = {"sequential (this code)": claim_design(batch, top, reliability, confidence),
               "one look re-tested": naive_design(batch, top, reliability, confidence)}
    print(f"claim {reliability:g} at {confidence:g}, batch {batch}, max {top}: P(shown) / P(refuted) / expected runs")
    print(f"{'true P(fail)':>14} " + " ".join(f"{name:>34}" for name in designs))
    for p in (p0, p0 / 2, p0 / 5, p0 / 10, 0.0):
        cells = [operating(d, p) for d in designs.values()]
        print(f"{p:14.5g} " + " ".join(f"{c.p_lower:10.4f} {c.p_upper:10.4f} {c.expected_runs:12.1f}" for c in cells))


if __name__ == "__main__":
    args = sys.argv[1:]
    main(*(int(a) for a in args[:2]), *(float(a) for a in args[2:4])) if args else main()
