"""Margins of 10,000 runs on this machine (target <= 60 s). Run by hand:

    python benchmarks/bench_margins.py

Two stores of 10,000 runs with dispersed mass and per-axis inertia: a
three-controller study with common random numbers (3,334 distinct plants, the
usual case) and the worst case, every run its own plant. Prints seconds,
distinct plants and loops per second.
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from analysis.margins.table import PLANT_COLUMNS, margins_table
from pipeline.sim import RunParams

N_RUNS = 10_000


def runs_table(n_plants: int, seed: int = 1) -> pd.DataFrame:
    """N_RUNS rows cycling over ``n_plants`` dispersed plants with the nominal gains and rates."""
    rng = np.random.default_rng(seed)
    p = RunParams()
    base = {c: getattr(p, c) for c in PLANT_COLUMNS if hasattr(p, c)}
    plants = pd.DataFrame({
        **{c: np.full(n_plants, v, dtype=float) for c, v in base.items()},
        "mass_scale": rng.uniform(0.8, 1.2, n_plants),
        **{f"inertia_scale_{a}": np.clip(rng.normal(1, 0.1, n_plants), 0.7, 1.3) for a in ("xx", "yy", "zz")},
    })
    rows = plants.iloc[np.arange(N_RUNS) % n_plants].reset_index(drop=True)
    return rows.assign(run_id=[f"r{i:05d}" for i in range(N_RUNS)])


def main() -> None:
    for label, n_plants in (("3 controllers, common random numbers", N_RUNS // 3 + 1),
                            ("every run its own plant", N_RUNS)):
        runs = runs_table(n_plants)
        t = time.perf_counter()
        m = margins_table(runs, jobs=2)
        s = time.perf_counter() - t
        print(f"{label}: {N_RUNS} runs, {n_plants} plants, {len(m)} rows in {s:.1f} s on 2 workers "
              f"({n_plants * 6 / s:.0f} loops/s; target <= 60 s)")


if __name__ == "__main__":
    main()
