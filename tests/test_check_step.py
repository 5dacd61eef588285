"""`pipeline check-step`: the metric changes at coarser dynamics rates, against runs flown directly."""

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from conftest import cli
from pipeline.cli import main
from pipeline.commands.check_step import changes, check_step, sample_runs
from pipeline.expand.cases import expand
from pipeline.sim import simulate
from pipeline.spec import load_spec
from pipeline.vocabulary import METRICS

SPEC = """
[study]
name = "step"
seed = 4
replicates = 3
[simulation]
duration_s = 3.0
dynamics_hz = 1000
attitude_hz = {attitude}
[sweep]
controller = ["linear", "geometric"]
snr_db = [inf, 40.0]
[dispersions]
mass_scale = {{ dist = "uniform", low = 0.9, high = 1.1 }}
"""


def test_the_changes_are_those_of_the_sampled_runs_flown_at_each_rate(write_spec, tmp_path, monkeypatch):
    spec = write_spec(SPEC.format(attitude=10))
    monkeypatch.chdir(tmp_path)
    table = check_step(spec, sample=4, jobs=1, say=lambda s: None)
    assert list(table["rate"]) == ["1/2", "1/5", "1/10"] and list(table["dynamics_hz"]) == ["500", "200", "100"]
    runs = sample_runs(list(expand(load_spec(spec))), 4, 4)
    assert len({r.run_id for r in runs}) == 4
    flown = {hz: [simulate(dataclasses.replace(r.params, dynamics_hz=hz)).metrics for r in runs]
             for hz in (1000, 500, 200, 100)}
    for (_, row), hz in zip(table.iterrows(), (500, 200, 100)):
        for m in METRICS:
            ref = np.array([f[m] for f in flown[1000]])
            new = np.array([f[m] for f in flown[hz]])
            if np.isnan(ref).all():  # osc_tilt_deg: these runs fly too short to measure it
                assert math.isnan(row[m]), (hz, m)
                continue
            delta = np.abs(new - ref).max()
            assert row[m] == (0.0 if delta == 0 else delta / np.abs(ref).max()), (hz, m)
    assert 1e-7 < table["mse_z"].iloc[-1] < 1e-2  # RK4 at 100 Hz: a small change, not none
    assert list(tmp_path.iterdir()) == [spec]  # stores nothing


def test_the_verdict_names_the_coarsest_rate_within_the_tolerance(write_spec, capsys):
    spec = write_spec(SPEC.format(attitude=10))
    assert main(["check-step", str(spec), "--sample", "3", "--jobs", "1", "--tolerance", "0.5"]) == 0
    assert "within 0.5 (relative) on every metric, no status changed: 1/10 of the spec's rate (100 Hz)" \
        in capsys.readouterr().out
    assert main(["check-step", str(spec), "--sample", "3", "--jobs", "1", "--tolerance", "1e-14"]) == 0
    assert "no coarser rate keeps every metric within 1e-14 (relative): keep the spec's rate" in capsys.readouterr().out


def test_a_rate_that_the_attitude_loop_does_not_divide_is_skipped_and_said(write_spec, capsys):
    spec = write_spec(SPEC.format(attitude=250))
    table = check_step(spec, sample=2, jobs=1)
    out = capsys.readouterr().out
    assert list(table["rate"]) == ["1/2"]
    assert "1/5: skipped, 1000 Hz / 5 is not a whole multiple of attitude_hz = 250" in out
    assert "1/10: skipped, 1000 Hz / 10 is not a whole multiple of attitude_hz = 250" in out


def test_a_change_is_relative_to_the_largest_reference_value_and_status_changes_are_counted():
    ref = pd.DataFrame({m: [1.0, -4.0] for m in METRICS} | {"status": ["ok", "ok"]})
    new = ref.copy()
    new.loc[0, "mse_z"] = 1.2          # 0.2 / 4
    new.loc[1, "fuel_kg"] = math.nan   # a run that ended without the metric is not compared
    ref["sat_frac"] = 0.0
    new["sat_frac"] = [0.0, 0.1]       # from nothing to something: no scale to be relative to
    new.loc[1, "status"] = "diverged"
    got = changes(ref, new)
    assert got["mse_z"] == pytest.approx(0.05) and got["fuel_kg"] == 0.0 and got["mse_x"] == 0.0
    assert got["sat_frac"] == math.inf and got["status_changes"] == 1


@pytest.mark.parametrize("args, text", [
    (["--sample", "0"], "argument --sample: must be >= 1, got 0"),
    (["--tolerance", "-1"], "argument --tolerance: must be > 0 and finite, got -1"),
    (["--tolerance", "inf"], "argument --tolerance: must be > 0 and finite, got inf"),
])
def test_bad_options_exit_2_naming_the_option(tiny_spec, args, text):
    done = cli("check-step", str(tiny_spec()), *args)
    assert done.returncode == 2 and text in done.stderr


def test_a_bad_spec_exits_2_naming_the_key(write_spec, tmp_path):
    spec = write_spec(SPEC.format(attitude=7))
    done = cli("check-step", str(spec), cwd=tmp_path)
    assert done.returncode == 2 and "attitude_hz" in done.stderr and "must divide dynamics_hz" in done.stderr
