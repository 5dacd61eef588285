"""`pipeline status STORE`: done / missing / diverged / errors, stale rows and unreadable chunks."""

from __future__ import annotations

from pathlib import Path

from pipeline.commands import Print
from pipeline.expand.runs import run_ids
from pipeline.spec.load import SpecError, load_spec
from pipeline.store.inventory import take_inventory
from pipeline.store.store import Store
from pipeline.version import CODE_VERSION


def open_store(store_dir: str | Path) -> Store:
    """A store that holds a frozen study, or a SpecError that says what the folder lacks."""
    store = Store(store_dir)
    if not store.exists():
        raise SpecError(store.root, None, "is not a result store (no study.toml)")
    return store


def store_status(store_dir: str | Path, say: Print = print) -> dict[str, int]:
    """Print and return the counts of the store's runs by state: rows of the frozen spec made by
    the code version study.toml records (the rows `analyze` reads)."""
    store = open_store(store_dir)
    spec = load_spec(store.spec_path)
    version = store.code_version()
    stored = store.scan()
    inv = take_inventory(stored, run_ids(spec), version)
    counts = {"expected": len(inv.expected), "done": len(inv.done), "missing": len(inv.missing),
              **{s: inv.statuses.get(s, 0) for s in ("ok", "diverged", "error")},
              "stale": inv.stale, "foreign": inv.foreign, "corrupt_files": len(stored.corrupt)}
    say(f"store {store.root} ({spec.name}, code version {version}): "
        + ", ".join(f"{k} {v}" for k, v in counts.items()))
    if version != CODE_VERSION:
        say(f"this code is version {CODE_VERSION}: `pipeline run --rerun-stale` sets the store's rows "
            "aside and redoes them; `pipeline analyze` reads them as they are")
    if inv.stale:
        say(f"{inv.stale} rows of code version {', '.join(inv.stale_versions)} are stale: not counted, "
            "not analyzed; `pipeline run --rerun-stale` sets them aside")
    if inv.foreign:
        say(f"{inv.foreign} rows are no run of the frozen spec: not counted, not analyzed")
    for path, why in stored.corrupt:
        say(f"corrupt chunk {path.name}: {why}; `pipeline run` will set it aside and redo its runs")
    return counts
