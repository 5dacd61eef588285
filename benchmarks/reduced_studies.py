"""Run every study in studies/ at a reduced size into one folder, and analyze each store.

The stores made before and after a change that must not alter behaviour are compared by
``benchmarks/same_rows.py``. Sizes are cut (replicates, samples, budgets, flight time) so that
all of studies/ runs in minutes; every design, sweep and dispersion of the spec is kept.

    python benchmarks/reduced_studies.py OUT [--only NAME ...]

It exits 1, naming them, when any study's run or analyze did not exit 0 (.ci/run runs it on a
fresh environment: every study of studies/ must run and analyze there).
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
    (the default 100 s when it gives none) too, but a descent's: it ends at touchdown, and a flight
    cut short of the nominal touchdown is refused."""
    spec.setdefault("simulation", {}).setdefault("duration_s", 100.0)
    descent = spec.get("trajectory", {}).get("kind") == "descent"
    for (table, key), most in CUTS.items():
        if descent and (table, key) == ("simulation", "duration_s"):
            continue
        if key in spec.get(table, {}):
            spec[table][key] = min(spec[table][key], most)
    return spec


def run_study(path: Path, out: Path) -> bool:
    """Write the reduced spec beside its store, run it on two threads and analyze it; whether
    both exited 0."""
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
            return False
    return True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--only", nargs="*", help="study file stems (default: every study)")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    failed = [p.stem for p in sorted(STUDIES.glob("*.toml")) if (not a.only or p.stem in a.only)
              and not run_study(p, a.out)]
    if failed:
        sys.exit(f"failed: {', '.join(failed)}")


if __name__ == "__main__":
    main()
