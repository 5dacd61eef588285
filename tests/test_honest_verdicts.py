"""What a verdict rests on (issue 29, items 2 to 4): a [rare_event] interval is approximate (no
confidence stated, its measured coverage given, and `verify --strict` refuses it unless [verify]
accepts one); the subset floor is no interval; a [stopping] study without a claim is judged by
its design's bounds, never by fixed-n Clopper-Pearson on a sample whose size the data chose."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis.report import rare_event_section
from analysis.stats.verdicts import rare_event_verdict
from analysis.verification import random_sample_rows
from conftest import assert_refused
from pipeline.cli import main
from pipeline.commands.run import run_study
from pipeline.expand.stopping import CaseState, success_bounds
from pipeline.inference.rare_coverage import MEASURED
from pipeline.spec.load import load_spec
from pipeline.spec.study import Stopping

QUIET = {"quiet": True, "say": lambda s: None}
RARE = """
[study]
name = "rare"
seed = 3
[simulation]
duration_s = 10.0
dynamics_hz = 100
[trajectory]
kind = "hover"
[controller]
kind = "linear"
[dispersions]
mass_scale = { dist = "normal", mean = 1.0, std = 0.05 }
[rare_event]
method = "subset"
failure = "final_err_m > 0.5"
samples_per_level = 100
p0 = 0.1
max_levels = 4
"""
SEQUENTIAL = """
[study]
name = "seq"
seed = 1
[noise]
snr_db = 40.0
[requirements]
defaults = false
[stopping]
batch = 10
max_replicates = 100
{target}
"""


def test_a_rare_event_verdict_states_its_measured_coverage_not_a_confidence():
    for method in ("subset", "importance"):
        v = rare_event_verdict(1e-5, 1e-3, 0.99, 0.95, 4000, method)
        assert v.verdict == "verified" and math.isnan(v.confidence)
        assert v.bound_kind == "approximate" and v.coverage == MEASURED[method] and "/100" in v.coverage
        assert "approximate" in v.method


def test_strict_refuses_an_approximate_bound_unless_verify_accepts_one(write_spec, tmp_path, capsys):
    run_study(write_spec(RARE), tmp_path / "s", **QUIET)
    assert main(["verify", str(tmp_path / "s"), "--reliability", "0.5", "--strict", "--jobs", "1"]) == 3
    out = capsys.readouterr().out
    assert "accept_approximate" in out
    row = pd.read_csv(tmp_path / "s" / "analysis" / "verification.csv").iloc[0]
    assert (row["verdict"], row["bound_kind"]) == ("verified", "approximate") and math.isnan(row["confidence"])
    assert row["coverage"] == MEASURED["subset"]
    assert main(["analyze", str(tmp_path / "s"), "--jobs", "1"]) == 0
    rare = pd.read_csv(tmp_path / "s" / "analysis" / "rare_event.csv").iloc[0]
    assert rare["interval"].startswith("approximate 95%") and MEASURED["subset"] in rare["interval"]
    accepting = write_spec(RARE + "[verify]\naccept_approximate = true\n", "accepting")
    run_study(accepting, tmp_path / "a", **QUIET)
    assert main(["verify", str(tmp_path / "a"), "--reliability", "0.5", "--strict", "--jobs", "1"]) == 0


@pytest.mark.parametrize("value", ['"yes"', "1", "0.5"])
def test_accept_approximate_other_than_true_or_false_is_refused_naming_the_key(tmp_path, monkeypatch, value):
    monkeypatch.chdir(tmp_path)
    assert_refused(tmp_path, RARE + f"[verify]\naccept_approximate = {value}\n", "verify.accept_approximate",
                   "true or false")


def test_the_report_calls_the_rare_event_interval_approximate_and_the_floor_no_bound():
    table = pd.DataFrame([{"method": "subset", "failure": "mse_z > 1", "p_fail": math.nan, "ci_lo": math.nan,
                           "ci_hi": math.nan, "cov": math.nan, "n_independent": 4, "levels": 3, "n_runs": 1200,
                           "thresholds": "", "note": "no estimate"}])
    text = "\n".join(rare_event_section(SimpleNamespace(rare_event=table, case_cols=[])))
    assert "approximate 95%" in text and MEASURED["subset"] in text
    assert "no confidence bound" in text and "P(fail) is below it" not in text


def state(judged: int, failures: int, closed: bool = True) -> CaseState:
    """A random case judged on replicates 0..judged-1."""
    return CaseState("c", judged, closed, "targets met" if closed else "", judged, failures=failures)


def test_a_case_the_first_look_closed_gets_clopper_pearsons_bound_there():
    """At the first look the stagewise order is the binomial's: the sequential bound is Clopper-Pearson's."""
    st = Stopping(10, 100, 0.2, (), None)
    b = success_bounds(st, state(10, 0), 0.95)
    assert b.kind == "exact" and b.lower == pytest.approx(0.05 ** 0.1, rel=1e-9)  # beta.ppf(0.05, 10, 1)
    b = success_bounds(st, state(10, 1), 0.9)
    assert b.lower == pytest.approx(stats.beta.ppf(0.1, 9, 2), rel=1e-7)
    assert b.upper == pytest.approx(stats.beta.ppf(0.9, 10, 1), rel=1e-7)


def test_a_rule_no_binomial_computation_covers_gets_a_bonferroni_bound_over_its_looks(write_spec):
    """A mean half-width target chose n: each bound is Clopper-Pearson's at 1 - alpha / K (scipy's
    beta), which holds at any look; the fixed-n bound at 1 - alpha would not."""
    spec = load_spec(write_spec(SEQUENTIAL.format(target="mean_halfwidth = { mse_z = 0.5 }")))
    b = success_bounds(spec.stopping, state(30, 2), 0.95)
    level = 0.05 / 10  # 10 looks: 10, 20, ..., 100
    assert b.kind == "conservative"
    assert b.lower == pytest.approx(stats.beta.ppf(level, 28, 3), rel=1e-7)
    assert b.upper == pytest.approx(stats.beta.ppf(1 - level, 29, 2), rel=1e-7)
    runs = pd.DataFrame({"status": ["ok"] * 28 + ["diverged"] * 2, "random": True, "replicate": range(30)})
    rel = random_sample_rows(runs, spec, 0.8, 0.95, state(30, 2))["reliability"]
    fixed_n = stats.beta.ppf(0.05, 28, 3)  # what verify gave before: 0.80, which would verify 0.8
    assert fixed_n > 0.8 and rel.bound == pytest.approx(b.lower) and rel.verdict == "undecided"
    assert "Bonferroni" in rel.method and rel.bound_kind == "conservative"


def test_a_closed_sequential_case_is_verified_by_its_designs_exact_bound(write_spec):
    spec = load_spec(write_spec(SEQUENTIAL.format(target="p_fail_halfwidth = 0.2")))
    runs = pd.DataFrame({"status": "ok", "random": True, "replicate": range(10)})
    rel = random_sample_rows(runs, spec, 0.7, 0.95, state(10, 0))["reliability"]
    assert rel.verdict == "verified" and rel.bound == pytest.approx(0.05 ** 0.1) and rel.bound_kind == "exact"
    assert "sequential design" in rel.method
