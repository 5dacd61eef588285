"""Requirements judged run by run: a short flight has no osc_tilt_deg, and a requirement on an empty
metric is not judged (counted apart), never a silent pass or failure (docs/model.md, "Oscillation")."""

import math

import numpy as np
import pandas as pd
import pytest

from pipeline.inference.requirements import fails_requirements, not_judged
from analysis.stats.summary import summary
from conftest import assert_refused
from pipeline.cli import main
from pipeline.commands.expand import expand_study
from pipeline.commands.run import run_study
from pipeline.sim import RunParams, simulate

SHORT = """
[study]
name = "short"
replicates = 1

[sweep]
controller = ["linear", "geometric", "weighted_geometric"]
duration_s = [10.0, 20.0]
"""


def test_osc_tilt_is_empty_below_40_s_of_flight_and_measured_from_there():
    assert math.isnan(simulate(RunParams(duration_s=39.9)).metrics["osc_tilt_deg"])
    assert simulate(RunParams(duration_s=40.0)).metrics["osc_tilt_deg"] < 0.05  # the steady circle


def test_a_healthy_vehicle_flying_10_and_20_s_fails_no_default_requirement(write_spec, tmp_path):
    # osc_tilt_deg over "the last 20 s, or the whole run if shorter" was the start-up transient
    # (6 to 7 deg > 3): every short run of every controller failed, and nothing said why
    spec = write_spec(SHORT)
    out = []
    run_study(spec, tmp_path / "s", quiet=True, say=out.append)
    notes = [line for line in out if "not judged on runs that fly less than 40 s" in line]
    assert len(notes) == 1 and "osc_tilt_deg_max" in notes[0], out
    table = next(line for line in out if "P(fail)" in line.split("\n")[0]).split("\n")
    header = table[0].split()
    assert {"P(fail)", "mse_z>1", "max_tilt_deg>30", "osc_tilt_deg>3", "judged"} <= set(header), header
    for row in table[2:8]:  # one per case: P(fail) 0, no requirement broken, osc not judged on its 1 run
        assert row.split()[-5:] == ["0", "0", "0", "0", "1"], row
    assert main(["analyze", str(tmp_path / "s"), "--jobs", "1"]) == 0
    s = pd.read_csv(tmp_path / "s" / "analysis" / "summary.csv")
    assert len(s) == 6 and (s["n_fail"] == 0).all() and (s["p_fail"] == 0).all()
    assert (s["n_not_judged"] == 1).all() and (s["n_not_judged_osc_tilt_deg_max"] == 1).all()
    assert (s["n_not_judged_mse_z_max"] == 0).all() and s["osc_tilt_deg_mean"].isna().all()


def test_a_requirement_on_an_empty_metric_is_counted_apart_never_passed_or_failed():
    runs = pd.DataFrame({"status": ["ok", "ok", "ok", "diverged", "error"],
                         "mse_z": [0.1, 2.0, 0.1, math.nan, math.nan],
                         "osc_tilt_deg": [math.nan, math.nan, 5.0, math.nan, math.nan]})
    req = {"mse_z_max": 1.0, "osc_tilt_deg_max": 3.0, "gm_db_min": 6.0}
    assert list(fails_requirements(runs, req)) == [False, True, True, True, True]
    unjudged = not_judged(runs, req)
    assert list(unjudged["osc_tilt_deg_max"]) == [True, True, False, False, False]  # ok runs only
    row = summary(runs.assign(case="c", random=True), ["case"], req).iloc[0]
    assert (row["n_fail"], row["n_not_judged"]) == (4, 2)
    assert (row["n_fail_mse_z_max"], row["n_fail_osc_tilt_deg_max"], row["n_not_judged_osc_tilt_deg_max"]) == (1, 1, 2)


def test_expand_says_once_which_requirement_short_flights_leave_unjudged(write_spec):
    out = []
    expand_study(write_spec(SHORT.replace("10.0, 20.0", "20.0, 60.0")), say=out.append)
    notes = [line for line in out if "not judged" in line]
    assert len(notes) == 1 and "osc_tilt_deg_max = 3" in notes[0] and "3 of 6 cases fly 20 s" in notes[0]
    out.clear()
    expand_study(write_spec(SHORT.replace("10.0, 20.0", "40.0, 60.0")), say=out.append)
    assert not [line for line in out if "not judged" in line]


@pytest.mark.parametrize("design, key", [
    ('[worst_case]\nmaximize = "osc_tilt_deg"\nbudget = 20\n', "worst_case.maximize"),
    ('[rare_event]\nfailure = "osc_tilt_deg > 3"\nsamples_per_level = 100\n', "rare_event.failure")])
def test_a_design_that_reads_an_empty_metric_is_refused(tmp_path, monkeypatch, design, key):
    monkeypatch.chdir(tmp_path)
    text = ('[study]\nname = "d"\n[simulation]\nduration_s = 20.0\n'
            '[dispersions]\nmass_scale = { dist = "uniform", low = 0.9, high = 1.1 }\n' + design)
    assert_refused(tmp_path, text, key, "osc_tilt_deg is empty for a run that flies less than 40 s")



def test_verify_says_that_a_requirement_on_a_metric_no_run_measured_is_not_judged():
    from analysis.stats.verdicts import metric_verdict

    for random in (True, False):  # "0 runs are too few for a tolerance bound" said nothing of why
        v = metric_verdict(np.full(60 if random else 1, np.nan), 3.0, True, 0.95, random)
        assert (v.verdict, v.n) == ("undecided", 0) and v.note.startswith("not judged"), v
