"""Killed, interrupted and distributed studies end with exactly the rows of a clean run."""

import os
import signal
import subprocess
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest

from conftest import TINY, cli, sorted_rows, start_run
from pipeline.commands.run import run_study
from pipeline.store.store import Store

RUNS = 4 * 400  # enough for several chunks of 500 rows


def assert_no_worker_outlives(workers: list[psutil.Process], timeout: float = 10.0) -> None:
    _, alive = psutil.wait_procs(workers, timeout=timeout)
    assert not alive, f"workers left running: {[p.pid for p in alive]}"


def start_until_first_chunk(spec: Path, store: Store, backend: str, timeout: float = 120
                            ) -> tuple[subprocess.Popen, list[psutil.Process]]:
    """Start `pipeline run`, wait until it has written a chunk; return it and its worker processes
    (none with the thread engine: the runs fly in threads of the process itself)."""
    proc = start_run(spec, store.root, "--backend", backend)
    end = time.monotonic() + timeout
    while not store.part_files():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < end, "no chunk written in time"
        time.sleep(0.02)
    workers = psutil.Process(proc.pid).children(recursive=True)
    assert bool(workers) == (backend == "loky")
    return proc, workers


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """A long-enough study and the rows of its uninterrupted run."""
    root = tmp_path_factory.mktemp("clean")
    spec = root / "spec.toml"
    spec.write_text(TINY.format(replicates=RUNS // 4, duration=4.0))
    run_study(spec, root / "store", quiet=True, say=lambda s: None)
    return spec, sorted_rows(root / "store")


@pytest.mark.parametrize("backend", ["threads", "loky"])
def test_sigkill_mid_study_then_resume_gives_the_clean_rows(clean, tmp_path, backend):
    spec, expected = clean
    store = Store(tmp_path / "s")
    proc, workers = start_until_first_chunk(spec, store, backend)
    proc.kill()
    proc.wait()
    assert_no_worker_outlives(workers)
    stored = len(pd.read_parquet(store.runs))
    assert 0 < stored < RUNS
    resumed = cli("run", str(spec), "--store", str(store.root), "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    assert f"{stored} already stored" in resumed.stdout
    pd.testing.assert_frame_equal(sorted_rows(store.root), expected)


@pytest.mark.parametrize("backend", ["threads", "loky"])
def test_sigint_stops_cleanly_keeping_finished_runs(clean, tmp_path, backend):
    spec, expected = clean
    store = Store(tmp_path / "s")
    proc, workers = start_until_first_chunk(spec, store, backend)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole process group, workers included
    _, err = proc.communicate(timeout=60)
    assert_no_worker_outlives(workers)
    assert proc.returncode == 1
    assert "interrupted" in err and "Traceback" not in err
    rows = pd.read_parquet(store.runs)
    assert 0 < len(rows) < RUNS and rows["run_id"].is_unique
    assert not list(store.runs.glob(".*"))  # no half-written file left
    assert cli("run", str(spec), "--store", str(store.root), "--quiet").returncode == 0
    pd.testing.assert_frame_equal(sorted_rows(store.root), expected)


def test_a_dask_cluster_gives_the_joblib_rows(tiny_spec, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    spec = tiny_spec(replicates=3)
    run_study(spec, tmp_path / "joblib", quiet=True, say=lambda s: None)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        result = cli("run", str(spec), "--store", str(tmp_path / "dask"), "--backend", "dask",
                     "--scheduler", cluster.scheduler_address, "--quiet")
    assert result.returncode == 0, result.stderr
    assert "dask cluster" in result.stdout
    pd.testing.assert_frame_equal(sorted_rows(tmp_path / "dask"), sorted_rows(tmp_path / "joblib"))


def test_dask_backend_needs_a_scheduler(tiny_spec):
    result = cli("run", str(tiny_spec()), "--backend", "dask")
    assert result.returncode == 2 and "--scheduler" in result.stderr
