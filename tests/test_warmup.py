"""threadpoolctl's library scans never overlap an import of compiled code in another thread.

A scan holds the dynamic loader's lock while it calls back into Python; an
extension import holds the GIL while dlopen waits for that lock. At numba 0.62
the warm-up's kernel load and a study's BLAS pinning met so in about one
`pipeline run` in three, which then hung for ever (pipeline/execute/loading.py).
"""

import threading
import time
from contextlib import ExitStack

import pytest

from pipeline.execute import runner, tasks, worker
from pipeline.execute.loading import LOADING

HOLD_S = 0.3


def scan_start_while_loading_is_held(monkeypatch, module, scan) -> tuple[float, float]:
    """Hold ``LOADING`` in another thread for HOLD_S (an import in flight), run ``scan``
    meanwhile; return when the lock was let go and when ``module``'s threadpool_limits began."""
    started: list[float] = []
    real = module.threadpool_limits

    def recording(*args, **kwargs):
        started.append(time.monotonic())
        return real(*args, **kwargs)

    monkeypatch.setattr(module, "threadpool_limits", recording)
    held, released = threading.Event(), []

    def importer() -> None:
        with LOADING:
            held.set()
            time.sleep(HOLD_S)
            released.append(time.monotonic())

    thread = threading.Thread(target=importer)
    thread.start()
    held.wait()
    scan()
    thread.join()
    return released[0], started[0]


def test_a_study_pins_blas_only_once_no_import_is_in_flight(monkeypatch):
    def scan() -> None:
        with ExitStack() as stack:
            runner.backend_config(stack, "threads", 2, None)

    released, began = scan_start_while_loading_is_held(monkeypatch, runner, scan)
    assert began >= released


def test_a_worker_pins_blas_only_once_no_import_is_in_flight(monkeypatch):
    released, began = scan_start_while_loading_is_held(
        monkeypatch, worker, lambda: worker.run_batch([], trace_hz=0))
    assert began >= released


@pytest.mark.parametrize("load", [tasks.load_kernel, worker.ensure_kernel])
def test_the_kernel_loads_holding_the_loading_lock(monkeypatch, load):
    """Whoever loads the kernel (the warm-up or a first batch) holds LOADING meanwhile: another
    thread cannot take it."""
    taken_elsewhere: list[bool] = []

    def fly(*args):
        probe = threading.Thread(target=lambda: taken_elsewhere.append(LOADING.acquire(blocking=False)))
        probe.start()
        probe.join()
        return []

    monkeypatch.setattr(worker, "_loaded", threading.Event())
    monkeypatch.setattr(worker, "fly_prepared", fly)
    load()
    assert taken_elsewhere == [False]
