"""`pipeline analyze STORE`: the statistical tables and the stability margins, in STORE/analysis/."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa

from analysis.stored import load
from analysis.tables import Analysis, analyze
from pipeline.commands import Print
from pipeline.commands.status import open_store
from pipeline.expand.cases import run_ids
from pipeline.errors import SpecError
from pipeline.spec.load import load_spec
from pipeline.store.inventory import take_inventory
from pipeline.store.store import Store, atomic_write_bytes, atomic_write_table


ALWAYS = ("summary.csv", "failure_drivers.csv")  # written even when empty (docs/spec.md, "The command line")


def write_analysis(store: Store, result: Analysis) -> list[Path]:
    """Write every table (CSV) and the margins (Parquet) atomically; return their paths."""
    store.analysis.mkdir(parents=True, exist_ok=True)
    written = []
    for name, df in result.files().items():
        if not df.empty or name in ALWAYS:
            path = store.analysis / name
            atomic_write_bytes(path, df.to_csv(index=False).encode())
            written.append(path)
    path = store.analysis / "margins.parquet"
    atomic_write_table(pa.Table.from_pandas(result.margins, preserve_index=False), path)
    written.append(path)
    return written


def headline(result: Analysis) -> list[str]:
    """A few lines a reviewer reads first: outcomes per case, the requirements some runs could not
    be judged on and the loops that miss margins."""
    s = result.summary
    missed = f"{int(s['n_no_touchdown'].sum())} no touchdown, " if s["n_no_touchdown"].sum() else ""
    lines = [f"{result.name}: {len(result.runs)} runs in {len(s)} cases; "
             f"{int(s['n_diverged'].sum())} diverged, {missed}{int(s['n_error'].sum())} errors"]
    lines += [f"P(safe landing) {r['p_safe']:.4g} [{r['p_safe_lo']:.4g}, {r['p_safe_hi']:.4g}], within "
              f"{r['landing_radius_m']:g} m {r['p_within']:.4g} ({label}; landing.csv)"
              for label, r in landing_rows(result)]
    for column in (c for c in s if c.startswith("n_not_judged_") and s[c].sum() > 0):
        lines.append(f"{column.removeprefix('n_not_judged_')}: not judged on {int(s[column].sum())} runs, whose "
                     "metric is empty (n_not_judged in summary.csv)")
    m = result.margins
    if not m.empty:
        per_loop = m.groupby("loop")["meets_requirement"].mean()
        lines.append("loops meeting GM/PM requirements: " + ", ".join(f"{k} {v:.0%}" for k, v in per_loop.items()))
        burning = m[m["meets_requirement_end"].notna()] if "meets_requirement_end" in m else m.iloc[:0]
        if not burning.empty:  # fuel_depletion: the same loops at the end mass
            per_loop = burning.groupby("loop")["meets_requirement_end"].apply(lambda s: s.astype(bool).mean())
            lines.append("at the end mass (fuel burnt): " + ", ".join(f"{k} {v:.0%}" for k, v in per_loop.items()))
    return lines


def landing_rows(result: Analysis) -> list[tuple[str, dict]]:
    """Each descent case's row of landing.csv with its label (the swept values)."""
    table = result.landing
    return [(result.label(r), r) for r in table.to_dict("records")]


def analyze_store(store_dir: str | Path, jobs: int = 2, say: Print = print) -> Analysis:
    """Compute and write the analysis of a store; print what was written."""
    store = open_store(store_dir)
    runs = load(store.root)
    if runs.empty:
        version = store.code_version()
        inventory = take_inventory(store.scan(), run_ids(load_spec(store.spec_path)), version)
        stale = f"; {inventory.stale} rows of another code version are stale" if inventory.stale else ""
        raise SpecError(store.root, None, f"holds no runs of its study at code version {version} yet{stale} "
                                          "(pipeline run first)")
    result = analyze(store.root, jobs, runs)
    for path in write_analysis(store, result):
        say(f"wrote {path}")
    for line in headline(result):
        say(line)
    return result
