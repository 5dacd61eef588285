"""`pipeline expand SPEC`: the cases, the run count and the estimated compute time; runs nothing."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from pipeline.commands.run import Print
from pipeline.expand.runs import estimated_seconds, expand
from pipeline.spec.load import load_spec


def expand_study(spec_path: str | Path, jobs: int = 2, say: Print = print) -> pd.DataFrame:
    """Print (and return) one line per case; the last lines give counts and time estimates."""
    spec = load_spec(spec_path)
    runs = list(expand(spec))
    cases = pd.DataFrame([{"case_id": r.case_id, **r.case} for r in runs if r.replicate == 0])
    with pd.option_context("display.max_rows", 200, "display.width", 160):
        say(cases.to_string(index=False))
    seconds = estimated_seconds(spec)
    dispersed = ", ".join(f"{d.name} ~ {d.dist}{dict(d.args)}{' per axis' if d.per_axis else ''}"
                          for d in spec.dispersions) or "none"
    say(f"{spec.name}: {len(cases)} cases x {spec.replicates} replicates = {len(runs)} runs")
    say(f"dispersions: {dispersed}")
    say(f"estimated compute: {seconds:.1f} s on one core, {seconds / jobs:.1f} s on {jobs} workers")
    return cases
