"""Provenance: every row names the code that made it, and no compiled cache serves older code."""

import os
import shutil
import subprocess
import sys
import tomllib
from importlib.metadata import version
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from conftest import sorted_rows
from pipeline.cli import main
from pipeline.commands.run import run_study
from pipeline.commands.status import store_status
from pipeline.sim import RunParams, simulate
from pipeline.store.store import Store
from pipeline.version import CODE_VERSION, source_files

REPO = Path(__file__).resolve().parents[1]
QUIET = {"quiet": True, "say": lambda s: None}
ONE_RUN = """
[study]
name = "one"
replicates = 3
[simulation]
duration_s = 2.0
[controller]
kind = "linear"
"""


def test_the_code_version_covers_the_simulator_and_its_callees():
    modules = source_files()
    for name in ("pipeline.sim.kernel", "pipeline.sim.controllers", "pipeline.sim.dynamics",
                 "pipeline.sim.rotations", "pipeline.sim.trajectories", "pipeline.store.row",
                 "pipeline.execute.worker"):
        assert name in modules
    assert not any(n.startswith(("analysis", "pipeline.commands")) for n in modules)


def test_rows_and_study_toml_carry_the_code_version(tiny_spec, tmp_path):
    run_study(tiny_spec(replicates=2), tmp_path / "s", **QUIET)
    rows = pd.read_parquet(tmp_path / "s" / "runs")
    assert set(rows["code_version"]) == {CODE_VERSION}
    doc = tomllib.loads((tmp_path / "s" / "study.toml").read_text())
    assert doc["provenance"]["code_version"] == CODE_VERSION
    # the numerical libraries that fly, choose, store and judge the rows, as this install has them
    for lib in ("numpy", "scipy", "numba", "pandas", "pyarrow", "control", "openturns", "SALib"):
        assert doc["provenance"][lib] == version(lib), lib


def pipeline_in(copy: Path, cache: Path):
    """`pipeline ARGS` run from a copy of the package with its own compiled-cache base."""
    env = {**os.environ, "PYTHONPATH": str(copy), "LANDER_MC_CACHE": str(cache)}

    def call(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "pipeline.cli", *map(str, args)], env=env, cwd=copy,
                              capture_output=True, text=True, timeout=600)
    return call


@pytest.mark.slow  # two cold compiles of the kernel in subprocesses: most of four minutes
def test_an_edited_callee_runs_its_new_code_and_makes_the_store_stale(tmp_path):
    copy = tmp_path / "src"
    for package in ("pipeline", "analysis"):  # run's summary table judges requirements with analysis.stats
        shutil.copytree(REPO / package, copy / package, ignore=shutil.ignore_patterns("__pycache__"))
    spec = tmp_path / "one.toml"
    spec.write_text(ONE_RUN)
    store = tmp_path / "store"
    pipeline = pipeline_in(copy, tmp_path / "cache")
    first = pipeline("run", spec, "--store", store, "--jobs", "1", "--quiet")
    assert first.returncode == 0, first.stderr
    old = pd.read_parquet(store / "runs")
    assert len(old) == 1  # no noise, no dispersion: one experiment
    old_version = old["code_version"].iloc[0]

    # a callee of the cached kernel `fly`: numba's own cache would not see this edit
    controllers = copy / "pipeline" / "sim" / "controllers.py"
    text = controllers.read_text()
    assert text.count("gains.kp_z * ez") == 1
    controllers.write_text(text.replace("gains.kp_z * ez", "2.0 * gains.kp_z * ez"))

    files = sorted(p.name for p in (store / "runs").iterdir())
    refused = pipeline("run", spec, "--store", store, "--jobs", "1", "--quiet")
    assert refused.returncode == 2
    assert old_version in refused.stderr and "--rerun-stale" in refused.stderr and "--store" in refused.stderr
    new_version = refused.stderr.split("this code is ")[1].split(".")[0]
    assert new_version != old_version
    assert sorted(p.name for p in (store / "runs").iterdir()) == files  # nothing written

    redone = pipeline("run", spec, "--store", store, "--jobs", "1", "--quiet", "--rerun-stale")
    assert redone.returncode == 0, redone.stderr
    new = pd.read_parquet(store / "runs")
    assert list(new["code_version"]) == [new_version] and list(new["run_id"]) == list(old["run_id"])
    # the new code, exactly: doubling kp_z in the law flies as the old law with kp_z = 1.28
    expected = simulate(RunParams(controller="linear", duration_s=2.0, kp_z=1.28)).metrics["mse_z"]
    assert new["mse_z"].iloc[0] == expected != old["mse_z"].iloc[0]
    stale = pd.read_parquet(store / "stale")
    pd.testing.assert_frame_equal(stale, old)  # set aside, not deleted
    assert "stale 0" in pipeline("status", store).stdout


def test_rows_of_an_older_schema_are_stale_not_done(tiny_spec, tmp_path, capsys):
    spec = tiny_spec(replicates=2)
    store = Store(tmp_path / "s")
    run_study(spec, store.root, **QUIET)
    clean = sorted_rows(store.root)
    part = store.part_files()[0]
    table = pq.read_table(part)
    pq.write_table(table.drop_columns(["code_version"]), part)  # as a chunk written before the column
    counts = store_status(store.root)
    assert counts["stale"] == 8 and counts["done"] == 0 and counts["missing"] == 8
    capsys.readouterr()
    assert main(["run", str(spec), "--store", str(store.root), "--quiet"]) == 2
    assert "unknown" in capsys.readouterr().err
    assert main(["run", str(spec), "--store", str(store.root), "--quiet", "--rerun-stale"]) == 0
    pd.testing.assert_frame_equal(sorted_rows(store.root), clean)
    assert len(pd.read_parquet(store.stale)) == 8


def test_a_store_made_by_other_code_is_refused_naming_both_versions(tiny_spec, tmp_path, capsys):
    spec = tiny_spec(replicates=1)
    store = Store(tmp_path / "s")
    run_study(spec, store.root, **QUIET)
    doc = store.spec_path.read_text().replace(CODE_VERSION, "0123456789ab")
    store.spec_path.write_text(doc)
    assert main(["run", str(spec), "--store", str(store.root), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "0123456789ab" in err and CODE_VERSION in err
    assert store.spec_path.read_text() == doc
    out = []
    store_status(store.root, say=out.append)
    assert any("this code is version" in line for line in out)
    assert main(["run", str(spec), "--store", str(store.root), "--quiet", "--rerun-stale"]) == 0
    assert Store(store.root).code_version() == CODE_VERSION
