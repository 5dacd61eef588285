"""A sequential claim flown: 120 whole `pipeline run` studies whose failure is exactly Bernoulli(0.2).

Fuel grows with the true mass (checked here on a grid), and the mass is uniform on
[0.8, 1.2], so a requirement at the fuel of mass 1.12 fails exactly 20% of the runs.
Claiming 80% success at 95% confidence is then claiming exactly the truth: the design's
exact error rate (shown, and refuted) is at most 5%, and of 120 flown studies no more may
show (or refute) the claim than that rate gives with probability 0.999: 14 (11.7%), the
binomial's 99.9% quantile, so a true rate of 5% fails this test once in a thousand runs of
it. That is the flown check's real tolerance: it tells 5% from the 18% of the rule this
design replaced (shown in 24 of 120 such studies; 14 or fewer with probability 0.04), not
5% from 8%. The 5% itself is the design's exact figure, asserted first.
"""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pipeline.commands.run import run_study
from analysis.stored import load
from pipeline.expand.stopping import case_states, design_figures
from pipeline.sim import RunParams, simulate
from pipeline.spec import load_spec

FLIGHT = dict(duration_s=1.0, dynamics_hz=1000, trajectory="hover")
STUDIES = 120


def fuel(mass_scale: float) -> float:
    return simulate(RunParams(**FLIGHT, mass_scale=mass_scale)).metrics["fuel_kg"]


SPEC = """
[study]
name = "bernoulli"
seed = {seed}

[simulation]
duration_s = 1.0
dynamics_hz = 1000

[trajectory]
kind = "hover"

[dispersions]
mass_scale = {{ dist = "uniform", low = 0.8, high = 1.2 }}

[stopping]
batch = 10
max_replicates = 300
claim = {{ reliability = 0.8, confidence = 0.95 }}

[requirements]
fuel_kg_max = {threshold!r}
mse_z_max = 1e9
max_tilt_deg_max = 90.0
osc_tilt_deg_max = 90.0
"""


@pytest.mark.slow
def test_a_claim_of_the_true_reliability_is_shown_no_more_often_than_a_five_percent_error_allows(tmp_path):
    assert np.all(np.diff([fuel(m) for m in np.linspace(0.8, 1.2, 81)]) > 0)
    threshold = fuel(0.8 + 0.4 * 0.8)
    verdicts = []
    for seed in range(STUDIES):
        path = tmp_path / f"s{seed}.toml"
        path.write_text(SPEC.format(seed=seed, threshold=threshold))
        store = run_study(path, tmp_path / f"store{seed}", quiet=True, say=lambda s: None)
        spec, runs = load_spec(path), load(store.root)
        state, = case_states(spec, runs).values()
        assert state.closed and state.failures == int((runs["fuel_kg"] > threshold).sum()) and len(runs) == state.judged
        verdicts.append(state.claim)
    figures = design_figures(spec.stopping)
    shown, refuted = verdicts.count("shown"), verdicts.count("refuted")
    print(f"\n{STUDIES} studies at the claimed reliability: shown {shown}, refuted {refuted}, open "
          f"{verdicts.count('open')}; the design's exact error rates {figures['error_rate']:.4f} (shown), "
          f"{figures['refute_error_rate']:.4f} (refuted), expected runs {figures['expected_runs']:.1f}")
    # the design's exact error rates, and what 120 studies at those rates give at the most
    assert figures["error_rate"] <= 0.05 and figures["refute_error_rate"] <= 0.05
    top = stats.binom.ppf(0.999, STUDIES, 0.05)  # 14: the old rule's 0.18 gives 21.6 on average
    assert top == 14 and stats.binom.cdf(top, STUDIES, 0.18) < 0.05  # the bound tells 5% from the old 18%
    assert shown <= top and refuted <= top, pd.Series(verdicts).value_counts()
