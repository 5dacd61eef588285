"""`pipeline status STORE`: done / missing / diverged / errors, stale rows and unreadable chunks."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from pipeline.commands import Print
from pipeline.expand.cases import case_label, cases, run_ids
from pipeline.expand.stopping import case_states, limits, run_ids_within
from pipeline.errors import SpecError
from pipeline.spec.load import load_spec
from pipeline.spec.study import Spec
from pipeline.expand.adaptive import progress, stored_rows
from pipeline.store.inventory import STATE_COLUMNS, study_rows, take_inventory, version_rows
from pipeline.store.store import Store, StoredRows
from pipeline.version import CODE_VERSION
from pipeline.vocabulary import RUN_STATUSES


def open_store(store_dir: str | Path) -> Store:
    """A store that holds a frozen study, or a SpecError that says what the folder lacks."""
    store = Store(store_dir)
    if not store.exists():
        raise SpecError(store.root, None, "is not a result store (no study.toml)")
    return store


def store_status(store_dir: str | Path, say: Print = print) -> dict[str, int]:
    """Print and return the counts of the store's runs by state: rows of the frozen spec made by
    the code version study.toml records (the rows `analyze` reads). For a [stopping] study,
    expected counts the runs decided so far (every case up to its next judgement)."""
    store = open_store(store_dir)
    spec = load_spec(store.spec_path)
    version = store.code_version()
    stored = store.scan()
    if spec.adaptive:  # the runs its algorithms asked for so far, and the batches they wait for
        rows = version_rows(store.read_runs(STATE_COLUMNS), version)
        p = progress(spec, stored_rows(rows))
        inv = take_inventory(stored, set(p.asked) | {r.run_id for r in p.next_runs} | other_versions(stored, version),
                             version)
    else:
        inv = take_inventory(stored, run_ids(spec), version)
    missing = len(inv.missing)
    if spec.stopping:
        rows = study_rows(store.read_runs(STATE_COLUMNS), inv.expected, version)
        planned = run_ids_within(spec, limits(case_states(spec, rows)))
        inv, missing = replace(inv, expected=planned | inv.done), len(planned - inv.done)
    counts = {"expected": len(inv.expected), "done": len(inv.done), "missing": missing,
              **{s: inv.statuses.get(s, 0) for s in RUN_STATUSES},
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
        say(f"corrupt chunk {path.name}: {why}; `pipeline run` will set it aside in {store.quarantined} and "
            "redo its runs")
    for path in store.hidden_corrupt():
        say(f"corrupt chunk {path.name}, hidden in runs/ by an older version (duckdb and polars read it): "
            f"`pipeline run` will move it to {store.quarantined}")
    if spec.stopping:
        for line in stopping_lines(spec, store, version):
            say(line)
    return counts


def stopping_lines(spec: Spec, store: Store, version: str) -> list[str]:
    """A line per case of a [stopping] study: open or closed, replicates judged, half-widths."""
    rows = study_rows(store.read_runs(STATE_COLUMNS), run_ids(spec), version)
    labels = {c.case_id: case_label(c.values) for c in cases(spec)}
    lines = []
    for case_id, s in case_states(spec, rows).items():
        means = ", ".join(f"{m} half-width {hw:.3g}" for m, hw in s.mean_halfwidths.items())
        measures = "; ".join(x for x in (
            f"P(fail) half-width {s.p_fail_halfwidth:.3g}" if math.isfinite(s.p_fail_halfwidth) else "",
            means, f"claim {s.claim}" if s.claim else "") if x)
        state = f"closed ({s.why})" if s.closed else f"open, next judged at {s.next_limit}"
        lines.append(f"  {labels[case_id]}: {state}; {s.judged} replicates judged"
                     + (f"; {measures}" if measures else ""))
    return lines


def other_versions(stored: StoredRows, version: str) -> set[str]:
    """Ids of rows made by other code versions (of an adaptive study they are stale, not foreign)."""
    return {r.run_id for r in stored.rows if r.code_version != version}
