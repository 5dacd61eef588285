"""Killed, interrupted and distributed studies end with exactly the rows of a clean run."""

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest

from conftest import TINY, cli, sorted_rows, start_run
from pipeline.commands.run import run_study
from pipeline.execute import interrupts, runner
from pipeline.execute.runner import batches
from pipeline.store.store import Store

RUNS = 4 * 400  # enough for several chunks of 500 rows


def assert_no_worker_outlives(workers: list[psutil.Process], timeout: float = 10.0) -> None:
    _, alive = psutil.wait_procs(workers, timeout=timeout)
    assert not alive, f"workers left running: {[p.pid for p in alive]}"


def start_until_first_chunk(spec: Path, store: Store, backend: str, jobs: int = 2, timeout: float = 120
                            ) -> tuple[subprocess.Popen, list[psutil.Process]]:
    """Start `pipeline run`, wait until it has written a chunk; return it and its worker processes
    (none with the thread engine: the runs fly in threads of the process itself; none at --jobs 1,
    where joblib runs the batches in the process itself)."""
    proc = start_run(spec, store.root, "--backend", backend, "--jobs", str(jobs))
    end = time.monotonic() + timeout
    while not store.part_files():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < end, "no chunk written in time"
        time.sleep(0.02)
    workers = psutil.Process(proc.pid).children(recursive=True)
    assert bool(workers) == (backend == "loky" and jobs > 1)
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


@pytest.fixture(scope="module")
def long_clean(tmp_path_factory):
    """A study long enough to be interrupted at several moments, and its uninterrupted rows."""
    root = tmp_path_factory.mktemp("long")
    spec = root / "spec.toml"
    spec.write_text(TINY.format(replicates=RUNS // 4, duration=12.0))
    run_study(spec, root / "store", quiet=True, say=lambda s: None)
    return spec, sorted_rows(root / "store")


def wait_for(moment: str, proc: subprocess.Popen, store: Store, timeout: float = 120) -> None:
    """Return at ``moment`` of `pipeline run`: "locked" (the store is taken, the kernel loading and
    the first batches flying) or "chunk" (the first chunk is stored, runs fly on)."""
    end = time.monotonic() + timeout
    done = (lambda: bool(store.part_files())) if moment == "chunk" else (store.root / ".lock").exists
    while not done():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < end, f"{moment} not reached in time"
        time.sleep(0.01)


def assert_stopped_early(rows: pd.DataFrame, expected: pd.DataFrame, jobs: int) -> None:
    """At --jobs 1 the interrupted study stored fewer runs than the whole: the process dispatches
    its next batch itself, so it stops after the one in flight. With more workers the batches
    dispatched while it wrote a chunk are finished first, and on a loaded machine (a slow fsync)
    they can be all that was left, so no count is asserted there. What is checked at every job
    count: exit status, message, whole chunks of unique rows, no worker left, the resumed rows."""
    if jobs == 1:
        assert len(rows) < len(expected)


def assert_interrupted_then_resumes(spec: Path, store: Store, expected: pd.DataFrame, proc: subprocess.Popen,
                                    jobs: int, workers: list[psutil.Process] = ()) -> None:
    """SIGINT ``proc`` (Ctrl-C: its whole process group): it stops, exit 1, says so, keeps whole
    chunks of unique rows; the same command then ends with the uninterrupted rows."""
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert_no_worker_outlives(list(workers))
    assert proc.returncode == 1, err
    assert "interrupted" in err and "Traceback" not in err, err
    rows = pd.concat([pd.read_parquet(p) for p in store.part_files()]) if store.part_files() else pd.DataFrame(
        {"run_id": []})
    assert_stopped_early(rows, expected, jobs)
    assert rows["run_id"].is_unique
    assert not list(store.runs.glob(".*"))  # no half-written file left
    resumed = cli("run", str(spec), "--store", str(store.root), "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    pd.testing.assert_frame_equal(sorted_rows(store.root), expected)


@pytest.mark.parametrize("moment", ["chunk", pytest.param("locked", marks=pytest.mark.slow)])
@pytest.mark.parametrize("jobs", [1, 2])
def test_ctrl_c_stops_the_command_and_a_rerun_gives_the_clean_rows(long_clean, tmp_path, jobs, moment):
    spec, expected = long_clean
    store = Store(tmp_path / "s")
    proc = start_run(spec, store.root, "--jobs", str(jobs))
    wait_for(moment, proc, store)
    assert_interrupted_then_resumes(spec, store, expected, proc, jobs)


@pytest.mark.parametrize("chunks", [1, 3, 5])
@pytest.mark.parametrize("jobs", [1, 2])
def test_ctrl_c_while_runs_fly_stops_the_study_after_its_batches_in_flight(clean, tmp_path, monkeypatch, jobs,
                                                                          chunks):
    # at --jobs 1 the runs fly in the main thread, where a KeyboardInterrupt raised inside one of
    # numba's callbacks around the kernel came out as a SystemError: the worker took it for a
    # failing batch, flew its runs again one by one, and the study went on to its end.
    # At every job count the dispatch stops: each batch drawn from the expansion notes whether the
    # interrupt had come; after it at most the one batch takewhile draws (and drops), where a
    # runner deaf to it draws every batch left, and the stored rows are no more than the batches
    # drawn before it, however slow the machine's writes
    monkeypatch.setattr(runner, "CHUNK_ROWS", 100)  # a chunk about every batch: moments to choose from
    drawn: list[bool] = []
    sizes: list[int] = []

    def noting(runs, size):
        sizes.append(size)
        for batch in batches(runs, size):
            drawn.append(interrupts.requested())
            yield batch

    monkeypatch.setattr(runner, "batches", noting)
    spec, expected = clean
    store = Store(tmp_path / "s")
    done = threading.Event()
    threading.Thread(target=interrupt_after, args=(store, chunks, done), daemon=True).start()
    try:
        with pytest.raises(KeyboardInterrupt):
            run_study(spec, store.root, jobs, quiet=True, say=lambda s: None)
    finally:
        done.set()
    rows = pd.read_parquet(store.runs)
    assert_stopped_early(rows, expected, jobs)
    assert drawn.count(True) <= 1, (drawn, sizes)
    assert len(rows) <= drawn.count(False) * sizes[0]
    assert chunks * 100 <= len(rows) and rows["run_id"].is_unique
    assert set(rows["status"]) == {"ok"}
    run_study(spec, store.root, jobs, quiet=True, say=lambda s: None)
    pd.testing.assert_frame_equal(sorted_rows(store.root), expected)


def interrupt_after(store: Store, chunks: int, done: threading.Event) -> None:
    """Send this process a SIGINT (unless ``done`` first) once ``store`` holds ``chunks`` chunks, and
    a little more: the next batch's runs are expanded and prepared (a fifth of a batch at --jobs 1)
    and its flight has begun."""
    while len(store.part_files()) < chunks:
        if done.wait(0.005):
            return
    if not done.wait(0.08):
        os.kill(os.getpid(), signal.SIGINT)


@pytest.mark.parametrize("jobs", [2, pytest.param(1, marks=pytest.mark.slow)])
def test_ctrl_c_stops_loky_workers_keeping_finished_runs(long_clean, tmp_path, jobs):
    spec, expected = long_clean  # while the first chunk is written, the workers fly on: leave them work
    store = Store(tmp_path / "s")
    proc, workers = start_until_first_chunk(spec, store, "loky", jobs)
    assert_interrupted_then_resumes(spec, store, expected, proc, jobs, workers)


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
