"""`pipeline analyze` of N distinct plants against N x 6 bare python-control calls. Run by hand:

    python benchmarks/bench_margins.py            # N = 600 and 3000
    python benchmarks/bench_margins.py --n 10000

For each N: a store of N runs, every run its own plant (mass and per-axis
inertia dispersed; short runs, since only the margins are timed); the wall
time of a whole `pipeline analyze` process on it (two cores: load, every table,
all six loops' margins, files written); and, in this process, the floor: one
`control.stability_margins` call per loop on the same loops' transfer
functions. Prints both and their ratio (target <= 0.7, issue 8).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import control
import numpy as np
from scipy import signal

from analysis.margins.linearise import run_loops
from analysis.margins.table import ENGINE_COLUMNS, PLANT_COLUMNS
from analysis.stored import load

SPEC = """
[study]
name = "margins"
seed = 8
replicates = {n}
[simulation]
duration_s = 0.2
[noise]
snr_db = 60.0
[dispersions]
mass_scale = {{ dist = "uniform", low = 0.8, high = 1.2 }}
inertia_scale = {{ dist = "truncnorm", mean = 1.0, std = 0.1, low = 0.7, high = 1.3, per_axis = true }}
"""


def pipeline(*args: str) -> float:
    """Wall seconds of a `pipeline` command in a fresh process."""
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pipeline.cli", *args], check=True, capture_output=True)
    return time.perf_counter() - t


def floor_seconds(store: Path) -> tuple[float, int]:
    """Seconds of one bare ``stability_margins`` call per loop of the store's plants, and the loops."""
    plants = load(store)[PLANT_COLUMNS + ENGINE_COLUMNS].drop_duplicates().to_dict("records")
    tfs = []
    for p in plants:
        for loop in run_loops(p).values():
            num, den = signal.ss2tf(loop.A, loop.B, loop.K, np.zeros((1, 1)))
            tfs.append(control.tf(num[0], den, dt=loop.T))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t = time.perf_counter()
        for tf in tfs:
            control.stability_margins(tf)
        return time.perf_counter() - t, len(tfs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[600, 3000], help="distinct plants")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.n:
            spec = Path(tmp) / f"margins{n}.toml"
            spec.write_text(SPEC.format(n=n))
            store = Path(tmp) / f"store{n}"
            pipeline("run", str(spec), "--store", str(store), "--quiet")
            analyze = min(pipeline("analyze", str(store)) for _ in range(2))
            floor, loops = floor_seconds(store)
            print(f"{n} plants ({loops} loops): pipeline analyze {analyze:.2f} s (whole process, 2 cores); "
                  f"bare stability_margins calls {floor:.2f} s; ratio {analyze / floor:.2f} (target <= 0.7)")


if __name__ == "__main__":
    main()
