"""Pipeline speed as ratios, overhead, parallel speed-up, memory and the main study's wall time.
Run by hand:

    python benchmarks/bench_pipeline.py            # everything (a few minutes)
    python benchmarks/bench_pipeline.py --no-snr   # without the studies/snr.toml run

Prints: a whole 240-run `pipeline run --jobs 2` against the floor loop of
bench_sim.py, run in this process (target <= 0.8), with the default thread engine
and with loky worker processes; overhead per run (expand + dispatch + store)
against compute; 1-job vs 2-job throughput with the kernel loaded (target >= 1.8x)
and the one-off start-up; the parent's memory through 60,000 runs (flat once the
first batches are in flight); and the wall time of studies/snr.toml.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from pipeline.cli import ARROW_POOL

os.environ.setdefault(*ARROW_POOL)  # as `pipeline` sets it, before pyarrow loads

import pandas as pd  # noqa: E402
import psutil  # noqa: E402

from bench_sim import FLOOR_ARGS, floor_rk4, floor_seconds  # noqa: E402
from pipeline.commands.run import run_study  # noqa: E402
from pipeline.expand.cases import expand  # noqa: E402
from pipeline.spec import load_spec  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SPEC = """
[study]
name = "bench"
seed = 5
replicates = {replicates}
[simulation]
duration_s = {duration}
[sweep]
controller = ["linear", "geometric", "weighted_geometric"]
kp_z = [0.64, 0.5]
[dispersions]
mass_scale = {{ dist = "uniform", low = 0.9, high = 1.1 }}
[noise]
snr_db = 60.0
"""
def spec_file(folder: Path, replicates: int, duration: float) -> Path:
    """A study of 6 cases (3 controllers x 2 kp_z) x ``replicates`` runs of ``duration`` s."""
    path = folder / f"bench-{replicates}-{duration}.toml"
    path.write_text(SPEC.format(replicates=replicates, duration=duration))
    return path


def timed_run(spec: Path, store: Path, jobs: int, backend: str = "threads") -> float:
    """Wall seconds of `pipeline run` in a fresh process (all its start-up included)."""
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pipeline.cli", "run", str(spec), "--store", str(store),
                    "--jobs", str(jobs), "--backend", backend, "--quiet"], check=True, capture_output=True)
    return time.perf_counter() - t


def overhead(folder: Path) -> None:
    """Per-run cost of expand + dispatch + store, apart from the fixed cost of a study.

    Two studies of 20 s runs (kernel loaded): the difference of their (wall x 2 - compute)
    over the difference of their run counts is the per-run overhead.
    """
    t = time.perf_counter()
    runs = list(expand(load_spec(spec_file(folder, 100, 20.0))))
    expand_s = (time.perf_counter() - t) / len(runs)
    in_process_wall(spec_file(folder, 2, 1.0), folder / "warm", 2)
    extra, compute = {}, {}
    for replicates in (50, 300):
        store = folder / f"overhead{replicates}"
        wall = in_process_wall(spec_file(folder, replicates, 20.0), store, 2)
        compute[replicates] = pd.read_parquet(store / "runs")["wall_s"].sum()
        extra[replicates] = 2 * wall - compute[replicates]
    per_run = (extra[300] - extra[50]) / (6 * 250)
    per_run_compute = (compute[300] - compute[50]) / (6 * 250)
    print(f"overhead: expand {expand_s * 1e3:.3f} ms/run; expand + dispatch + store {per_run * 1e3:.2f} ms/run "
          f"= {per_run / per_run_compute:.1%} of a 20 s run's compute ({per_run / (5 * per_run_compute):.1%} "
          f"of a 100 s run's); fixed per study {extra[50] - 300 * per_run:.2f} s (spec, scan, summary)")


def in_process_wall(spec: Path, store: Path, jobs: int) -> float:
    """Wall seconds of run_study in this process (the kernel stays loaded between calls)."""
    t = time.perf_counter()
    run_study(spec, store, jobs=jobs, quiet=True, say=lambda s: None)
    return time.perf_counter() - t


def floor_loops(n: int) -> float:
    """In a worker process: seconds of ``n`` floor loops of 500,000 steps (compiled first)."""
    floor_rk4(10, 2e-4, *FLOOR_ARGS)
    t = time.perf_counter()
    for _ in range(n):
        floor_rk4(500_000, 2e-4, *FLOOR_ARGS)
    return time.perf_counter() - t


def floor_scaling(n: int = 40, repeats: int = 3) -> float:
    """Throughput of the floor loop in two processes at once over one (best of ``repeats``): what two
    cores of this machine give a compute-bound loop that shares nothing."""
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(floor_loops, [1, 1])
        one = min(pool.apply(floor_loops, (n,)) for _ in range(repeats))
        two = min(max(pool.map(floor_loops, [n, n])) for _ in range(repeats))
    return 2 * one / two


def speedup(folder: Path) -> None:
    """Steady-state throughput of 2 threads over 1 (kernel loaded), and the one-off start-up of a
    fresh process."""
    warm = spec_file(folder, 2, 1.0)
    spec = spec_file(folder, 40, 100.0)
    n = 6 * 40
    rates = {}
    for jobs in (1, 2):
        in_process_wall(warm, folder / f"warm{jobs}", jobs)
        rates[jobs] = n / in_process_wall(spec, folder / f"jobs{jobs}", jobs)
    ceiling = floor_scaling()
    print(f"throughput ({n} runs of 100 s, kernel loaded): 1 job {rates[1]:.2f} runs/s, "
          f"2 jobs {rates[2]:.2f} runs/s -> {rates[2] / rates[1]:.2f}x (target >= 1.8x); the floor loop "
          f"itself scales {ceiling:.2f}x from one process to two on this machine (the ceiling)")
    cold = timed_run(warm, folder / "cold", 2)
    print(f"one-off start-up: a fresh `pipeline run` of 12 one-second runs takes {cold:.1f} s "
          "(interpreter, imports, loading the compiled kernel)")


def study_ratio(folder: Path, repeats: int = 3) -> None:
    """A whole `pipeline run --jobs 2` of 240 runs of 100 s at 5000 Hz (warm cache), against the
    floor: the bare RK4 loop's time for those 240 runs, shared by two cores (target <= 0.8, issue 8);
    with the thread engine (the default) and with loky worker processes. The floor is measured
    before each study; the ratio takes the fastest of each (noise on this machine only adds time)."""
    timed_run(spec_file(folder, 2, 1.0), folder / "warm-cache", 2)  # the compiled cache exists
    spec = spec_file(folder, 40, 100.0)
    for backend in ("threads", "loky"):
        floors, walls = [], []
        for i in range(repeats):
            floors.append(floor_seconds(500_000, 2e-4))
            walls.append(timed_run(spec, folder / f"study-{backend}{i}", 2, backend))
        share = 240 * min(floors) / 2
        print(f"study, --backend {backend}: 240 runs of 100 s in {min(walls):.2f} s (whole process, best of "
              f"{repeats}: {', '.join(f'{w:.2f}' for w in walls)}) against 240 x floor / 2 = {share:.2f} s "
              f"-> ratio {min(walls) / share:.2f} (target <= 0.8)")


def memory_while_running(spec: Path, store: Path) -> tuple[list[float], float]:
    """The parent's resident MB sampled while the runs execute, and its MB after the summary."""
    import pipeline.commands.run as run_command

    process, samples, running, stop = psutil.Process(), [], threading.Event(), threading.Event()
    execute = run_command.execute

    def watched(*args, **kwargs):
        running.set()
        try:
            return execute(*args, **kwargs)
        finally:
            running.clear()

    def sample() -> None:
        while not stop.is_set():
            if running.is_set():
                samples.append(process.memory_info().rss / 2**20)
            time.sleep(0.1)

    thread = threading.Thread(target=sample)
    thread.start()
    run_command.execute = watched
    try:
        in_process_wall(spec, store, 2)
    finally:
        run_command.execute = execute
        stop.set()
        thread.join()
    return samples, process.memory_info().rss / 2**20


def memory(folder: Path) -> None:
    """The parent's memory through the execution of 60,000 runs of 1 s: it fills while the first
    batches are in flight, then must stay flat (the summary after the runs reads every row)."""
    samples, after = memory_while_running(spec_file(folder, 10_000, 1.0), folder / "memory")
    at = {f: samples[int(f * (len(samples) - 1))] for f in (0.0, 0.25, 0.5, 0.75, 1.0)}
    print("parent memory through 60,000 runs: " + ", ".join(f"{int(f * 100)}% {mb:.0f} MB" for f, mb in at.items())
          + f"; peak {max(samples):.0f} MB -> growth from 25% to the end {at[1.0] - at[0.25]:+.0f} MB (flat = 0); "
          f"{after:.0f} MB after the summary of the 60,000 rows")


def snr_wall(folder: Path) -> None:
    """Wall time of the main study on two threads (the default)."""
    wall = timed_run(REPO / "studies" / "snr.toml", folder / "snr", 2)
    print(f"studies/snr.toml: 2103 runs in {wall:.0f} s on 2 threads")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-snr", action="store_true", help="skip the studies/snr.toml wall time")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        study_ratio(folder)
        overhead(folder)
        speedup(folder)
        memory(folder)
        if not args.no_snr:
            snr_wall(folder)


if __name__ == "__main__":
    main()
