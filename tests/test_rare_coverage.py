"""What the rare-event intervals promise, over 100 studies each (slow: `python -m pytest -m slow`).

The closed form of tests/test_adaptive.py: a PD hover settles g |s - 1| / Kp_z from its target
for a mass scale s, here s ~ N(1.01, 0.05), so P(final_err_m > c) is the sum of two unequal
normal tails (8.4e-5 too heavy, 1.6e-5 too light). Each study is an ordinary one of its own
seed (pipeline run, then the design's table, pipeline/commands/repeated.py); a 95% interval must hold
the truth in 90% of them at least, and the coefficient of variation a study reports must be,
on average, within 25% of the spread of the estimates over the studies. Subset simulation flies
3 replications of 300 runs per level, below the default 4 x 1000, of 10 s hovers (settled to 7e-4
of their offset), to fit in CI's time: so few
runs per level bias each replication upward (+8 to 13%, benchmarks/rare_event_estimators.py),
which its interval has to cover too.
"""

import pytest
from scipy import stats
from scipy.optimize import brentq

from pipeline.commands.repeated import figures, repeated

pytestmark = pytest.mark.slow

G, KP_Z, SIGMA, MEAN = 3.711, 0.64, 0.05, 1.01
STUDIES = range(1, 101)


def p_fail(c: float) -> float:
    """P(final_err_m > c): the mass scale beyond 1 +- c Kp_z / g."""
    edge = c * KP_Z / G
    return stats.norm.sf((edge - (MEAN - 1)) / SIGMA) + stats.norm.sf((edge + (MEAN - 1)) / SIGMA)


C = brentq(lambda c: p_fail(c) - 1e-4, 0.5, 2.0)
HOVER = f"""
[study]
name = "coverage"
seed = 1
[simulation]
duration_s = 10.0
dynamics_hz = 100
[trajectory]
kind = "hover"
[controller]
kind = "linear"
[dispersions]
mass_scale = {{ dist = "normal", mean = {MEAN}, std = {SIGMA} }}
[rare_event]
failure = "final_err_m > {C:.8f}"
"""


def check(found: dict[str, float]) -> None:
    """The interval's coverage and the reported coefficient of variation against the spread."""
    print(found)  # python -m pytest -m slow -n 0 -s shows the figures
    assert found["estimates"] == found["studies"], found
    assert found["coverage"] >= 0.90, found
    assert abs(found["reported_cov"] / found["empirical_cov"] - 1) <= 0.25, found


def test_subset_simulation_intervals_hold_a_1e_4_two_sided_truth_in_90_percent_of_100_studies(tmp_path):
    spec = HOVER + 'method = "subset"\nsamples_per_level = 300\np0 = 0.1\nmax_levels = 8\nreplications = 3\n'
    check(figures(repeated(spec, STUDIES, tmp_path), p_fail(C)))


def test_importance_sampling_intervals_hold_a_1e_4_two_sided_truth_in_90_percent_of_100_studies(tmp_path):
    spec = HOVER + 'method = "importance"\nsamples = 1000\nsearch_budget = 100\n'
    check(figures(repeated(spec, STUDIES, tmp_path), p_fail(C)))
