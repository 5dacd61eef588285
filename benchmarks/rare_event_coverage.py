"""What the rare-event intervals promise on the lander case of issue 18, run by hand:

    python benchmarks/rare_event_coverage.py [STUDIES [WORKERS]]     (defaults: 40 studies, 2 workers)

The geometric controller on a 20 s circle with mass_scale ~ N(1, 0.05), no noise: P(mse_z > 1).
The truth comes from neither estimator: scipy's brentq finds the two mass edges where mse_z = 1
(the flight as `simulate` flies it), and the normal tails beyond them give P(fail). Then
STUDIES studies of seeds 1.. by subset simulation and as many by importance sampling, each an
ordinary study in its own store (pipeline/commands/repeated.py), and for each method: the share of 95%
intervals that hold the truth, the mean estimate over the truth, the estimates' coefficient of
variation beside the mean reported one, and the runs per study. About half an hour on 2 cores.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from scipy import optimize, stats

from pipeline.commands.repeated import figures, repeated
from pipeline.sim import RunParams, simulate

SIGMA = 0.05
CASE = """
[study]
name = "issue18"
seed = 1
[simulation]
duration_s = 20.0
[controller]
kind = "geometric"
[dispersions]
mass_scale = { dist = "normal", mean = 1.0, std = 0.05 }
[rare_event]
failure = "mse_z > 1.0"
"""
METHODS = {
    "subset simulation (4 replications x 1000 per level, p0 0.1)":
        'method = "subset"\nsamples_per_level = 1000\np0 = 0.1\nmax_levels = 8\nreplications = 4\n',
    "importance sampling (MultiFORM, 1000 samples)": 'method = "importance"\nsamples = 1000\nsearch_budget = 200\n',
}


def mse_z(mass_scale: float) -> float:
    """MSE z of the case's flight at one mass scale."""
    params = RunParams(controller="geometric", duration_s=20.0, mass_scale=mass_scale)
    return simulate(params).metrics["mse_z"]


def truth() -> tuple[float, float, float]:
    """The light and heavy mass edges where mse_z = 1, and P(fail) beyond them."""
    light = optimize.brentq(lambda s: mse_z(s) - 1.0, 1.0 - 8 * SIGMA, 1.0, xtol=1e-10)
    heavy = optimize.brentq(lambda s: mse_z(s) - 1.0, 1.0, 1.0 + 8 * SIGMA, xtol=1e-10)
    return light, heavy, stats.norm.cdf((light - 1) / SIGMA) + stats.norm.sf((heavy - 1) / SIGMA)


def main(studies: int = 40, workers: int = 2) -> None:
    """Print the truth, then each method's figures over ``studies`` studies."""
    light, heavy, p = truth()
    print(f"mse_z = 1 at mass_scale {light:.6f} and {heavy:.6f}: P(fail) = {p:.4g}")
    for name, table in METHODS.items():
        start = time.perf_counter()
        with tempfile.TemporaryDirectory() as folder:
            rows = repeated(CASE + table, range(1, studies + 1), Path(folder), workers)
        f = figures(rows, p)
        print(f"{name}: {f['estimates']} estimates of {f['studies']} studies, 95% interval holds the truth in "
              f"{f['coverage']:.0%}, mean estimate / truth {f['mean_over_truth']:.3f}, coefficient of variation "
              f"{f['empirical_cov']:.3f} over the studies against {f['reported_cov']:.3f} reported on average, "
              f"{f['runs']:.0f} runs per study ({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main(*map(int, sys.argv[1:3]))
