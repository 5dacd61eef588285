"""`pipeline run SPEC`: run what the store is missing, then print a summary per case."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import pandas as pd

from pipeline.execute.runner import execute
from pipeline.expand.runs import case_label, cases, estimated_seconds, expand
from pipeline.spec.load import Spec, SpecError, load_spec, resolved_document
from pipeline.store.store import Store

Print = Callable[[str], None]


def default_store(spec: Spec) -> Path:
    """data/<name>/ under the working folder."""
    return Path("data") / spec.name


def flatten(doc: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested TOML document as {"table.key": value}."""
    out: dict[str, Any] = {}
    for k, v in doc.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def check_frozen(store: Store, spec: Spec, say: Print) -> None:
    """Freeze the spec on first use; later, accept it only if it keeps every stored run's id."""
    new_doc = resolved_document(spec)
    if not store.exists():
        store.freeze(new_doc)
        return
    frozen = load_spec(store.spec_path)
    old_doc = resolved_document(frozen)
    if old_doc == new_doc:
        return
    old_ids = {r.run_id for r in expand(frozen)}
    new_ids = {r.run_id for r in expand(spec)}
    old_flat, new_flat = flatten(old_doc), flatten(new_doc)
    changed = sorted(k for k in old_flat.keys() | new_flat.keys() if old_flat.get(k) != new_flat.get(k))
    if not old_ids <= new_ids:
        raise SpecError(spec.path, changed[0],
                        f"differs from the study frozen in {store.spec_path} (changed: {', '.join(changed)}), "
                        f"which would change {len(old_ids - new_ids)} of its runs; only adding runs "
                        "(more replicates, more sweep values) is allowed; use --store for a new store")
    store.freeze(new_doc)
    say(f"spec adds {len(new_ids - old_ids)} runs to the frozen study (changed: {', '.join(changed)})")


def summary_table(spec: Spec, rows: pd.DataFrame) -> pd.DataFrame:
    """Per case: runs stored, ok / diverged / error counts and mean MSE x, y, z."""
    labels = {case_id: case_label(case) for case_id, case in cases(spec)}
    rows = rows[rows["case_id"].isin(labels)]
    g = rows.groupby("case_id", sort=False)
    out = pd.DataFrame({"n": g.size()})
    for status in ("ok", "diverged", "error"):
        out[status] = g["status"].apply(lambda s, status=status: int((s == status).sum()))
    for m in ("mse_x", "mse_y", "mse_z"):
        out[m] = g[m].mean()
    out = out.loc[[c for c in labels if c in out.index]]
    out.index = pd.Index([labels[c] for c in out.index], name="case")
    return out


def run_study(spec_path: str | Path, store_dir: str | Path | None = None, jobs: int = 2,
              backend: str = "loky", scheduler: str | None = None, quiet: bool = False,
              say: Print = print) -> Store:
    """Run every missing run of the spec into its store and print the summary; return the store.

    Runs are expanded as the workers take them, so memory does not grow with the study.
    """
    spec = load_spec(spec_path)
    store = Store(store_dir or default_store(spec))
    with store.locked():
        check_frozen(store, spec, say)
        store.remove_temporaries()
        scan = store.scan()
        for path, why in scan.corrupt:
            say(f"corrupt chunk {path.name} ({why}): moved to {store.quarantine(path).name}; its runs are redone")
        total = spec.replicates * len(spec.case_values())
        todo = total - len(scan.run_ids)  # a store holds only runs of its (frozen) spec
        where = f"the dask cluster at {scheduler}" if backend == "dask" else f"{jobs} worker(s)"
        say(f"{spec.name}: {total} runs, {len(scan.run_ids)} already stored, running {todo} on {where}")
        if todo:
            missing = (r for r in expand(spec) if r.run_id not in scan.run_ids)
            execute(missing, todo, estimated_seconds(spec) / total, store, spec.trace_hz, jobs, backend,
                    scheduler, quiet)
    with pd.option_context("display.width", 160, "display.max_columns", 20,
                           "display.float_format", "{:.4g}".format):
        rows = store.read_runs(["case_id", "status", "mse_x", "mse_y", "mse_z"])
        say(summary_table(spec, rows).to_string())
    say(f"store: {store.root}")
    return store
