"""Count the `pipeline run`s that hang: start one, SIGKILL it at its first chunk, run it again.

A start or a rerun that has not finished within ``--timeout`` seconds is a hang (the deadlock
of pipeline/execute/loading.py was about one start in three at numba 0.62); its Python stacks
are printed (faulthandler, on SIGABRT).

    python benchmarks/restart_hangs.py [--cycles 6] [--timeout 120]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPEC = """
[study]
name = "restarts"
seed = 11
replicates = 400
[simulation]
duration_s = 4.0
[sweep]
controller = ["linear", "weighted_geometric"]
snr_db = [inf, 40.0]
[dispersions]
mass_scale = { dist = "uniform", low = 0.9, high = 1.1 }
"""
ENV = {**os.environ, "PYTHONFAULTHANDLER": "1"}


def command(spec: Path, store: Path) -> list[str]:
    """`pipeline run` of ``spec`` into ``store``, quiet."""
    return [sys.executable, "-m", "pipeline.cli", "run", str(spec), "--store", str(store), "--quiet"]


def start_then_kill(spec: Path, store: Path, timeout: float) -> bool:
    """Start a run and SIGKILL it once it has stored a chunk; whether it hung before that."""
    proc = subprocess.Popen(command(spec, store), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=ENV, start_new_session=True)
    end = time.monotonic() + timeout
    while not list((store / "runs").glob("part-*.parquet")):
        if proc.poll() is not None:
            raise SystemExit(f"the run ended before its first chunk:\n{proc.communicate()[1]}")
        if time.monotonic() > end:
            proc.send_signal(signal.SIGABRT)
            print(proc.communicate()[1][-4000:])
            return True
        time.sleep(0.02)
    proc.kill()
    proc.wait()
    return False


def rerun(spec: Path, store: Path, timeout: float) -> bool:
    """Resume the killed run; whether it hung."""
    try:
        done = subprocess.run(command(spec, store), capture_output=True, text=True, env=ENV, timeout=timeout)
    except subprocess.TimeoutExpired:
        return True
    if done.returncode:
        raise SystemExit(f"the rerun exited {done.returncode}:\n{done.stderr}")
    return False


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=6)
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds before a start or rerun is a hang")
    a = ap.parse_args()
    hangs = starts = 0
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "spec.toml"
        spec.write_text(SPEC)
        for cycle in range(a.cycles):
            store = Path(tmp) / f"s{cycle}"
            first = start_then_kill(spec, store, a.timeout)
            second = rerun(spec, store, a.timeout)
            hangs, starts = hangs + first + second, starts + 2
            print(f"cycle {cycle}: start {'HUNG' if first else 'ok'}, rerun {'HUNG' if second else 'ok'}", flush=True)
    print(f"{hangs} hangs in {starts} starts")


if __name__ == "__main__":
    main()
