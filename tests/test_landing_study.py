"""A landing study end to end (docs/spec.md, "Landings"): run, analyze (landing.csv), report (its figures
and words), verify (a no_touchdown run as +inf) and compare (paired by replicate as any other study)."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from analysis.comparison import compare
from analysis.verification import verification
from pipeline.commands.report import report_store
from pipeline.commands.run import run_study
from pipeline.vocabulary import TOUCHDOWN_METRICS

QUIET = {"quiet": True, "say": lambda s: None}
SPEC = """
[study]
name = "{name}"
seed = 7
replicates = 4
[simulation]
duration_s = 46.5
[trajectory]
kind = "descent"
[controller]
kind = "linear"
kp_z = {kp_z}
[noise]
snr_db = 60.0
[sweep]
mass_scale = [1.0, 0.9]
"""  # 46.5 s: the nominal vehicle lands at 46.4 s; the lighter one would at 47.17 s, so it does not


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    root = tmp_path_factory.mktemp("landing")
    made = {}
    for name, kp_z in (("base", 0.64), ("cand", 0.7)):
        (root / f"{name}.toml").write_text(SPEC.format(name=name, kp_z=kp_z))
        run_study(root / f"{name}.toml", root / name, **QUIET)
        made[name] = root / name
    return made


def test_a_landing_study_reports_its_footprint_in_a_table_figures_and_words(stores):
    report = report_store(stores["base"], jobs=1, say=lambda s: None).read_text()
    folder = stores["base"] / "analysis"
    table = pd.read_csv(folder / "landing.csv")
    assert list(table["mass_scale"]) == [1.0, 0.9]
    landed, missed = table.iloc[0], table.iloc[1]
    assert (landed["n"], landed["n_touched"], landed["p_within"], landed["p_safe"]) == (4, 4, 1.0, 1.0)
    assert (missed["n"], missed["n_touched"], missed["p_within"], missed["p_safe"]) == (4, 0, 0.0, 0.0)
    assert missed["miss_p99"] == math.inf and math.isnan(missed["ellipse_a_m"])
    assert landed["ellipse_a_m"] >= landed["ellipse_b_m"] > 0
    summary = pd.read_csv(folder / "summary.csv")
    assert list(summary["n_no_touchdown"]) == [0, 4] and list(summary["p_fail"]) == [0.0, 1.0]
    assert (folder / "footprint.png").stat().st_size > 0 and (folder / "touchdown.png").stat().st_size > 0
    assert "## Landings" in report and "0 of 4 runs touched down" in report and "4 did not touch down" in report
    assert "**mass_scale=1.0**: 4 of 4 runs touched down" in report  # a case labelled by its swept values
    assert "footprint.png" in report and "touchdown.png" in report


def test_verify_judges_the_touchdown_requirements_a_run_that_did_not_land_as_infinite(stores):
    table = verification(stores["base"]).table
    missed = table[(table["mass_scale"] == 0.9) & table["requirement"].str.startswith("td_")]
    assert set(missed["requirement"]) == {"td_vz_m_s_max", "td_vh_m_s_max", "td_tilt_deg_max", "td_rate_deg_s_max",
                                          "td_miss_m_max"}
    assert (missed["verdict"] == "refuted").all() and (missed["bound"] == math.inf).all()
    landed = table[(table["mass_scale"] == 1.0) & table["requirement"].str.startswith("td_")]
    assert (landed["verdict"] != "refuted").all()  # 4 runs: too few to verify, none beyond a limit


def test_compare_pairs_two_landing_studies_on_the_touchdown_metrics(stores):
    c = compare(stores["base"], stores["cand"]).table
    assert set(TOUCHDOWN_METRICS) <= set(c["metric"])
    td = c[(c["metric"] == "td_time_s") & (c["mass_scale"] == 1.0)].iloc[0]
    assert td["paired"] and td["n_pairs"] == 4
    assert td["diff"] == pytest.approx(0.0, abs=0.05)  # a stiffer kp_z lands as soon: the ramp has no lag
