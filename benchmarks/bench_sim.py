"""Simulator speed and step-size accuracy. Run by hand: ``python benchmarks/bench_sim.py``.

Prints compile time (cold and cached start of a fresh process), seconds per
100 s run and steps per second for each controller with and without noise at
5000 and 1000 Hz, and how the MSE moves with the dynamics rate.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

from pipeline.sim import RunParams, simulate

CONTROLLERS = ("linear", "geometric", "weighted_geometric")
TARGET_S = 0.09
FIRST_RUN = ("import time; t = time.perf_counter(); from pipeline.sim import RunParams, simulate; "
             "simulate(RunParams(duration_s=1.0)); print(time.perf_counter() - t)")


def fresh_process_seconds(cache_dir: str) -> float:
    """Import + first run in a new interpreter whose numba cache is ``cache_dir``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", FIRST_RUN], env=env, capture_output=True, text=True,
                         check=True)
    return float(out.stdout.strip())


def best_of(p: RunParams, repeats: int = 7) -> float:
    """Fastest wall time of one run out of ``repeats`` (one core)."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        simulate(p)
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    with tempfile.TemporaryDirectory() as cache:
        cold = fresh_process_seconds(cache)
        warm = fresh_process_seconds(cache)
    print(f"fresh process, import + first run: cold cache {cold:.1f} s (compile), cached {warm:.2f} s")

    print(f"\n{'controller':20} {'noise':>6} {'Hz':>5} {'s/run':>8} {'Msteps/s':>9}  target <= {TARGET_S} s")
    for hz in (5000, 1000):
        for controller in CONTROLLERS:
            for snr in (float("inf"), 60.0):
                p = RunParams(controller=controller, dynamics_hz=hz, sensor_snr_db=snr,
                              thruster_snr_db=snr)
                s = best_of(p)
                steps = p.duration_s * hz
                flag = "" if hz != 5000 or s <= TARGET_S else "  OVER TARGET"
                print(f"{controller:20} {'on' if snr < 1e9 else 'off':>6} {hz:>5} {s:8.4f} "
                      f"{steps / s / 1e6:9.2f}{flag}")

    print("\nMSE against dynamics rate (noise-free circle); relative change from 5000 Hz")
    for controller in CONTROLLERS:
        ref = simulate(RunParams(controller=controller)).metrics
        for hz in (5000, 2000, 1000, 500):
            m = simulate(RunParams(controller=controller, dynamics_hz=hz)).metrics
            rel = "  ".join(f"{k} {m[k]:.5g} ({(m[k] - ref[k]) / ref[k]:+.1e})"
                            for k in ("mse_x", "mse_y", "mse_z"))
            print(f"{controller:20} {hz:>5} Hz  {rel}")


if __name__ == "__main__":
    main()
