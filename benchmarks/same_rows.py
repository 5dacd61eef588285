"""Compare two folders of stores made by ``benchmarks/reduced_studies.py``, column by column.

Every store's runs (sorted by run id) and every table its analysis wrote (Parquet and CSV) must
be equal value for value, NaN equal to NaN; the columns that say when or by which code version a
row was made are left out. Prints one line per store and exits 1 on the first difference found.
With ``--added-at-defaults`` the AFTER tables may have columns BEFORE lacks, when each holds, in
every row, its parameter's default (a new parameter) or nothing (a new margin column): the change
added what it must without moving a stored number.

    python benchmarks/same_rows.py BEFORE AFTER [--added-at-defaults]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

VOLATILE = {"wall_s", "code_version", "created_utc", "finished_utc", "started_utc", "elapsed_s"}
"""Columns that say when or by what code a row was made, not what it holds."""


def tables(store: Path) -> dict[str, pd.DataFrame]:
    """The store's runs and its analysis tables, by their path in the store."""
    out = {"runs": pd.read_parquet(store / "runs").sort_values("run_id").reset_index(drop=True)}
    for path in sorted((store / "analysis").glob("*")):
        if path.suffix == ".parquet":
            out[f"analysis/{path.name}"] = pd.read_parquet(path)
        elif path.suffix == ".csv":
            out[f"analysis/{path.name}"] = pd.read_csv(path)
    return out


def added_at_defaults(a: pd.DataFrame, b: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """``b`` without the columns ``a`` lacks, and those of them that hold anything but their
    parameter's default (or nothing)."""
    from pipeline.sim.params import RunParams
    from pipeline.store.row import parameter_values

    defaults = parameter_values(RunParams())
    extra = [c for c in b.columns if c not in a.columns]
    moved = [c for c in extra if not (b[c].isna().all() or (c in defaults and (b[c] == defaults[c]).all()))]
    return b[[c for c in b.columns if c in a.columns]], moved


def differences(a: pd.DataFrame, b: pd.DataFrame, allow_added: bool = False) -> list[str]:
    """What differs between two tables: their shape, columns, or the columns whose values differ."""
    if allow_added:
        b, moved = added_at_defaults(a, b)
        if moved:
            return [f"added columns off their defaults: {moved}"]
    if a.shape != b.shape or list(a.columns) != list(b.columns):
        return [f"shape {a.shape} vs {b.shape}, columns {sorted(set(a.columns) ^ set(b.columns))}"]
    out = []
    for col in a.columns:
        if col in VOLATILE:
            continue
        x, y = a[col], b[col]
        same = (x == y) | (x.isna() & y.isna())
        if not bool(same.all()):
            out.append(f"column {col}: {int((~same).sum())} of {len(x)} values differ")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--added-at-defaults", action="store_true",
                    help="AFTER may add columns that hold their parameter's default, or nothing")
    a = ap.parse_args()
    failed = False
    for store in sorted(p for p in a.before.iterdir() if (p / "study.toml").is_file()):
        before, after = tables(store), tables(a.after / store.name)
        found = [f"{name}: {d}" for name in sorted(set(before) | set(after))
                 for d in (["missing on one side"] if name not in before or name not in after
                           else differences(before[name], after[name], a.added_at_defaults))]
        rows = len(before["runs"])
        print(f"{store.name}: {rows} runs, {len(before)} tables: " + ("identical" if not found else "DIFFERENT"))
        for line in found:
            print("   ", line)
        failed |= bool(found)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
