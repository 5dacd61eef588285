"""`pipeline replay STORE RUN_ID`: fly one stored run again, check it bit for bit, keep its trace."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from pipeline.commands import Print
from pipeline.commands.status import open_store
from pipeline.execute.worker import simulate_runs
from pipeline.expand.cases import expand
from pipeline.errors import SpecError
from pipeline.spec.load import load_spec
from pipeline.vocabulary import METRICS
from pipeline.expand.adaptive import progress, stored_rows
from pipeline.store.inventory import study_rows, version_rows
from pipeline.version import CODE_VERSION

CHECKED = ("status", "cause", "t_end_s") + METRICS


def same(a: object, b: object) -> bool:
    """Equal to the bit, NaN equal to NaN."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def replay_run(store_dir: str | Path, run_id: str, trace_hz: int | None = None, say: Print = print) -> bool:
    """Re-simulate a stored run with its trace (at ``trace_hz``, default the spec's); print each
    checked value; True when all match."""
    store = open_store(store_dir)
    spec = load_spec(store.spec_path)
    version = store.code_version()
    if spec.adaptive:  # its runs are those its algorithms asked for
        run = progress(spec, stored_rows(version_rows(store.read_runs(), version))).asked.get(run_id)
    else:
        run = next((r for r in expand(spec) if r.run_id == run_id), None)
    if run is None:
        raise SpecError(store.root, "run_id", f"{run_id!r} is not a run of study {spec.name!r}")
    stored = study_rows(store.read_runs(), {run_id}, version)
    if stored.empty:
        raise SpecError(store.root, "run_id", f"{run_id!r} has not been run yet (pipeline run first)")
    if version != CODE_VERSION:
        say(f"the store's rows were made by code version {version}; this code is {CODE_VERSION}, "
            "so the replay may differ")
    old = stored.iloc[0].to_dict()
    hz = trace_hz or spec.trace_hz
    if run.params and run.params.dynamics_hz % hz:
        raise SpecError("--hz", None, f"must divide dynamics_hz = {run.params.dynamics_hz}, got {hz}")
    row, trace = simulate_runs([dataclasses.replace(run, keep_trace=True)], hz)[0]
    ok = True
    for col in CHECKED:
        match = same(old[col], row[col])
        ok &= match
        say(f"{col:14} stored {old[col]!r:>24}  replayed {row[col]!r:>24}  {'ok' if match else 'DIFFERENT'}")
    if trace is not None:
        say(f"trace: {store.write_trace(run_id, trace)}")
    say("replay matches the store bit for bit" if ok else "replay DIFFERS from the store")
    return ok
