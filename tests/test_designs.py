"""Beyond crude Monte Carlo: samplers, the copula, tolerance bounds, sensitivity, stopping, failure drivers.

Each against an independent computation: scipy's binomial, the strata of an
LHS, the correlation of normal scores, SALib on the Ishigami function, exact
one-sided binomial bounds, scipy's two-sample KS test.
"""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis.stats.failed_vs_passed import by_quintile, failure_drivers, holm
from pipeline.inference.intervals import success_lower_bound, tolerance_bound
from analysis.stats.sensitivity import sobol_indices
from conftest import assert_refused, assert_resumes_to, sorted_rows
from pipeline.cli import main
from pipeline.commands.run import run_study
from pipeline.commands.status import store_status
from pipeline.expand.cases import cases, expand
from pipeline.expand.stopping import case_states
from pipeline.spec import load_spec
from pipeline.store.store import Store

QUIET = {"quiet": True, "say": lambda s: None}
HEAD = '[study]\nname = "d"\nseed = 7\n'
DISPERSED = """
[dispersions]
mass_scale = { dist = "uniform", low = 0.8, high = 1.2 }
inertia_scale = { dist = "truncnorm", mean = 1.0, std = 0.1, low = 0.7, high = 1.3, per_axis = true }
"""


def test_tolerance_bound_is_the_order_statistic_of_scipy_binomial():
    rng = np.random.default_rng(2)
    for n in (59, 60, 93, 100, 250, 1000):
        x = rng.normal(size=n)
        # the smallest k with P(at most k - 1 of n values below the 95% quantile) >= 0.95
        k = next(k for k in range(1, n + 1) if stats.binom.cdf(k - 1, n, 0.95) >= 0.95)
        assert tolerance_bound(x) == np.sort(x)[k - 1], n
    assert math.isnan(tolerance_bound(np.arange(58.0)))  # below 59 runs no order statistic suffices
    assert tolerance_bound(np.arange(59.0)) == 58.0  # 1 - 0.95^59 = 0.9515: the maximum


def test_tolerance_bound_covers_95_percent_with_its_exact_confidence():
    rng = np.random.default_rng(5)
    truth, n = stats.norm.ppf(0.95), 120
    k = next(k for k in range(1, n + 1) if stats.binom.cdf(k - 1, n, 0.95) >= 0.95)
    confidence = stats.binom.cdf(k - 1, n, 0.95)  # the order statistic's own, at least 0.95
    hits = np.mean([tolerance_bound(rng.normal(size=n)) >= truth for _ in range(4000)])
    assert confidence >= 0.95 and hits == pytest.approx(confidence, abs=0.01)


NARROW = DISPERSED.replace("low = 0.7, high = 1.3", "low = 0.9, high = 1.1")  # never an impossible inertia


def draws(write_spec, sampler: str, replicates: int, extra: str = "") -> np.ndarray:
    spec = load_spec(write_spec(HEAD + f'replicates = {replicates}\nsampler = "{sampler}"\n'
                                + "[noise]\nsnr_db = 60.0\n" + NARROW + extra))
    return np.array([[r.params.mass_scale, *r.params.inertia_scale] for r in expand(spec)])


def test_an_lhs_design_puts_one_point_in_each_stratum_of_each_parameter(write_spec):
    x = draws(write_spec, "lhs", 50)
    u = np.column_stack([(x[:, 0] - 0.8) / 0.4,
                         *(stats.truncnorm(-1, 1, loc=1.0, scale=0.1).cdf(x[:, i]) for i in (1, 2, 3))])
    for col in u.T:
        assert sorted(np.floor(col * 50).astype(int)) == list(range(50))


def test_sobol_and_lhs_are_seeded_by_the_study_and_differ_from_random(write_spec):
    a, b = draws(write_spec, "sobol", 32), draws(write_spec, "sobol", 32)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, draws(write_spec, "random", 32))
    assert not np.array_equal(a, draws(write_spec, "lhs", 32))
    # replicate r of every case takes point r: the draws repeat across cases (common random numbers)
    spec = load_spec(write_spec(HEAD + 'replicates = 8\nsampler = "sobol"\n[noise]\nsnr_db = 60.0\n'
                                '[sweep]\ncontroller = ["linear", "geometric"]\n' + DISPERSED))
    runs = list(expand(spec))
    assert [r.params.mass_scale for r in runs[:8]] == [r.params.mass_scale for r in runs[8:]]


def test_a_sobol_design_of_a_non_power_of_two_warns(write_spec, capsys):
    spec = write_spec(HEAD + 'replicates = 48\nsampler = "sobol"\n[noise]\nsnr_db = 60.0\n' + DISPERSED)
    assert main(["expand", str(spec)]) == 0
    assert "study.replicates = 48 is not a power of two" in capsys.readouterr().out


@pytest.mark.parametrize("rho", [-0.5, 0.6])
def test_a_copula_of_rho_gives_normal_scores_with_that_correlation(write_spec, rho):
    x = draws(write_spec, "random", 3000, f'[[correlation]]\nparams = ["mass_scale", "inertia_scale"]\nrho = {rho}\n')
    z_mass = stats.norm.ppf((x[:, 0] - 0.8) / 0.4)
    z_axes = stats.norm.ppf(stats.truncnorm(-1, 1, loc=1.0, scale=0.1).cdf(x[:, 1:]))
    for i in range(3):  # every axis with the mass; the axes stay independent of each other
        assert np.corrcoef(z_mass, z_axes[:, i])[0, 1] == pytest.approx(rho, abs=0.04)
    assert abs(np.corrcoef(z_axes[:, 0], z_axes[:, 1])[0, 1] - rho * rho) < 0.05
    # the marginals are untouched: mass still uniform on [0.8, 1.2]
    assert stats.kstest((x[:, 0] - 0.8) / 0.4, "uniform").pvalue > 0.001


def ishigami(x: np.ndarray, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def test_sobol_indices_of_the_ishigami_function_hold_the_known_values():
    from SALib.sample import sobol

    problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[0.0, 1.0]] * 3}
    u = sobol.sample(problem, 1024, calc_second_order=False, seed=3)
    runs = pd.DataFrame({"replicate": np.arange(len(u)), "mse_z": ishigami(-np.pi + 2 * np.pi * u)})
    t = sobol_indices(runs, [], ["x1", "x2", "x3"], len(u), seed=1, metrics=("mse_z",)).set_index("parameter")
    truth = {"x1": (0.3139, 0.5576), "x2": (0.4424, 0.4424), "x3": (0.0, 0.2437)}  # a = 7, b = 0.1
    for p, (s1, st) in truth.items():
        assert abs(t.loc[p, "S1"] - s1) <= t.loc[p, "S1_conf"] + 0.01, p
        assert abs(t.loc[p, "ST"] - st) <= t.loc[p, "ST_conf"] + 0.01, p


def test_a_sensitivity_study_runs_its_saltelli_design_and_analyzes(write_spec, tmp_path):
    spec = write_spec(HEAD + "[simulation]\nduration_s = 2.0\n[noise]\nsnr_db = 60.0\n"
                      '[dispersions]\nmass_scale = { dist = "uniform", low = 0.8, high = 1.2 }\n'
                      'kp_z = { dist = "uniform", low = 0.4, high = 0.9 }\n'
                      '[sensitivity]\nmethod = "sobol"\nn = 32\n')
    assert load_spec(spec).replicates == 32 * (2 + 2)
    run_study(spec, tmp_path / "s", **QUIET)
    rows = pd.read_parquet(tmp_path / "s" / "runs")
    assert rows["seed"].nunique() == 1 and len(rows) == 128  # the noise held fixed over the design
    assert main(["analyze", str(tmp_path / "s"), "--jobs", "1"]) == 0
    t = pd.read_csv(tmp_path / "s" / "analysis" / "sensitivity.csv")
    assert {"parameter", "metric", "S1", "S1_conf", "ST", "ST_conf"} <= set(t.columns)
    # Saltelli rows are chosen points, no random sample: no drivers, no i.i.d. intervals
    assert pd.read_csv(tmp_path / "s" / "analysis" / "failure_drivers.csv").empty
    summ = pd.read_csv(tmp_path / "s" / "analysis" / "summary.csv").iloc[0]
    assert not summ["random"] and math.isnan(summ["p_fail_lo"]) and math.isnan(summ["mse_z_mean_lo"])
    z = t[t["metric"] == "mse_z"].set_index("parameter")
    assert z.loc["mass_scale", "ST"] > 0.5 > z.loc["kp_z", "S1"]  # the mass offset drives MSE z


def stopping_spec(write_spec, body: str, extra: str = "") -> object:
    return write_spec(HEAD + "[simulation]\nduration_s = 1.0\n[noise]\nsnr_db = 30.0\n"
                      '[sweep]\ncontroller = ["linear", "weighted_geometric"]\n'
                      '[dispersions]\nmass_scale = { dist = "uniform", low = 0.8, high = 1.2 }\n'
                      f"[stopping]\n{body}\n{extra}")


def synthetic(n: int, fail_every: int = 0, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    return pd.DataFrame({"replicate": np.arange(n), "status": "ok", "mse_z": rng.normal(0.1, 0.01, n),
                         "max_tilt_deg": 10.0,
                         "mse_x": 0.1, "mse_y": 0.1, "sat_frac": 0.0, "fuel_kg": 1.0, "max_err_m": 1.0,
                         "final_err_m": 1.0, "osc_tilt_deg": 0.0}).assign(
        status=lambda d: np.where((d["replicate"] % fail_every == 0) if fail_every else False, "diverged", "ok"))


def test_stopping_judges_boundaries_on_the_first_replicates_only(write_spec):
    spec = load_spec(stopping_spec(write_spec, "batch = 50\nmax_replicates = 1000\n"
                                   "claim = { reliability = 0.99, confidence = 0.95 }"))
    case_id = cases(spec)[0].case_id
    rows = synthetic(380).assign(case_id=case_id).sample(frac=1.0, random_state=1)
    s = case_states(spec, rows)[case_id]
    # no failure: one look would show 99% at 95% once 0.99^n <= 0.05 (n = 299); the sequential
    # design spends ln(1 + k) / ln(1 + 20) of 0.05 by look k, so 0.99^n <= 0.05 ln 8 / ln 21 = 0.0342
    # first at look 7 (n = 350; 0.99^300 = 0.049 is too much at look 6, which has 0.0294)
    assert success_lower_bound(0, 299, 0.95) >= 0.99 > success_lower_bound(0, 298, 0.95)
    assert 0.99 ** 300 > 0.05 * math.log(7) / math.log(21) and 0.99 ** 350 <= 0.05 * math.log(8) / math.log(21)
    assert (s.closed, s.judged, s.why, s.claim) == (True, 350, "targets met", "shown")
    # a gap in the first replicates holds the judgement back, whatever else is stored
    gap = rows[rows["replicate"] != 120]
    s = case_states(spec, gap)[case_id]
    assert (s.closed, s.judged, s.next_limit) == (False, 100, 150)
    # one failure in twenty: 99% refuted once P(that many failures | 1%) is within the spending
    # (3 of 50 is not: binom.sf(2, 50, 0.01) = 0.014 > 0.05 ln 2 / ln 21; 5 of 100 is)
    assert stats.binom.sf(2, 50, 0.01) > 0.05 * math.log(2) / math.log(21)
    s = case_states(spec, synthetic(400, fail_every=20).assign(case_id=case_id))[case_id]
    assert (s.closed, s.claim, s.failures) == (True, "refuted", 5) and s.judged == 100


def test_a_stopping_study_is_the_same_at_any_jobs_and_closes_cases_apart(write_spec, tmp_path, capsys):
    spec = stopping_spec(write_spec, "batch = 10\nmax_replicates = 60\nmean_halfwidth = { mse_z = 0.004 }",
                         "[requirements]\nmse_z_max = 1.0\n")
    run_study(spec, tmp_path / "one", jobs=1, **QUIET)
    run_study(spec, tmp_path / "two", jobs=2, **QUIET)
    pd.testing.assert_frame_equal(sorted_rows(tmp_path / "one"), sorted_rows(tmp_path / "two"))
    rows = sorted_rows(tmp_path / "one")
    n = rows.groupby("controller")["replicate"].agg(["count", "max"])
    assert (n["count"] == n["max"] + 1).all() and (n["count"] % 10 == 0).all()
    out = []
    store_status(tmp_path / "one", say=out.append)
    assert sum("closed (" in line for line in out) == 2 and any("mse_z half-width" in line for line in out)
    assert main(["run", str(spec), "--store", str(tmp_path / "one"), "--quiet"]) == 0
    assert "all 2 cases closed" in capsys.readouterr().out


def test_failure_drivers_are_scipy_ks_tests_between_failed_and_passed_runs():
    rng = np.random.default_rng(4)
    mass = rng.uniform(0.8, 1.2, 400)
    kp = rng.uniform(0.5, 0.8, 400)
    runs = pd.DataFrame({"controller": "linear", "status": "ok", "mass_scale": mass, "kp_z": kp,
                         "mse_z": (mass - 1.0) ** 2 * 20 + rng.normal(0, 0.05, 400)})
    req = {"mse_z_max": 0.5}
    d = failure_drivers(runs, ["controller"], ["kp_z", "mass_scale"], req)
    assert list(d["parameter"]) == ["mass_scale", "kp_z"]  # the strongest first
    failed = runs["mse_z"] > 0.5
    ks = stats.ks_2samp(runs.loc[failed, "mass_scale"], runs.loc[~failed, "mass_scale"])
    top = d.iloc[0]
    assert (top["ks_stat"], top["p_value"]) == (ks.statistic, ks.pvalue)
    assert (top["n_fail"], top["n_pass"]) == (failed.sum(), (~failed).sum())
    q = by_quintile(runs, "mass_scale", req)
    assert len(q) == 5 and q["n"].sum() == 400
    assert q["p_fail"].iloc[0] > q["p_fail"].iloc[2] < q["p_fail"].iloc[4]  # both tails of the mass fail
    # Holm over the case's two tests: the smaller p doubled, the larger kept (never below it)
    p_small, p_large = sorted(d["p_value"])
    assert sorted(d["p_holm"]) == [min(1.0, 2 * p_small), min(1.0, max(2 * p_small, p_large))]


def test_holm_adjusts_each_p_value_by_its_rank_and_keeps_the_order():
    p = np.array([0.01, 0.04, 0.03, 0.005, 0.5])
    # by hand: ranks 0.005 (x5), 0.01 (x4), 0.03 (x3), 0.04 (x2), 0.5 (x1); running maximum, capped at 1
    expect = [0.04, 0.09, 0.09, 0.025, 0.5]
    np.testing.assert_allclose(holm(p), expect)
    rng = np.random.default_rng(0)
    for _ in range(200):  # the step-down definition, brute force
        q = rng.uniform(0, 0.2, rng.integers(1, 8))
        srt = np.sort(q)
        ref = [max(min(1.0, (len(q) - j) * srt[j]) for j in range(int(np.searchsorted(srt, v, "right"))))
               for v in q]
        np.testing.assert_allclose(holm(q), ref)


def test_a_driver_correlated_with_another_says_so():
    rng = np.random.default_rng(1)
    mass = rng.uniform(0.8, 1.2, 300)
    runs = pd.DataFrame({"controller": "linear", "status": "ok", "mass_scale": mass,
                         "kp_z": mass + rng.normal(0, 0.01, 300), "mse_z": (mass - 1.0) ** 2 * 20})
    d = failure_drivers(runs, ["controller"], ["mass_scale", "kp_z"], {"mse_z_max": 0.5},
                        {"kp_z": ["mass_scale"], "mass_scale": ["kp_z"]}).set_index("parameter")
    assert d.loc["kp_z", "p_holm"] < 1e-6 and "correlated with mass_scale" in d.loc["kp_z", "note"]


BAD = [
    (HEAD + 'replicates = 2\nsampler = "halton"\n', "study.sampler", "lhs"),
    (HEAD + '[stopping]\nbatch = 0\nmax_replicates = 100\np_fail_halfwidth = 0.02\n', "stopping.batch", ">= 1"),
    (HEAD + '[stopping]\nbatch = 10\nmax_replicates = 100\nmean_halfwidth = { mse_q = 0.1 }\n',
     "stopping.mean_halfwidth.mse_q", "mse_z"),
    (HEAD + '[stopping]\nbatch = 10\nmax_replicates = 100\n', "stopping", "target"),
    (HEAD + '[stopping]\nbatch = 10\nmax_replicates = 100\nclaim = { reliability = 1.2, confidence = 0.9 }\n',
     "stopping.claim.reliability", "(0, 1)"),
    (HEAD + '[stopping]\nbatch = 10\nmax_replicates = 100\nclaim = { reliability = 0.9, confidence = 0.4 }\n',
     "stopping.claim.confidence", "above 0.5"),
    (HEAD + 'replicates = 5\n[stopping]\nbatch = 10\nmax_replicates = 100\np_fail_halfwidth = 0.1\n',
     "study.replicates", "design decides"),
    (HEAD + DISPERSED + '[sensitivity]\nn = -4\n', "sensitivity.n", ">= 1"),
    (HEAD + DISPERSED + '[sensitivity]\nn = 2.5\n', "sensitivity.n", "whole number"),
    (HEAD + '[sensitivity]\nn = 16\n', "sensitivity", "needs [dispersions]"),
    (HEAD + DISPERSED + '[sensitivity]\nn = 16\n[stopping]\nbatch = 10\nmax_replicates = 100\np_fail_halfwidth = 0.1\n',
     "sensitivity", "second design"),
    (HEAD + 'sampler = "lhs"\n' + DISPERSED + '[sensitivity]\nn = 16\n', "study.sampler", "second design"),
    (HEAD + 'sampler = "lhs"\n' + DISPERSED + '[stopping]\nbatch = 10\nmax_replicates = 100\np_fail_halfwidth = 0.1\n',
     "study.sampler", "cannot go with [stopping]"),
    (HEAD + 'sampler = "sobol"\n' + DISPERSED + '[stopping]\nbatch = 16\nmax_replicates = 128\nclaim = '
     '{ reliability = 0.9, confidence = 0.9 }\n', "study.sampler", "only part of its design"),
    (HEAD + DISPERSED + '[worst_case]\nmaximize = "mse_z"\nminimize = "mse_x"\nbudget = 20\n',
     "worst_case.minimize", "one goal"),
    (HEAD + DISPERSED + '[sensitivity]\nn = 16\n', "dispersions", "impossible vehicle"),
    (HEAD + NARROW + '[sensitivity]\nn = 16\n[[correlation]]\nparams = ["mass_scale", "inertia_scale"]\nrho = 0.6\n',
     "correlation", "independent inputs"),
    (HEAD + 'replicates = 4\n' + DISPERSED + '[[correlation]]\nparams = ["mass_scale", "kp_z"]\nrho = 0.3\n',
     "correlation[0].params", "'kp_z' is not dispersed"),
    (HEAD + 'replicates = 4\n' + DISPERSED + '[[correlation]]\nparams = ["mass_scale", "inertia_scale"]\nrho = 1.0\n',
     "correlation[0].rho", "(-1, 1)"),
    (HEAD + 'replicates = 4\n' + DISPERSED + 'kp_z = { dist = "normal", mean = 0.64, std = 0.01 }\n'
     'kd_z = { dist = "normal", mean = 1.44, std = 0.01 }\n'
     '[[correlation]]\nparams = ["mass_scale", "kd_z"]\nrho = 0.9\n'
     '[[correlation]]\nparams = ["mass_scale", "kp_z"]\nrho = 0.9\n'
     '[[correlation]]\nparams = ["kd_z", "kp_z"]\nrho = -0.9\n', "correlation", "not positive definite"),
]


@pytest.mark.parametrize("text,key,allowed", BAD, ids=[b[1] for b in BAD])
def test_a_bad_design_exits_2_naming_the_key_and_writes_nothing(tmp_path, monkeypatch, text, key, allowed):
    monkeypatch.chdir(tmp_path)
    assert_refused(tmp_path, text, key, allowed)


def test_stopping_csv_and_summary_give_the_designs_exact_figures_and_one_experiment_no_interval(write_spec,
                                                                                                 tmp_path):
    """Every run fails a requirement: the noisy case's claim is refuted at its first look (10 of
    10 failed: Clopper-Pearson's interval then), the noise-free case is one failed experiment."""
    from pipeline.inference.sequential import claim_design, operating

    spec = write_spec(HEAD + "[simulation]\nduration_s = 1.0\n[sweep]\nsnr_db = [inf, 30.0]\n"
                      "[requirements]\nmse_z_max = 1e-12\n"
                      "[stopping]\nbatch = 10\nmax_replicates = 60\nclaim = { reliability = 0.8, confidence = 0.95 }\n")
    run_study(spec, tmp_path / "s", **QUIET)
    assert main(["analyze", str(tmp_path / "s"), "--jobs", "1"]) == 0
    st = pd.read_csv(tmp_path / "s" / "analysis" / "stopping.csv").set_index("snr_db")
    summ = pd.read_csv(tmp_path / "s" / "analysis" / "summary.csv").set_index("snr_db")
    noisy, quiet = st.loc[30.0], st.loc[math.inf]
    oc = operating(claim_design(10, 60, 0.8, 0.95), 0.2)
    assert (noisy["claim"], noisy["replicates"], noisy["failures"]) == ("refuted", 10, 10)
    assert (noisy["error_rate"], noisy["refute_error_rate"], noisy["expected_runs"]) == pytest.approx(
        (oc.p_lower, oc.p_upper, oc.expected_runs))
    assert (noisy["p_fail_lo"], noisy["p_fail_hi"]) == pytest.approx((0.025 ** 0.1, 1.0))
    assert (summ.loc[30.0, "p_fail_lo"], summ.loc[30.0, "p_fail_hi"]) == (noisy["p_fail_lo"], noisy["p_fail_hi"])
    assert "exact for the sequential design" in summ.loc[30.0, "interval_note"]
    assert (quiet["failures"], quiet["p_fail"]) == (1, 1.0) and math.isnan(quiet["p_fail_lo"])
    assert not summ.loc[math.inf, "random"] and math.isnan(summ.loc[math.inf, "p_fail_lo"])


def test_a_claim_no_look_can_show_is_said_before_it_runs(write_spec, tmp_path):
    from pipeline.expand.draws import design_warnings

    spec = load_spec(stopping_spec(write_spec, "batch = 10\nmax_replicates = 100\n"
                                   "claim = { reliability = 0.999, confidence = 0.95 }"))
    assert any("cannot be shown within max_replicates = 100" in w for w in design_warnings(spec))


def test_a_killed_stopping_study_resumes_the_same_sequence(write_spec, tmp_path):
    spec = stopping_spec(write_spec, "batch = 40\nmax_replicates = 400\nmean_halfwidth = { mse_z = 0.0004 }",
                         "[requirements]\nmse_z_max = 1.0\n")
    run_study(spec, tmp_path / "clean", **QUIET)
    store = Store(tmp_path / "killed")
    assert_resumes_to(spec, store, tmp_path / "clean", 2)  # a round or two stored


def test_run_status_and_analyze_judge_a_stopping_study_by_every_requirement(write_spec, tmp_path):
    """Two-second runs tilt about 20 deg as they start (> a 5 deg requirement beside the default
    mse_z one): every run fails, so a 90% claim is refuted at once, by run, status and analyze alike."""
    spec = write_spec(HEAD + "[simulation]\nduration_s = 2.0\n[noise]\nsnr_db = 60.0\n"
                      '[dispersions]\nmass_scale = { dist = "uniform", low = 0.9, high = 1.1 }\n'
                      "[requirements]\nmax_tilt_deg_max = 5.0\n"
                      "[stopping]\nbatch = 10\nmax_replicates = 100\nclaim = { reliability = 0.9, confidence = 0.9 }\n")
    run_study(spec, tmp_path / "s", **QUIET)
    out = []
    store_status(tmp_path / "s", say=out.append)
    assert any("10 replicates judged" in line and "claim refuted" in line for line in out), out
    assert main(["analyze", str(tmp_path / "s"), "--jobs", "1"]) == 0
    st = pd.read_csv(tmp_path / "s" / "analysis" / "stopping.csv").iloc[0]
    assert (st["replicates"], st["claim"]) == (10, "refuted")
    assert pd.read_csv(tmp_path / "s" / "analysis" / "summary.csv")["n"].sum() == 10


def test_sobol_indices_need_two_columns_and_a_vector_takes_one_correlation(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert_refused(tmp_path, HEAD + '[dispersions]\nmass_scale = { dist = "uniform", low = 0.9, high = 1.1 }\n'
                   "[sensitivity]\nn = 16\n", "sensitivity", "two dispersed columns")
    (tmp_path / "bad.toml").unlink()
    assert_refused(tmp_path, HEAD + "replicates = 4\n" + NARROW + 'kp_z = { dist = "normal", mean = 0.64, std = 0.01 }\n'
                   '[[correlation]]\nparams = ["mass_scale", "inertia_scale"]\nrho = 0.3\n'
                   '[[correlation]]\nparams = ["kp_z", "inertia_scale"]\nrho = 0.3\n',
                   "correlation[1].params", "correlated already")


def test_the_success_run_size_is_the_least_n_whose_zero_failure_bound_reaches_the_reliability() -> None:
    """zero_failure_runs: the least n with r^n <= 1 - c, so that 0 failures in n bound success
    above r (scipy's exact one-sided binomial) and 0 in n - 1 do not; the published success-run
    sizes (59 for 95/95, 299 for 99/95, 22 for 90/90)."""
    from pipeline.inference.intervals import zero_failure_runs

    for r, c in [(0.9, 0.9), (0.95, 0.95), (0.99, 0.95), (0.999, 0.95), (0.9973, 0.90), (0.99, 0.5),
                 (0.9999, 0.999), (0.8, 0.99), (0.5, 0.75)]:
        n = zero_failure_runs(r, c)
        assert r ** n <= 1 - c < r ** (n - 1), (r, c, n)
        assert success_lower_bound(0, n, c) >= r - 1e-12 and r > success_lower_bound(0, n - 1, c), (r, c)
    assert [zero_failure_runs(*rc) for rc in [(0.95, 0.95), (0.99, 0.95), (0.9, 0.9), (0.999, 0.95),
                                             (0.9973, 0.90), (0.5, 0.75)]] == [59, 299, 22, 2995, 852, 2]
    with pytest.raises(ValueError, match="reliability and confidence"):
        zero_failure_runs(1.0, 0.95)


def test_order_ranks_give_wilks_published_sample_sizes_and_an_empty_bound_below_them() -> None:
    """The 95/95 upper bound is the largest of 59 runs, the second largest of 93, the third of 124,
    the fourth of 153 (Wilks' table); fewer runs give NaN, never an error (as small cases must)."""
    from pipeline.inference.intervals import upper_order_rank

    for order, size in enumerate([59, 93, 124, 153]):
        assert upper_order_rank(size, 0.95, 0.95) == size - 1 - order
        assert upper_order_rank(size - 1, 0.95, 0.95) > size - 2 - order
    for n in range(0, 59):
        assert math.isnan(tolerance_bound(np.arange(float(n)))), n
    assert math.isnan(tolerance_bound(np.array([1.0, math.inf, math.nan])))
