"""Rare events and worst cases: subset simulation and importance sampling against a closed form
and crude Monte Carlo, determinism at any worker count and after a kill, and a worst-case search
that finds the vertex.

The analytic case: hovering with a PD law, a mass scale s settles exactly g |s - 1| / Kp_z from
the target (tests/test_simulate.py), so with s ~ N(1, sigma) the failure final_err_m > c has
probability 2 Q(c Kp_z / (g sigma)); so has it with s ~ N(1, sigma) truncated to s >= 1, whose
failure set is the one tail that importance sampling around one design point covers.
"""

import math

import pandas as pd
import pytest
from scipy import stats

from analysis.design_tables import adaptive_tables
from analysis.stored import load
from conftest import assert_refused, assert_resumes_to, cli, sorted_rows
from pipeline.cli import main
from pipeline.commands.run import run_study
from pipeline.spec.load import load_spec
from pipeline.store.store import Store

QUIET = {"quiet": True, "say": lambda s: None}
G, KP_Z, SIGMA = 3.711, 0.64, 0.05
HOVER = f"""
[study]
name = "rare"
seed = {{seed}}
[simulation]
duration_s = 10.0
dynamics_hz = 100
[trajectory]
kind = "hover"
[controller]
kind = "linear"
[dispersions]
mass_scale = {{{{ dist = "normal", mean = 1.0, std = {SIGMA} }}}}
"""  # settled: the vertical loop's slowest mode, e^(-0.72 t), leaves 7e-4 of the offset at 10 s


def threshold(p: float) -> float:
    """The final error c with P(final_err_m > c) = p."""
    return stats.norm.isf(p / 2) * SIGMA * G / KP_Z


def rare_spec(write_spec, p: float, n: int = 500, seed: int = 1, name: str = "rare", replications: int = 3):
    return write_spec(HOVER.format(seed=seed) + f'[rare_event]\nmethod = "subset"\nfailure = "final_err_m > '
                      f'{threshold(p):.6f}"\nsamples_per_level = {n}\np0 = 0.1\nmax_levels = 8\n'
                      f'replications = {replications}\n', name)


def analyzed(store) -> pd.Series:
    """The rare_event.csv row that `pipeline analyze` writes."""
    assert main(["analyze", str(store), "--jobs", "1"]) == 0
    return pd.read_csv(store / "analysis" / "rare_event.csv").iloc[0]


def design_points(e: pd.Series) -> list[float]:
    """The mass scale of each design point a rare_event row names ("mass_scale=1.189 (beta 3.58); ...")."""
    return [float(p.split()[0].split("=")[1]) for p in e["design_point"].split("; ")]


def estimate(store) -> pd.Series:
    """The same row from the design's table alone (analyze's margins, of every run, are not needed)."""
    return adaptive_tables(load_spec(store / "study.toml"), load(store))["rare_event"].iloc[0]


def test_subset_simulation_finds_a_1e_4_tail_within_a_factor_2_in_three_replications_of_five_levels(write_spec,
                                                                                                    tmp_path):
    run_study(rare_spec(write_spec, 1e-4), tmp_path / "s", **QUIET)
    e = estimate(tmp_path / "s")
    assert 0.5e-4 <= e["p_fail"] <= 2e-4
    assert e["ci_lo"] <= 1e-4 <= e["ci_hi"] and e["n_independent"] == 3
    assert e["n_runs"] <= 3 * 500 * 5 and e["levels"] >= 4
    rows = pd.read_parquet(tmp_path / "s" / "runs")
    assert len(rows) == e["n_runs"] and sorted(rows["level"].unique()) == list(range(e["levels"]))
    assert rows["seed"].nunique() == len(rows)  # each run its own noise seed
    # replication j's runs are replicates j x 500 x 9 onwards (samples_per_level x (max_levels + 1))
    assert sorted((rows["replicate"] // (500 * 9)).unique()) == [0, 1, 2]


def test_subset_simulation_agrees_with_crude_monte_carlo_at_5_percent(write_spec, tmp_path):
    run_study(rare_spec(write_spec, 0.05, n=500, replications=2), tmp_path / "subset", **QUIET)
    e = analyzed(tmp_path / "subset")
    crude = write_spec(HOVER.format(seed=3).replace('[study]\nname = "rare"', '[study]\nname = "crude"\nreplicates = 2000')
                       + f"[requirements]\nfinal_err_m_max = {threshold(0.05):.6f}\n", "crude")
    run_study(crude, tmp_path / "crude", **QUIET)
    assert main(["analyze", str(tmp_path / "crude"), "--jobs", "1"]) == 0
    mc = pd.read_csv(tmp_path / "crude" / "analysis" / "summary.csv").iloc[0]
    assert max(e["ci_lo"], mc["p_fail_lo"]) <= min(e["ci_hi"], mc["p_fail_hi"])  # the intervals overlap
    for lo, hi in ((e["ci_lo"], e["ci_hi"]), (mc["p_fail_lo"], mc["p_fail_hi"])):
        assert lo <= 0.05 <= hi


def test_the_same_estimate_at_any_jobs_and_after_a_kill(write_spec, tmp_path):
    spec = rare_spec(write_spec, 1e-3, n=500, seed=5, replications=2)
    run_study(spec, tmp_path / "one", jobs=1, **QUIET)
    run_study(spec, tmp_path / "two", jobs=2, **QUIET)
    pd.testing.assert_frame_equal(sorted_rows(tmp_path / "one"), sorted_rows(tmp_path / "two"))
    store = Store(tmp_path / "killed")
    assert_resumes_to(spec, store, tmp_path / "one", 3)  # a level or so stored
    assert estimate(store.root)["p_fail"] == estimate(tmp_path / "one")["p_fail"]


ONE_SIDED = HOVER.replace('{{{{ dist = "normal", mean = 1.0, std = {SIGMA} }}}}'.format(SIGMA=SIGMA),
                         f'{{{{ dist = "truncnorm", mean = 1.0, std = {SIGMA}, low = 1.0, high = 1.5 }}}}\n'
                         'inertia_scale = {{ dist = "uniform", low = 0.9, high = 1.1 }}')


def importance_spec(write_spec, p: float, samples: int = 1000, budget: int = 100, seed: int = 2):
    return write_spec(ONE_SIDED.format(seed=seed) + f'[rare_event]\nmethod = "importance"\nfailure = '
                      f'"final_err_m > {threshold(p):.6f}"\nsamples = {samples}\nsearch_budget = {budget}\n', "is")


@pytest.mark.parametrize("p", [1e-5, 0.05])
def test_importance_sampling_finds_a_one_sided_tail_with_its_interval_holding_the_truth(write_spec, tmp_path, p):
    run_study(importance_spec(write_spec, p), tmp_path / "s", **QUIET)
    e = estimate(tmp_path / "s")
    assert e["method"] == "importance" and 0.5 * p <= e["p_fail"] <= 2 * p
    assert e["ci_lo"] <= p <= e["ci_hi"] and e["cov"] < 0.1
    # the design point: the tail's edge, s - 1 = c Kp_z / g (beta standard deviations of the
    # truncated normal's own standard space); the inertia has no say in a settled hover
    assert design_points(e)[0] == pytest.approx(1 + threshold(p) * KP_Z / G, abs=2e-3)
    assert e["beta"] == pytest.approx(stats.norm.isf(p), abs=0.02)
    rows = pd.read_parquet(tmp_path / "s" / "runs")
    search, samples = rows[rows["level"] == 0], rows[rows["level"] == 1]
    assert len(rows) == e["n_runs"] and len(search) <= 100 and len(samples) == 1000
    assert search["seed"].nunique() == 1 and samples["seed"].nunique() == 1000  # noise fixed, then each its own


def test_importance_sampling_is_the_same_at_any_jobs_and_after_a_kill(write_spec, tmp_path):
    spec = importance_spec(write_spec, 1e-3, samples=100, budget=100, seed=6)
    run_study(spec, tmp_path / "one", jobs=1, **QUIET)
    run_study(spec, tmp_path / "two", jobs=2, **QUIET)
    pd.testing.assert_frame_equal(sorted_rows(tmp_path / "one"), sorted_rows(tmp_path / "two"))
    one = estimate(tmp_path / "one")
    assert one["p_fail"] == estimate(tmp_path / "two")["p_fail"] and 0.5e-3 <= one["p_fail"] <= 2e-3
    store = Store(tmp_path / "killed")
    assert_resumes_to(spec, store, tmp_path / "one", 20)  # in the middle of the design point search


UNEQUAL = HOVER.replace("mean = 1.0,", "mean = 1.01,")  # mass scale N(1.01, 0.05): heavy fails more than light


def unequal_sides(c: float) -> tuple[float, float]:
    """P(too heavy) and P(too light) for final_err_m > c: s > 1 + c Kp_z / g or s < 1 - c Kp_z / g."""
    edge = c * KP_Z / G
    return stats.norm.sf((edge - 0.01) / SIGMA), stats.norm.sf((edge + 0.01) / SIGMA)


def test_importance_sampling_sees_both_unequal_sides_and_its_interval_holds_the_truth(write_spec, tmp_path):
    """Too heavy (1.7e-4) and too light (3.3e-5): one design point would cover the heavier side,
    whose probability alone lies below the interval."""
    c = 1.0982
    heavy, light = unequal_sides(c)
    spec = write_spec(UNEQUAL.format(seed=3) + f'[rare_event]\nmethod = "importance"\nfailure = "final_err_m > {c}"\n'
                      "samples = 1000\nsearch_budget = 100\n", "unequal")
    run_study(spec, tmp_path / "s", **QUIET)
    e = estimate(tmp_path / "s")
    assert e["ci_lo"] <= heavy + light <= e["ci_hi"] and heavy < e["ci_lo"], (e["ci_lo"], heavy + light, e["ci_hi"])
    assert design_points(e) == pytest.approx([1 + c * KP_Z / G, 1 - c * KP_Z / G], abs=2e-3)  # heavy first: the nearer
    assert e["n_independent"] == 1000 and e["note"] == ""


def test_a_design_point_search_out_of_budget_gives_no_estimate_and_says_so(write_spec, tmp_path):
    run_study(importance_spec(write_spec, 1e-3, samples=100, budget=10), tmp_path / "s", **QUIET)
    e = estimate(tmp_path / "s")
    assert math.isnan(e["p_fail"]) and "did not reach the failure set's edge in search_budget = 10" in e["note"]
    assert len(pd.read_parquet(tmp_path / "s" / "runs")) <= 10  # the search's runs, no samples


def test_a_last_level_whose_runs_all_fail_has_reached_the_failure_set(write_spec, tmp_path):
    """A replication whose last intermediate threshold falls a hair short of c (seed 93 makes one:
    its third, at 20 s) and whose next level has at least p0 N of its runs beyond c has reached the
    failure set: its last threshold is c and the study has its estimate, not the note of one whose
    levels stalled. The branch is read from the stored rows (a replication's runs are consecutive
    replicates, its levels counting up from 0), so that a seed that stopped reaching it fails here,
    not in an assertion on its path."""
    c = 1.14870877  # P(final_err_m > c) = 1e-4 with s ~ N(1.01, 0.05)
    spec = write_spec(UNEQUAL.format(seed=93).replace("duration_s = 10.0", "duration_s = 20.0")  # its path at 20 s
                      + f'[rare_event]\nfailure = "final_err_m > {c}"\nsamples_per_level = 300\np0 = 0.1\n'
                      "max_levels = 8\nreplications = 3\n", "last")
    run_study(spec, tmp_path / "s", **QUIET)
    e = estimate(tmp_path / "s")
    thresholds = [[float(t) for t in rep.split()] for rep in e["thresholds"].split(" | ")]
    rows = pd.read_parquet(tmp_path / "s" / "runs").sort_values("replicate")
    levels = [g["level"] for _, g in rows.groupby((rows["level"].diff() < 0).cumsum())]
    assert len(levels) == len(thresholds) == 3
    hair = [j for j, t in enumerate(thresholds) if len(t) > 1 and c * (1 - 1e-3) < t[-2] < c]
    assert hair, thresholds  # the branch this test is for
    for j in hair:
        top = rows.loc[levels[j].index][levels[j] == levels[j].max()]
        assert (top["final_err_m"] > c).sum() >= 0.1 * len(top)  # its last level's runs reach the failure set
        assert thresholds[j][-1] == pytest.approx(c, rel=1e-3)
    assert e["ci_lo"] <= sum(unequal_sides(c)) <= e["ci_hi"] and e["note"] == ""


def test_a_search_the_budget_cuts_after_both_sides_before_its_end_gives_no_estimate_and_says_so(write_spec,
                                                                                               tmp_path):
    """24 runs find both sides but not the end of MultiFORM's search for a third region: no estimate
    around what it found (its interval would be too tight were another region left), no samples.
    The two points it names are the closed form's two sides, 1 +- c kp_z / g, heavy first."""
    spec = write_spec(UNEQUAL.format(seed=3) + '[rare_event]\nmethod = "importance"\nfailure = "final_err_m > 1.0982"\n'
                      "samples = 100\nsearch_budget = 24\n", "cut")
    run_study(spec, tmp_path / "s", **QUIET)
    e = estimate(tmp_path / "s")
    assert math.isnan(e["p_fail"]) and "spent search_budget = 24 runs after 2 design point(s)" in e["note"]
    assert design_points(e) == pytest.approx([1 + 1.0982 * KP_Z / G, 1 - 1.0982 * KP_Z / G], abs=2e-3)
    rows = pd.read_parquet(tmp_path / "s" / "runs")
    assert len(rows) == e["n_runs"] <= 24 and set(rows["level"]) == {0}


def test_an_unfinished_design_is_an_error_naming_its_case_and_status_still_counts_it(write_spec, tmp_path, capsys):
    """A store that lacks some of a case's runs (a chunk lost): analyze refuses, naming the case,
    and writes nothing; status replays what is there (OpenTURNS must not turn the gap into its own error)."""
    import pyarrow.parquet as pq

    spec = write_spec(HOVER.format(seed=4).replace('kind = "linear"\n', 'kind = "linear"\n[sweep]\nkp_z = [0.64, 0.8]\n')
                      + '[rare_event]\nfailure = "final_err_m > 0.3"\nsamples_per_level = 20\np0 = 0.5\n'
                      "max_levels = 3\nreplications = 2\n")
    store = run_study(spec, tmp_path / "s", **QUIET)
    second = [f for f in store.part_files() if 0.8 in pq.read_table(f, columns=["kp_z"]).column("kp_z").to_pylist()]
    second[-1].unlink()
    assert main(["status", str(store.root)]) == 0
    assert "missing 0" not in capsys.readouterr().out
    assert main(["analyze", str(store.root), "--jobs", "1"]) == 1
    err = capsys.readouterr().err
    assert "kp_z=0.8 waits for" in err and "kp_z=0.64" not in err and "Traceback" not in err, err
    assert not (store.root / "analysis").exists()


def test_a_worst_case_search_finds_the_vertex_within_its_budget_and_replays(write_spec, tmp_path):
    spec = write_spec("""
        [study]
        name = "worst"
        seed = 2
        [simulation]
        duration_s = 10.0
        [noise]
        snr_db = 60.0
        [dispersions]
        mass_scale = { dist = "uniform", low = 0.8, high = 1.2 }
        kp_z = { dist = "uniform", low = 0.5, high = 0.8 }
        [worst_case]
        maximize = "mse_z"
        budget = 60
        """)
    run_study(spec, tmp_path / "s", **QUIET)
    assert main(["analyze", str(tmp_path / "s"), "--jobs", "1"]) == 0
    w = pd.read_csv(tmp_path / "s" / "analysis" / "worst_case.csv", float_precision="round_trip").iloc[0]
    # the mass offset g dm / m / Kp_z is largest at the heaviest plant and the lowest gain
    assert (w["mass_scale"], w["kp_z"]) == (1.2, 0.5) and w["n_runs"] <= 60
    rows = pd.read_parquet(tmp_path / "s" / "runs")
    assert len(rows) <= 60 and rows["mse_z"].max() == w["value"] and rows["seed"].nunique() == 1
    replay = cli("replay", str(tmp_path / "s"), w["run_id"])
    assert replay.returncode == 0 and "matches the store bit for bit" in replay.stdout


def test_a_worst_case_search_of_an_interior_minimum_beats_random_search_of_its_budget(write_spec, tmp_path):
    """MSE z over (Kp_z, Kd_z) at 25 dB: too little damping or too much gain amplifies the noise, so
    the minimum lies inside the box, where the vertices cannot find it; a grid locates it."""
    import itertools

    import numpy as np

    from pipeline.expand.cases import replicate_seed
    from pipeline.sim import RunParams, simulate

    spec = write_spec("""
        [study]
        name = "valley"
        seed = 2
        [simulation]
        duration_s = 30.0
        [noise]
        snr_db = 25.0
        [dispersions]
        kp_z = { dist = "uniform", low = 0.2, high = 1.0 }
        kd_z = { dist = "uniform", low = 1.0, high = 4.0 }
        [worst_case]
        minimize = "mse_z"
        budget = 60
        """)
    run_study(spec, tmp_path / "s", **QUIET)
    assert main(["analyze", str(tmp_path / "s"), "--jobs", "1"]) == 0
    found = pd.read_csv(tmp_path / "s" / "analysis" / "worst_case.csv").iloc[0]["value"]

    def mse_z(kp: float, kd: float) -> float:  # the search's fixed noise: replicate 0's seed
        return simulate(RunParams(duration_s=30.0, sensor_snr_db=25.0, thruster_snr_db=25.0, kp_z=kp, kd_z=kd,
                                  seed=replicate_seed(2, 0))).metrics["mse_z"]

    grid = min(mse_z(kp, kd) for kp, kd in itertools.product(np.linspace(0.2, 1.0, 9), np.linspace(1.0, 4.0, 13)))
    vertices = min(mse_z(kp, kd) for kp, kd in itertools.product((0.2, 1.0), (1.0, 4.0)))
    searches = [min(mse_z(rng.uniform(0.2, 1.0), rng.uniform(1.0, 4.0)) for _ in range(60))
                for rng in map(np.random.default_rng, range(5))]
    assert found < 0.9 * vertices and found <= np.median(searches) and found <= 1.005 * grid


def test_a_worst_case_minimisation_never_returns_a_diverged_run(write_spec, tmp_path):
    """The linear law over (Kp_xy, Kd_xy): the stiff, weakly damped corner diverges. Minimising
    MSE x, a diverged run is never the best: the answer is the least MSE x of the runs that ended ok."""
    spec = write_spec("""
        [study]
        name = "least"
        seed = 4
        [simulation]
        duration_s = 20.0
        dynamics_hz = 1000
        [controller]
        kind = "linear"
        [dispersions]
        kp_xy = { dist = "uniform", low = 0.1, high = 0.5 }
        kd_xy = { dist = "uniform", low = 0.2, high = 1.2 }
        [worst_case]
        minimize = "mse_x"
        budget = 30
        """)
    run_study(spec, tmp_path / "s", **QUIET)
    assert main(["analyze", str(tmp_path / "s"), "--jobs", "1"]) == 0
    w = pd.read_csv(tmp_path / "s" / "analysis" / "worst_case.csv", float_precision="round_trip").iloc[0]
    rows = pd.read_parquet(tmp_path / "s" / "runs")
    corner = rows[(rows["kp_xy"] == 0.5) & (rows["kd_xy"] == 0.2)]
    assert list(corner["status"]) == ["diverged"]  # the box holds a diverging corner, flown first
    ok = rows[rows["status"] == "ok"]
    assert w["status"] == "ok" and w["value"] == ok["mse_x"].min() < corner["mse_x"].iloc[0]
    assert w["n_runs"] == len(rows) == rows["run_id"].nunique()


def test_points_that_are_no_vehicle_are_stored_with_their_case_and_counted(write_spec, tmp_path):
    """Per-axis inertia on [0.7, 1.3]: corners such as (0.7, 0.7, 1.3) break the triangle inequality.
    They are error rows of their controller, with the values drawn, and no phantom case appears."""
    spec = write_spec("""
        [study]
        name = "corners"
        seed = 3
        [simulation]
        duration_s = 2.0
        [sweep]
        controller = ["linear", "geometric"]
        [dispersions]
        inertia_scale = { dist = "uniform", low = 0.7, high = 1.3, per_axis = true }
        [worst_case]
        maximize = "max_tilt_deg"
        budget = 20
        """)
    run_study(spec, tmp_path / "s", **QUIET)
    assert main(["analyze", str(tmp_path / "s"), "--jobs", "1"]) == 0
    rows = pd.read_parquet(tmp_path / "s" / "runs")
    J = rows[["inertia_scale_xx", "inertia_scale_yy", "inertia_scale_zz"]].to_numpy() * [1500.0, 1500.0, 2250.0]
    no_body = (2 * J.max(axis=1) > J.sum(axis=1))  # one moment above the sum of the other two
    refused = rows[rows["status"] == "error"]
    assert list(rows.index[no_body]) == list(refused.index) and len(refused) >= 4
    assert refused["controller"].notna().all() and refused["error"].str.contains("impossible vehicle").all()
    s = pd.read_csv(tmp_path / "s" / "analysis" / "summary.csv")
    assert sorted(s["controller"]) == ["geometric", "linear"] and s["n"].sum() == len(rows)
    w = pd.read_csv(tmp_path / "s" / "analysis" / "worst_case.csv").set_index("controller")
    assert w["n_runs"].sort_index().to_dict() == rows.groupby("controller")["run_id"].nunique().to_dict()


HEAD = '[study]\nname = "bad"\n[dispersions]\nmass_scale = { dist = "normal", mean = 1.0, std = 0.05 }\n'
BAD = [
    (HEAD + '[rare_event]\nfailure = "mse_z > 0.5"\np0 = 1.5\n', "rare_event.p0", "(0, 0.5"),
    (HEAD + '[rare_event]\nfailure = "mse_z > 0.5"\np0 = 0\n', "rare_event.p0", "(0, 0.5"),
    (HEAD + '[rare_event]\nfailure = "mse_z >> 0.5"\n', "rare_event.failure", "<metric> > <number>"),
    (HEAD + '[rare_event]\nfailure = "mse_q > 0.5"\n', "rare_event.failure", "mse_z"),
    (HEAD + '[rare_event]\nfailure = "mse_z > 0.5"\nsamples_per_level = 1000\np0 = 0.3\n', "rare_event.p0",
     "whole chains"),
    (HEAD + '[rare_event]\nfailure = "mse_z > 0.5"\nmethod = "crude"\n', "rare_event.method", "subset"),
    (HEAD + '[rare_event]\nfailure = "mse_z > 0.5"\nmethod = "importance"\nsamples = 105\n', "rare_event.samples",
     "multiple of 10"),
    (HEAD + '[rare_event]\nfailure = "mse_z > 0.5"\nmethod = "importance"\nsearch_budget = 5\n',
     "rare_event.search_budget", ">= 10"),
    (HEAD + '[rare_event]\nfailure = "mse_z > 0.5"\nmethod = "importance"\np0 = 0.1\n', "rare_event.p0",
     "belongs to method = subset"),
    (HEAD + '[rare_event]\nfailure = "mse_z > 0.5"\nsamples = 100\n', "rare_event.samples",
     "belongs to method = importance"),
    (HEAD + '[rare_event]\nfailure = "mse_z > 0.5"\nreplications = 1\n', "rare_event.replications", ">= 2"),
    (HEAD + '[rare_event]\nfailure = "mse_z > 0.5"\nreplications = "4"\n', "rare_event.replications", ">= 2"),
    (HEAD + '[rare_event]\nfailure = "mse_z > 0.5"\nmethod = "importance"\nreplications = 4\n',
     "rare_event.replications", "belongs to method = subset"),
    (HEAD + '[rare_event]\nfailure = "mse_z > 0.5"\np0 = 0.1\nmax_levels = 200\n', "rare_event.max_levels",
     "150 at most"),
    (HEAD + '[worst_case]\nmaximize = "mse_z"\nminimize = "fuel_kg"\nbudget = 100\n', "worst_case", "one of"),
    (HEAD + '[worst_case]\nmaximize = "mse_z"\nbudget = 5\n', "worst_case.budget", ">= 10"),
    (HEAD + 'inertia_scale = { dist = "uniform", low = 0.9, high = 1.1, per_axis = true }\n[worst_case]\n'
     'maximize = "mse_z"\nbudget = 20\n', "worst_case.budget", "box's 16 vertices and a first generation of 5"),
    ('[study]\nname = "bad"\n[worst_case]\nmaximize = "mse_z"\nbudget = 50\n', "worst_case", "needs [dispersions]"),
    (HEAD + '[rare_event]\nfailure = "mse_z > 0.5"\n[worst_case]\nmaximize = "mse_z"\nbudget = 50\n',
     "worst_case", "second design"),
]


@pytest.mark.parametrize("text,key,allowed", BAD, ids=[f"{b[1]}-{i}" for i, b in enumerate(BAD)])
def test_a_bad_adaptive_design_exits_2_naming_the_key(tmp_path, monkeypatch, text, key, allowed):
    monkeypatch.chdir(tmp_path)
    assert_refused(tmp_path, text, key, allowed)


def test_a_failure_of_several_conditions_is_any_of_them_by_relative_margin():
    from pipeline.expand.rare_event import in_failure_set, limit_value
    from pipeline.spec.study import RareEvent

    r = RareEvent("subset", (("mse_z", True, 1.0), ("max_tilt_deg", True, 30.0)), 100, 0.1, 5)
    row = {"status": "ok", "mse_z": 0.5, "max_tilt_deg": 20.0}
    assert limit_value(row, r.conditions) == pytest.approx(max(-0.5, -1 / 3))
    assert not in_failure_set(row, r)
    assert in_failure_set({**row, "mse_z": 1.2}, r) and in_failure_set({**row, "max_tilt_deg": 31.0}, r)
    assert in_failure_set({**row, "status": "diverged"}, r)
    one = RareEvent("subset", (("final_err_m", False, 0.2),), 100, 0.1, 5)  # failure below a threshold
    assert in_failure_set({"status": "ok", "final_err_m": 0.1}, one)
    assert not in_failure_set({"status": "ok", "final_err_m": 0.3}, one)


def test_a_failure_no_level_reaches_has_no_estimate_but_its_floor(write_spec, tmp_path):
    spec = write_spec(HOVER.format(seed=1) + '[rare_event]\nfailure = "final_err_m > 1000.0"\n'
                      "samples_per_level = 100\np0 = 0.1\nmax_levels = 2\n")
    run_study(spec, tmp_path / "s", **QUIET)
    e = estimate(tmp_path / "s")
    assert math.isnan(e["p_fail"]) and math.isnan(e["ci_lo"]) and math.isnan(e["ci_hi"])  # the floor is no interval
    assert "p0^max_levels = 0.01" in e["note"] and "no confidence bound" in e["note"]
    assert pd.read_parquet(tmp_path / "s" / "runs")["level"].max() <= 2  # max_levels after the first


def test_a_worst_case_of_any_metric_runs_and_its_summary_is_no_sample(write_spec, tmp_path):
    spec = write_spec("""
        [study]
        name = "worst"
        [simulation]
        duration_s = 2.0
        [dispersions]
        mass_scale = { dist = "uniform", low = 0.8, high = 1.2 }
        [worst_case]
        maximize = "final_err_m"
        budget = 12
        """)
    run_study(spec, tmp_path / "s", **QUIET)
    assert main(["status", str(tmp_path / "s")]) == 0
    assert main(["analyze", str(tmp_path / "s"), "--jobs", "1"]) == 0
    s = pd.read_csv(tmp_path / "s" / "analysis" / "summary.csv").iloc[0]
    assert not s["random_sample"] and math.isnan(s["p_fail"]) and s["n"] <= 12
    assert (tmp_path / "s" / "analysis" / "failure_drivers.csv").exists()  # written, even when empty
