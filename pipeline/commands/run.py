"""`pipeline run SPEC`: run what the store is missing, then print a summary per case.

Nothing on the way to the first batch loads pandas or scipy.stats (together
most of a second of a short study's start-up): the summary's pandas loads while
the runs fly (``pipeline/execute/tasks.py``), and the stopping rules and the
adaptive designs, which need scipy.stats, are imported only for a spec that has one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

from pipeline.commands import Print
from pipeline.expand.run import Run
from pipeline.execute.runner import execute
from pipeline.expand.draws import design_warnings
from pipeline.expand.cases import Expansion, case_label, cases, estimated_seconds, expand, run_ids
from pipeline.errors import SpecError
from pipeline.spec.document import resolved_document
from pipeline.spec.load import load_spec
from pipeline.spec.study import Spec
from pipeline.spec.unjudged import unjudged_notes
from pipeline.store.inventory import STATE_COLUMNS, Inventory, study_rows, take_inventory, version_rows
from pipeline.store.store import Store
from pipeline.version import CODE_VERSION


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


def spec_change(store: Store, spec: Spec) -> str | None:
    """What the spec changes in the frozen study ("" when nothing, None for a new store); raises
    SpecError when it would change a stored run (only adding runs is allowed)."""
    if not store.exists():
        return None
    frozen = load_spec(store.spec_path)
    old_doc, new_doc = resolved_document(frozen), resolved_document(spec)
    if old_doc == new_doc:
        return ""
    old_flat, new_flat = flatten(old_doc), flatten(new_doc)
    changed = sorted(k for k in old_flat.keys() | new_flat.keys() if old_flat.get(k) != new_flat.get(k))
    if spec.adaptive or frozen.adaptive:
        raise SpecError(spec.path, changed[0], f"differs from the study frozen in {store.spec_path} (changed: "
                                               f"{', '.join(changed)}); an adaptive design's runs follow from "
                                               "its whole spec: use --store for a new store")
    old_ids, new_ids = run_ids(frozen), run_ids(spec)
    if not old_ids <= new_ids:
        raise SpecError(spec.path, changed[0],
                        f"differs from the study frozen in {store.spec_path} (changed: {', '.join(changed)}), "
                        f"which would change {len(old_ids - new_ids)} of its runs; only adding runs "
                        "(more replicates, more sweep values) is allowed; use --store for a new store")
    return f"spec adds {len(new_ids - old_ids)} runs to the frozen study (changed: {', '.join(changed)})"


def check_version(store: Store, inventory: Inventory, rerun_stale: bool) -> bool:
    """True when the store holds rows of another code version (or records one) and --rerun-stale
    asks to redo them; refuses (SpecError, exit 2) when it does not ask."""
    recorded = store.code_version() if store.exists() else CODE_VERSION
    if recorded == CODE_VERSION and not inventory.stale:
        return False
    if rerun_stale:
        return True
    versions = ", ".join(sorted({recorded, *inventory.stale_versions} - {CODE_VERSION}))
    raise SpecError(store.root, "code_version",
                    f"holds rows made by code version {versions}; this code is {CODE_VERSION}. Use "
                    "--store DIR for a new store, or --rerun-stale to set the stale rows aside "
                    f"({store.stale}) and redo them")


def run_study(spec_path: str | Path, store_dir: str | Path | None = None, jobs: int = 2,
              backend: str = "threads", scheduler: str | None = None, quiet: bool = False,
              rerun_stale: bool = False, say: Print = print) -> Store:
    """Run every missing run of the spec into its store and print the summary; return the store.

    Nothing is written before the spec, the store's folder and the code version are checked.
    Runs are expanded as they are dispatched, so memory does not grow with the study; a [stopping]
    study keeps its runs, made once, for every look (``Expansion``).
    """
    spec = load_spec(spec_path)
    for line in design_warnings(spec) + unjudged_notes(spec):
        say(line)
    store = Store(store_dir or default_store(spec))
    with store.locked():
        change = spec_change(store, spec)
        stored = store.scan()
        # an adaptive design's runs are known as it goes: every stored row counts as the study's
        expansion = Expansion(spec) if spec.stopping else None
        expected = ({r.run_id for r in stored.rows} if spec.adaptive else
                    {r.run_id for r in expansion.within()} if expansion else run_ids(spec))
        inventory = take_inventory(stored, expected, CODE_VERSION)
        rerun = check_version(store, inventory, rerun_stale)
        if rerun:  # the checks are passed: from here on the store is written
            store.set_aside(list(inventory.stale_files))
            say(f"set aside {len(inventory.stale_files)} chunk(s) of {inventory.stale} stale rows in {store.stale}")
        if change != "" or rerun:
            store.freeze(resolved_document(spec))
        if change:
            say(change)
        store.remove_temporaries()
        for path in store.move_hidden_corrupt():
            say(f"corrupt chunk {path.name}, hidden in runs/ by an older version: moved to {path.parent}")
        stored = store.scan()
        for path, why in stored.corrupt:
            say(f"corrupt chunk {path.name} ({why}): moved to {store.quarantine(path)}; its runs are redone")
        where = {"dask": f"the dask cluster at {scheduler}", "loky": f"{jobs} worker process(es)"}.get(
            backend, f"{jobs} thread(s)")
        run_seconds = estimated_seconds(spec) / spec.replicates / len(cases(spec))

        def fly(runs: Iterable[Run], n: int) -> None:
            execute(runs, n, run_seconds, store, spec.trace_hz, jobs, backend, scheduler, quiet)

        def run(todo: set[str]) -> None:
            fly((r for r in expand(spec) if r.run_id in todo), len(todo))

        if spec.stopping:
            rounds(spec, expansion, store, expected, fly, where, say)
        elif spec.adaptive:
            adapt(spec, store, fly, where, say)
        else:
            inventory = take_inventory(stored, expected, CODE_VERSION)
            say(f"{spec.name}: {len(expected)} runs, {len(inventory.done)} already stored, running "
                f"{len(inventory.missing)} on {where}")
            if inventory.missing:
                run(inventory.missing)
    from pipeline.commands.summary import summary_text  # pandas: loaded while the runs fly

    say(summary_text(spec, store, expected))
    say(f"store: {store.root}")
    return store


def adapt(spec: Spec, store: Store, fly, where: str, say: Print) -> None:
    """[rare_event] / [worst_case]: each case's algorithm, its batches flown as it asks for them
    (what the store holds already is answered from it: a resumed study picks up where it stopped)."""
    from pipeline.expand.adaptive import replay, stored_rows

    stored = stored_rows(version_rows(store.read_runs(STATE_COLUMNS), CODE_VERSION))
    for case in cases(spec):
        shown: set[str] = set()

        def evaluate(runs: list[Run]) -> list[dict]:
            missing = list({r.run_id: r for r in runs if r.run_id not in stored}.values())
            if missing:
                if stage(spec, missing[0]) not in shown:
                    shown.add(stage(spec, missing[0]))
                    say(f"{case_label(case.values)}: {stage(spec, missing[0])}, {len(runs)} runs per batch, "
                        f"on {where}")
                before = set(store.part_files())
                fly(iter(missing), len(missing))
                written = [f for f in store.part_files() if f not in before]  # the chunks of this batch
                stored.update(stored_rows(version_rows(store.read_runs(STATE_COLUMNS, written), CODE_VERSION)))
            return [stored[r.run_id] for r in runs]

        result = replay(spec, case, evaluate)
        say(f"{case_label(case.values)}: done, {result.n_runs} runs")


def stage(spec: Spec, run: Run) -> str:
    """Where an adaptive design's run belongs: its level, and its replication in subset simulation."""
    r = spec.rare_event
    if r and r.method == "subset":
        return f"replication {run.replicate // r.replication_runs + 1} of {r.replications}, level {run.level}"
    return f"level {run.level}"


def rounds(spec: Spec, runs: Expansion, store: Store, expected: set[str], fly, where: str, say: Print) -> None:
    """[stopping]: add a batch of replicates to every open case until every case has closed."""
    from pipeline.expand.stopping import case_states, limits

    while True:
        rows = study_rows(store.read_runs(STATE_COLUMNS), expected, CODE_VERSION)
        states = case_states(spec, rows)
        within = runs.within(limits(states))
        todo = {r.run_id for r in within} - set(rows["run_id"])
        n_open = sum(not s.closed for s in states.values())
        if not todo:
            say(f"{spec.name}: all {len(states)} cases closed, {len(rows)} runs stored")
            return
        say(f"{spec.name}: {len(states) - n_open} of {len(states)} cases closed, {len(rows)} runs stored; "
            f"running {len(todo)} on {where}")
        fly((r for r in within if r.run_id in todo), len(todo))
