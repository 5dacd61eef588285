"""What joblib runs for a batch of runs, and the early warm-up of whoever will run it.

The thread engine (the default on this machine) flies batches in threads of
the `pipeline run` process itself: the compiled kernel releases the GIL, so
two threads use two cores, and nothing pays a second interpreter's start.
``start_warmup`` loads the kernel from numba's cache in a background thread
while the parent reads its spec, then pandas (for the summary), usually while
the first batches fly. Worker processes (loky, dask) import the
worker's code only when they call ``run_batch``, so that parent never loads
the kernel; a loky worker's first run costs it about a second (its imports
and the kernel), which ``start_workers`` asks of the pool at once.
"""

from __future__ import annotations

import os
import threading
from types import ModuleType
from typing import TYPE_CHECKING

from pipeline.execute.loading import LOADING

if TYPE_CHECKING:
    from pipeline.execute.worker import Outcome
    from pipeline.expand.run import Run


def worker_module() -> ModuleType:
    """``pipeline.execute.worker``, imported (numba and the simulator with it) under ``LOADING``."""
    with LOADING:
        from pipeline.execute import worker

    return worker


def run_batch(runs: list[Run], trace_hz: int, parent: int | None = None) -> list[Outcome]:
    """In a worker: ``worker.run_batch`` (simulate a batch, never raise)."""
    return worker_module().run_batch(runs, trace_hz, parent)


def run_batch_here(runs: list[Run], trace_hz: int) -> list[Outcome]:
    """In a thread of this process: ``worker.simulate_runs``. The study pinned BLAS to one thread
    around all of its batches (``backend_config``): threadpoolctl sets a library's global thread
    count, which threads entering and leaving their own limits at once would race on."""
    return worker_module().simulate_runs(runs, trace_hz)


def load_kernel() -> None:
    """Import the worker code and load the compiled kernel into this process; then the store
    reader's modules (pyarrow.dataset and pandas, for the summary), which no run waits for."""
    worker_module().ensure_kernel()
    with LOADING:
        import pandas  # noqa: F401
        import pyarrow.dataset  # noqa: F401


def warm(parent: int) -> None:
    """In a worker: tie it to its parent, import the worker code and load the kernel."""
    worker = worker_module()
    worker.tie_to_parent(parent)
    worker.ensure_kernel()


def start_warmup(backend: str, jobs: int) -> threading.Thread | None:
    """Start what the backend's first batch would wait for: the kernel of this process (threads),
    or ``jobs`` warm loky workers; join the thread before the process ends."""
    if backend == "threads":
        thread = threading.Thread(target=load_kernel, name="load-kernel", daemon=True)
        thread.start()
        return thread
    if backend == "loky" and jobs > 1:
        return start_workers(jobs)
    return None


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
