"""What the parent sends to worker processes, and the early start of those processes.

The functions here import the worker's code only when a worker calls them, so
the parent never loads the compiled kernel. A worker's first run costs it
about a second: its imports, and loading the kernel from numba's cache.
``start_workers`` asks the loky pool that the study will use for that work at
once, from a thread, before the parent reads its spec; joblib then reuses the
warm workers (same configuration).
"""

from __future__ import annotations

import os
import threading
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pipeline.execute.worker import Outcome
    from pipeline.expand.run import Run


def run_batch(runs: list[Run], trace_hz: int, parent: int | None = None) -> list[Outcome]:
    """In a worker: ``worker.run_batch`` (simulate a batch, never raise)."""
    from pipeline.execute import worker

    return worker.run_batch(runs, trace_hz, parent)


def warm(parent: int) -> None:
    """In a worker: tie it to its parent, import the worker code and load the kernel."""
    from pipeline.execute.worker import tie_to_parent
    from pipeline.sim import RunParams, simulate

    tie_to_parent(parent)
    simulate(RunParams(duration_s=0.01))


def start_workers(jobs: int) -> threading.Thread:
    """Warm ``jobs`` loky workers in the background; join the thread before the process ends."""
    parent = os.getpid()

    def run() -> None:
        from joblib import Parallel, delayed, parallel_config

        with parallel_config(backend="loky", n_jobs=jobs, inner_max_num_threads=1):
            Parallel()(delayed(warm)(parent) for _ in range(jobs))

    thread = threading.Thread(target=run, name="warm-workers", daemon=True)
    thread.start()
    return thread
