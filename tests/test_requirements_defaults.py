"""`[requirements] defaults = false` (issue 29, item 6): only the requirements a spec writes are
judged, the choice survives the store's study.toml, and a value other than a bool is refused."""

from __future__ import annotations

import pytest

from analysis.verification import verification
from conftest import assert_refused
from pipeline.commands.run import run_study
from pipeline.spec.load import load_spec
from pipeline.spec.study import DEFAULT_REQUIREMENTS

SPEC = """
[study]
name = "{name}"
seed = 2
replicates = 4
[simulation]
duration_s = 1.0
dynamics_hz = 1000
[trajectory]
kind = "hover"
[dispersions]
mass_scale = {{ dist = "uniform", low = 0.8, high = 1.2 }}
[requirements]
defaults = {defaults}
fuel_kg_max = 1e6
"""


def test_defaults_false_leaves_only_the_requirements_the_spec_writes(write_spec):
    spec = load_spec(write_spec(SPEC.format(name="only", defaults="false")))
    assert spec.requirements == {"fuel_kg_max": 1e6}
    kept = load_spec(write_spec(SPEC.format(name="all", defaults="true"), "all"))
    assert kept.requirements == {**DEFAULT_REQUIREMENTS, "fuel_kg_max": 1e6}


def test_a_study_without_the_defaults_judges_and_freezes_only_its_own(write_spec, tmp_path):
    path = write_spec(SPEC.format(name="own", defaults="false"))
    run_study(path, tmp_path / "s", quiet=True, say=lambda s: None)
    assert load_spec(tmp_path / "s" / "study.toml").requirements == {"fuel_kg_max": 1e6}
    table = verification(tmp_path / "s", reliability=0.5, jobs=1).table
    assert set(table["requirement"]) == {"reliability", "fuel_kg_max"}  # no mse_z, tilt, oscillation, margins


@pytest.mark.parametrize("value", ['"no"', "0", "1", "[false]"])
def test_defaults_other_than_true_or_false_is_refused_naming_the_key(tmp_path, monkeypatch, value):
    monkeypatch.chdir(tmp_path)
    assert_refused(tmp_path, SPEC.format(name="bad", defaults=value), "requirements.defaults", "true or false")
