"""Run every study in studies/ at a reduced size into one folder, and analyze each store.

The stores made before and after a change that must not alter behaviour are compared by
``benchmarks/same_rows.py``. Sizes are cut (replicates, samples, budgets, flight time) so that
all of studies/ runs in minutes; every design, sweep and dispersion of the spec is kept.

    python benchmarks/reduced_studies.py OUT [--only NAME ...]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tomllib
from pathlib import Path

import tomli_w

STUDIES = Path(__file__).resolve().parent.parent / "studies"
CUTS = {  # (table, key): the largest value kept
    ("study", "replicates"): 3,
    ("simulation", "duration_s"): 45.0,
    ("sensitivity", "n"): 8,
    ("stopping", "batch"): 10,
    ("stopping", "max_replicates"): 30,
    ("rare_event", "samples_per_level"): 40,
    ("rare_event", "max_levels"): 3,
    ("rare_event", "replications"): 2,
    ("rare_event", "samples"): 60,
    ("rare_event", "search_budget"): 80,
    ("worst_case", "budget"): 40,
}


def reduced(spec: dict) -> dict:
    """The spec with every size in CUTS that it gives cut to at most its value, and its flight time
    (the default 100 s when it gives none) too."""
    spec.setdefault("simulation", {}).setdefault("duration_s", 100.0)
    for (table, key), most in CUTS.items():
        if key in spec.get(table, {}):
            spec[table][key] = min(spec[table][key], most)
    return spec


def run_study(path: Path, out: Path) -> None:
    """Write the reduced spec beside its store, run it on two threads and analyze it."""
    with open(path, "rb") as f:
        spec = reduced(tomllib.load(f))
    reduced_path = out / path.name
    reduced_path.write_bytes(tomli_w.dumps(spec).encode())
    store = out / path.stem
    for args in (["run", str(reduced_path), "--store", str(store), "--quiet"], ["analyze", str(store)]):
        done = subprocess.run([sys.executable, "-m", "pipeline.cli", *args], capture_output=True, text=True)
        print(f"{path.stem}: pipeline {args[0]} exit {done.returncode}", flush=True)
        if done.returncode != 0:
            print(done.stderr[-2000:], file=sys.stderr)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--only", nargs="*", help="study file stems (default: every study)")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    for path in sorted(STUDIES.glob("*.toml")):
        if not a.only or path.stem in a.only:
            run_study(path, a.out)


if __name__ == "__main__":
    main()
