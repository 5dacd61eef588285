"""What a worker process does with a batch of runs: simulate each, never raise."""

from __future__ import annotations

import os
import signal
import threading
import time

import pandas as pd
from threadpoolctl import threadpool_limits

from pipeline.expand.run import Run
from pipeline.sim.simulate import RunResult, simulate
from pipeline.store.columns import run_row

Outcome = tuple[dict, pd.DataFrame | None]  # (stored row, trace or None)


def run_one(run: Run, trace_hz: int) -> Outcome:
    """Simulate one run; an exception becomes an ``error`` row with its message."""
    if run.params is None:
        return run_row(run, None, run.problem, 0.0), None
    start = time.perf_counter()
    try:
        result: RunResult = simulate(run.params, trace_hz if run.keep_trace else 0)
    except Exception as err:  # a failing run is data: record it, keep the study going
        return run_row(run, None, f"{type(err).__name__}: {err}", time.perf_counter() - start), None
    return run_row(run, result, "", time.perf_counter() - start), result.trace


def run_batch(runs: list[Run], trace_hz: int, parent: int | None = None) -> list[Outcome]:
    """Simulate a batch with BLAS pinned to one thread (one core per worker). ``parent`` is the
    pid of the `pipeline run` that owns this worker process (loky), if it is one."""
    if parent is not None and parent != os.getpid():
        tie_to_parent(parent)
    with threadpool_limits(limits=1):
        return [run_one(run, trace_hz) for run in runs]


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
