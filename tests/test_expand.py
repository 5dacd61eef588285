"""Expansion: counts, ids, seeds shared across cases, dispersion draws."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import examples
from scipy import special, stats

from pipeline.expand.cases import Expansion, cases, expand
from pipeline.expand.cases import replicate_seed
from pipeline.spec import load_spec
from pipeline.spec.dispersions import Dispersion

UNIFORMS = st.lists(st.floats(1e-12, 1 - 1e-12), min_size=6, max_size=6).map(np.array)


def test_runs_are_cases_times_replicates_with_unique_ids(tiny_spec):
    runs = list(expand(load_spec(tiny_spec(replicates=5))))
    assert len(runs) == 4 * 5
    assert len({r.run_id for r in runs}) == 20
    assert len({r.case_id for r in runs}) == 4
    assert sorted({r.replicate for r in runs}) == [0, 1, 2, 3, 4]


def test_run_ids_do_not_depend_on_the_order_of_the_sweep(write_spec):
    a = write_spec("""
        [study]
        name = "a"
        replicates = 2
        [noise]
        snr_db = 60.0
        [sweep]
        controller = ["linear", "geometric"]
        kp_z = [0.5, 0.64]
        """, "a")
    b = write_spec("""
        [study]
        name = "a"
        replicates = 2
        [noise]
        snr_db = 60.0
        [sweep]
        kp_z = [0.64, 0.5]
        controller = ["geometric", "linear"]
        """, "b")
    ids_a = {(r.run_id, r.case_id) for r in expand(load_spec(a))}
    ids_b = {(r.run_id, r.case_id) for r in expand(load_spec(b))}
    assert ids_a == ids_b and len(ids_a) == 8


def test_replicate_r_shares_its_seed_and_dispersion_draw_across_cases(tiny_spec):
    runs = list(expand(load_spec(tiny_spec(replicates=4))))
    for r in range(4):
        same = [run for run in runs if run.replicate == r]
        assert len({run.params.seed for run in same}) == 1
        assert len({run.params.mass_scale for run in same}) == 1
    assert len({run.params.mass_scale for run in runs}) == 4  # replicates differ
    assert replicate_seed(11, 0) != replicate_seed(11, 1) != replicate_seed(12, 1)


def test_truncated_normal_is_truly_truncated_and_inertia_stays_valid(write_spec):
    spec = load_spec(write_spec("""
        [study]
        name = "disp"
        replicates = 2000
        [dispersions]
        inertia_scale = { dist = "truncnorm", mean = 1.0, std = 0.1, low = 0.7, high = 1.3, per_axis = true }
        """))
    scales = np.array([r.params.inertia_scale for r in expand(spec)])
    assert scales.min() > 0.7 and scales.max() < 1.3
    # no pile-up at the bounds, as clipping would give
    assert np.mean(scales > 1.29) < 0.001 and np.mean(scales < 0.71) < 0.001
    # the three axes are drawn independently
    assert abs(np.corrcoef(scales.T)[0, 1]) < 0.1
    # and the inertia a rigid body can have: Jxx + Jyy >= Jzz with J = (1500, 1500, 2250)
    J = scales * np.array([1500.0, 1500.0, 2250.0])
    assert np.all(J[:, 0] + J[:, 1] >= J[:, 2])
    # the x axis follows the truncated normal (rejection on the joint triangle rule barely touches it)
    ks = stats.kstest(scales[:, 0], stats.truncnorm(-3, 3, loc=1.0, scale=0.1).cdf)
    assert ks.pvalue > 0.001


@settings(max_examples=examples(200), deadline=None)
@given(u=UNIFORMS, centre=st.floats(-1e3, 1e3), width=st.floats(1e-6, 1e3))
def test_uniform_and_normal_draws_are_scipy_stats_ppf_bit_for_bit(u, centre, width):
    low, high = centre - width, centre + width
    uniform = Dispersion("mass_scale", "uniform", (("low", low), ("high", high)))
    np.testing.assert_array_equal(uniform.ppf(u), stats.uniform(low, high - low).ppf(u))
    normal = Dispersion("mass_scale", "normal", (("mean", centre), ("std", width)))
    np.testing.assert_array_equal(normal.ppf(u), stats.norm(centre, width).ppf(u))


@settings(max_examples=examples(50), deadline=None)
@given(u=UNIFORMS, low=st.floats(0.4, 1.1), span=st.floats(0.02, 0.8))
def test_truncated_normal_draws_invert_the_truncated_normal_cdf(u, low, span):
    """The code takes OpenTURNS's TruncatedNormal; this checks it against the distribution's own
    definition, written here: F(x) = (Phi(x') - Phi(a)) / (Phi(b) - Phi(a)), x' = (x - mean) / std,
    with the standardised bounds a, b; its inverse mean + std Phi^-1(Phi(a) + u (Phi(b) - Phi(a)))
    is exact to 1e-9 over these bounds (a >= -3: no tail where Phi loses digits), and against
    scipy.stats.truncnorm, another library's ppf, to 1e-12 relative."""
    high = low + span
    d = Dispersion("mass_scale", "truncnorm", (("mean", 1.0), ("std", 0.2), ("low", low), ("high", high)))
    a, b = (low - 1.0) / 0.2, (high - 1.0) / 0.2
    Pa, Pb = special.ndtr(a), special.ndtr(b)
    x = d.ppf(u)
    np.testing.assert_allclose((special.ndtr((x - 1.0) / 0.2) - Pa) / (Pb - Pa), u, rtol=0, atol=1e-9)
    np.testing.assert_allclose(x, 1.0 + 0.2 * special.ndtri(Pa + u * (Pb - Pa)), rtol=0, atol=1e-9)
    np.testing.assert_allclose(x, stats.truncnorm(a, b, loc=1.0, scale=0.2).ppf(u), rtol=1e-12, atol=0)
    assert np.all((low <= x) & (x <= high))


@pytest.mark.parametrize("low,high", [(1.07, 1.1), (1.09, 1.2), (1.2, 1.3), (0.7, 0.8), (1.0, 1.5), (0.995, 1.1)])
def test_a_truncation_far_from_the_mean_draws_scipys_truncated_normal(low, high):
    """Mean 1, std 0.01: bounds 7 to 30 sigma above (or below) the mean, where Phi(a) is within 1e-12
    of 1 (of 0). OpenTURNS's own quantile there lost its digits (every draw at `high`); the code
    mirrors a truncation above the mean. scipy.stats.truncnorm (log-space tails) is the reference:
    to 1e-9 relative, within the bounds, and the mean of the draws that of the law."""
    from scipy import stats

    d = Dispersion("mass_scale", "truncnorm", (("mean", 1.0), ("std", 0.01), ("low", low), ("high", high)))
    u = np.random.default_rng(7).random(20000)
    law = stats.truncnorm((low - 1.0) / 0.01, (high - 1.0) / 0.01, loc=1.0, scale=0.01)
    x = d.ppf(u)
    np.testing.assert_allclose(x, law.ppf(u), rtol=1e-9, atol=0)
    assert np.all((low <= x) & (x <= high))
    assert abs(x.mean() - law.mean()) < 4 * law.std() / np.sqrt(len(u))


def test_a_symmetric_truncated_normal_has_its_mean_as_median_and_its_bounds_as_ends():
    d = Dispersion("mass_scale", "truncnorm", (("mean", 1.0), ("std", 0.2), ("low", 0.9), ("high", 1.1)))
    lo, median, hi = d.ppf([0.0, 0.5, 1.0])
    assert (lo, hi) == (0.9, 1.1) and abs(median - 1.0) < 1e-12


def test_adding_a_dispersion_moves_no_other_draw(write_spec):
    one = write_spec("""
        [study]
        name = "d"
        replicates = 5
        [dispersions]
        mass_scale = { dist = "uniform", low = 0.8, high = 1.2 }
        """, "one")
    two = write_spec("""
        [study]
        name = "d"
        replicates = 5
        [dispersions]
        kp_z = { dist = "normal", mean = 0.64, std = 0.01 }
        mass_scale = { dist = "uniform", low = 0.8, high = 1.2 }
        """, "two")
    m1 = [r.params.mass_scale for r in expand(load_spec(one))]
    m2 = [r.params.mass_scale for r in expand(load_spec(two))]
    assert m1 == m2


def test_noise_free_cases_have_the_same_seed_so_noise_is_paired(tiny_spec):
    runs = list(expand(load_spec(tiny_spec(replicates=2))))
    by_case = {}
    for r in runs:
        by_case.setdefault(r.case_id, []).append(r.params.seed)
    assert len({tuple(v) for v in by_case.values()}) == 1


NOISE_SWEEP = """
[study]
name = "det"
seed = 4
replicates = 5
[simulation]
duration_s = 1.0
[sweep]
controller = ["linear", "geometric"]
snr_db = [inf, 40.0]
"""


def test_a_case_without_random_input_is_one_experiment_run_once(write_spec, capsys):
    from pipeline.commands.expand import expand_study

    spec = load_spec(write_spec(NOISE_SWEEP))
    runs = list(expand(spec))
    by_snr = {}
    for r in runs:
        by_snr.setdefault(r.params.sensor_snr_db, []).append(r)
    assert len(by_snr[np.inf]) == 2 and {r.replicate for r in by_snr[np.inf]} == {0}
    assert not any(r.random for r in by_snr[np.inf])
    assert len(by_snr[40.0]) == 10 and all(r.random for r in by_snr[40.0])
    expand_study(spec.path)
    out = capsys.readouterr().out
    assert "4 cases x 5 replicates, 2 of them run once = 12 runs" in out
    assert "saves 8 of 20 runs" in out


def test_absolute_sigma_makes_a_case_random_and_zero_sigma_does_not(write_spec):
    text = NOISE_SWEEP.replace("snr_db = [inf, 40.0]", "position_sigma_m = [0.0, 0.01]")
    runs = list(expand(load_spec(write_spec(text))))
    assert sorted(len([r for r in runs if r.params.position_sigma_m == s]) for s in (0.0, 0.01)) == [2, 10]


def test_a_dispersion_makes_every_case_random(tiny_spec):
    runs = list(expand(load_spec(tiny_spec(replicates=3))))
    assert len(runs) == 12 and all(r.random for r in runs)


def test_ids_ignore_parameters_given_at_their_default(write_spec):
    plain = load_spec(write_spec(NOISE_SWEEP, "plain"))
    explicit = load_spec(write_spec(NOISE_SWEEP + "[controller]\nkp_z = 0.64\nweight = 7.0\n", "explicit"))
    assert [(r.run_id, r.case_id) for r in expand(plain)] == [(r.run_id, r.case_id) for r in expand(explicit)]
    other = load_spec(write_spec(NOISE_SWEEP + "[controller]\nkp_z = 0.65\n", "other"))
    assert not {r.run_id for r in expand(plain)} & {r.run_id for r in expand(other)}


@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3)), min_size=1, max_size=6))
@settings(max_examples=examples(30), suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_an_expansion_asked_for_growing_limits_gives_what_expand_gives(tiny_spec, looks):
    """The [stopping] rounds keep one Expansion and ask it for more replicates at every look (or
    fewer, for a case that closed): each answer must be expand's with those limits, run for run."""
    spec = load_spec(tiny_spec(replicates=4))
    ids = [c.case_id for c in cases(spec)]
    runs = Expansion(spec)
    for a, b in looks:
        limits = {ids[0]: a, ids[1]: b, ids[2]: a + b}
        assert runs.within(limits) == list(expand(spec, limits))
