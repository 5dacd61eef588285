"""What a worker process does with a batch of runs: simulate them side by side, never raise."""

from __future__ import annotations

import os
import signal
import threading
import time
from typing import TYPE_CHECKING

from threadpoolctl import threadpool_limits

from pipeline.execute.loading import LOADING
from pipeline.expand.run import Run
from pipeline.sim.kernel import Timing
from pipeline.sim.flight import fly_prepared, prepare, timing
from pipeline.sim.params import RunParams
from pipeline.store.row import run_row

if TYPE_CHECKING:
    import pandas as pd

Outcome = tuple[dict, "pd.DataFrame | None"]  # (stored row, trace or None)


def error(run: Run, err: Exception) -> Outcome:
    """The error row of a run that could not be flown."""
    return run_row(run, None, f"{type(err).__name__}: {err}", 0.0), None


def simulate_runs(runs: list[Run], trace_hz: int) -> list[Outcome]:
    """Simulate runs, those of one timing side by side (pipeline/sim/kernel.py): each run's row is
    the one it gets flown alone, and its ``wall_s`` its share of its batch's compute time. A run
    that raises becomes an ``error`` row with its message."""
    outcomes: dict[str, Outcome] = {}
    groups: dict[Timing, list[tuple[Run, dict]]] = {}
    for run in runs:
        if run.params is None:
            outcomes[run.run_id] = run_row(run, None, run.problem, 0.0), None
            continue
        try:  # a failing run is data: record it, keep the study going
            t = timing(run.params, trace_hz if run.keep_trace else 0)._replace(steps_per_trace=0)
            lane = prepare(run.params, t)
            groups.setdefault(t, []).append((run, lane))
        except Exception as err:
            outcomes[run.run_id] = error(run, err)
    for t, group in groups.items():
        if any(run.keep_trace for run, _ in group):
            t = timing(group[0][0].params, trace_hz)
        outcomes.update(fly_group(t, group))
    return [outcomes[run.run_id] for run in runs]


_loaded = threading.Event()  # this process has the compiled kernel


def ensure_kernel() -> None:
    """Load (or compile, ~30 s the first time) the kernel once per process, with a run too short
    to time: the first batch's ``wall_s`` would otherwise hold it."""
    if not _loaded.is_set():
        with LOADING:  # numba's cache load imports extension modules: never during a library scan
            if not _loaded.is_set():
                fly_prepared(*tiny_run())
                _loaded.set()


def tiny_run() -> tuple[Timing, list[dict]]:
    """A run of one dynamics step, prepared: what loads the kernel."""
    p = RunParams(duration_s=1.0 / RunParams().dynamics_hz)
    t = timing(p, 0)
    return t, [prepare(p, t)]


def fly_group(t: Timing, group: list[tuple[Run, dict]]) -> dict[str, Outcome]:
    """The outcomes of prepared runs of one timing; if the batch raises, its runs are flown one
    by one, so that only a run that fails alone is an error."""
    ensure_kernel()
    start = time.perf_counter()
    try:
        results = fly_prepared(t, [lane for _, lane in group])
    except Exception as err:
        if len(group) == 1:
            return {group[0][0].run_id: error(group[0][0], err)}
        # alone, each from a fresh preparation: the failed flight has used up its process noise
        return {k: v for run, _ in group for k, v in fly_group(t, [(run, prepare(run.params, t))]).items()}
    share = (time.perf_counter() - start) / len(group)
    return {run.run_id: (run_row(run, res, "", share), res.trace if run.keep_trace else None)
            for (run, _), res in zip(group, results)}


def run_batch(runs: list[Run], trace_hz: int, parent: int | None = None) -> list[Outcome]:
    """Simulate a batch with BLAS pinned to one thread (one core per worker). ``parent`` is the
    pid of the `pipeline run` that owns this worker process (loky), if it is one."""
    if parent is not None and parent != os.getpid():
        tie_to_parent(parent)
    with LOADING:  # a scan of the loaded libraries, never during another thread's import (loading.py)
        limits = threadpool_limits(limits=1)
    with limits:
        return simulate_runs(runs, trace_hz)


_tied = False


def tie_to_parent(parent: int) -> None:
    """Once per worker: leave Ctrl-C to the parent (which stops the workers), and exit when the
    parent is gone, so that neither a terminal's Ctrl-C nor a kill -9 leaves workers behind."""
    global _tied
    if _tied:
        return
    _tied = True
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while True:
            time.sleep(1.0)
            try:
                os.kill(parent, 0)
            except ProcessLookupError:
                os._exit(1)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()
