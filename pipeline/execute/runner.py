"""Stage 3: run batches of runs through joblib (threads or loky processes here, or a dask cluster).

Results stream back as batches finish and are written in chunks, so memory
stays flat however many runs a study has, and a kill loses only the chunk in
the making.
"""

from __future__ import annotations

import itertools
import math
import os
import time
from contextlib import ExitStack
from typing import TYPE_CHECKING, Iterable, Iterator

from joblib import Parallel, delayed, parallel_config
from threadpoolctl import threadpool_limits

from pipeline.execute import interrupts
from pipeline.execute.progress import progress
from pipeline.execute.loading import LOADING
from pipeline.execute.tasks import run_batch, run_batch_here
from pipeline.expand.run import Run
from pipeline.sim.lanes import W
from pipeline.store.columns import table
from pipeline.store.store import Store
from pipeline.errors import VersionMismatch
from pipeline.version import CODE_VERSION

if TYPE_CHECKING:
    from pipeline.execute.worker import Outcome

BATCH_SECONDS = 0.5  # compute per dispatched task: a dispatch's ~2 ms (loky) is then < 1%
CHUNK_ROWS = 500  # rows per Parquet chunk at most
CHUNK_SECONDS = 10.0  # and at least one chunk this often, so a kill loses little


def batch_size(n_runs: int, run_seconds: float, jobs: int) -> int:
    """Runs per task: about BATCH_SECONDS of compute, yet at least eight tasks per worker (a core
    that the last task leaves idle waits little), in whole batches of W lanes (the kernel flies W
    runs side by side) unless the study is smaller."""
    wanted = math.ceil(BATCH_SECONDS / max(run_seconds, 1e-6))
    size = max(1, min(wanted, n_runs // (8 * jobs)))
    return size if size < W else size // W * W


def batches(runs: Iterable[Run], size: int) -> Iterator[list[Run]]:
    """Consecutive lists of ``size`` runs, taken from the iterable as they are needed."""
    it = iter(runs)
    while batch := list(itertools.islice(it, size)):
        yield batch


class ChunkWriter:
    """Buffers finished rows and writes them as whole Parquet chunks; traces go straight out."""

    def __init__(self, store: Store) -> None:
        self.store = store
        self.rows: list[dict] = []
        self.last = time.monotonic()
        self.written = 0

    def add(self, outcomes: list[Outcome]) -> None:
        """Take a finished batch; write a chunk when enough rows or time have gathered. A batch
        made by another code version (a dask worker with other sources) stops the study."""
        versions = {row["code_version"] for row, _ in outcomes} - {CODE_VERSION}
        if versions:
            raise VersionMismatch(f"a worker runs code version {', '.join(sorted(versions))}, this "
                                     f"pipeline {CODE_VERSION}: install the same sources on every worker")
        for row, trace in outcomes:
            if trace is not None:
                self.store.write_trace(row["run_id"], trace)
            self.rows.append(row)
        if len(self.rows) >= CHUNK_ROWS or time.monotonic() - self.last >= CHUNK_SECONDS:
            self.flush()

    def flush(self) -> None:
        """Write what is buffered as one chunk."""
        rows, self.rows = self.rows, []  # taken first: an interrupt during the write never writes them twice
        if rows:
            self.store.write_rows(table(rows))
            self.written += len(rows)
        self.last = time.monotonic()


def backend_config(stack: ExitStack, backend: str, jobs: int, scheduler: str | None) -> None:
    """Enter joblib's configuration for ``jobs`` threads (BLAS pinned to one thread meanwhile),
    ``jobs`` loky processes or an existing dask cluster."""
    if backend == "threads":
        with LOADING:  # threadpoolctl scans the loaded libraries: never while the warm-up imports
            limits = threadpool_limits(limits=1)
        stack.enter_context(limits)
        stack.enter_context(parallel_config(backend="threading", n_jobs=jobs))
    elif backend == "loky":
        stack.enter_context(parallel_config(backend="loky", n_jobs=jobs, inner_max_num_threads=1))
    elif backend == "dask":
        from dask.distributed import Client  # the optional `dask` extra

        stack.enter_context(Client(scheduler))
        stack.enter_context(parallel_config(backend="dask", n_jobs=-1))
    else:
        raise ValueError(f"backend must be threads, loky or dask, got {backend!r}")


def execute(runs: Iterable[Run], n_runs: int, run_seconds: float, store: Store, trace_hz: int,
            jobs: int = 2, backend: str = "threads", scheduler: str | None = None, quiet: bool = False) -> int:
    """Run ``n_runs`` runs (about ``run_seconds`` each), writing rows and kept traces to the store;
    return the rows written. A Ctrl-C stops the dispatch of batches; those in flight finish and are
    written, then KeyboardInterrupt (``interrupts.flying``)."""
    writer = ChunkWriter(store)
    size = batch_size(n_runs, run_seconds, jobs)
    with interrupts.flying() as interrupted, ExitStack() as stack, progress(n_runs, quiet) as bar:
        backend_config(stack, backend, jobs, scheduler)
        todo = itertools.takewhile(lambda _: not interrupted(), batches(runs, size))
        if backend == "threads":
            tasks = (delayed(run_batch_here)(b, trace_hz) for b in todo)
        else:
            parent = os.getpid() if backend == "loky" else None  # dask workers outlive a client
            tasks = (delayed(run_batch)(b, trace_hz, parent) for b in todo)
        # one task per dispatch (its size is chosen above): joblib's automatic grouping of quick tasks
        # would put more runs in flight, which a Ctrl-C then waits for
        results = Parallel(return_as="generator_unordered", batch_size=1)(tasks)
        try:
            for outcomes in results:
                writer.add(outcomes)
                bar.update(len(outcomes))
        finally:
            writer.flush()
    return writer.written
