"""`pipeline status STORE`: done / missing / diverged / errors, and chunks that cannot be read."""

from __future__ import annotations

from pathlib import Path

from pipeline.commands.run import Print
from pipeline.expand.runs import expand
from pipeline.spec.load import SpecError, load_spec
from pipeline.store.store import Store


def open_store(store_dir: str | Path) -> Store:
    """A store that holds a frozen study, or a SpecError that says what the folder lacks."""
    store = Store(store_dir)
    if not store.exists():
        raise SpecError(store.root, None, "is not a result store (no study.toml)")
    return store


def store_status(store_dir: str | Path, say: Print = print) -> dict[str, int]:
    """Print and return the counts of the store's runs by state."""
    store = open_store(store_dir)
    spec = load_spec(store.spec_path)
    expected = {r.run_id for r in expand(spec)}
    scan = store.scan()
    counts = {"expected": len(expected), "done": len(expected & scan.run_ids),
              "missing": len(expected - scan.run_ids), "corrupt_files": len(scan.corrupt),
              **{s: scan.statuses.get(s, 0) for s in ("ok", "diverged", "error")}}
    say(f"store {store.root} ({spec.name}): " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    for path, why in scan.corrupt:
        say(f"corrupt chunk {path.name}: {why}; `pipeline run` will set it aside and redo its runs")
    return counts
