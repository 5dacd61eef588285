"""`pipeline check-step SPEC`: how far each metric moves when the dynamics rate is coarsened, so
that a user can pick a faster `dynamics_hz` knowingly (the default stays the paper's 5000 Hz)."""

from __future__ import annotations

import dataclasses
import math
from contextlib import ExitStack
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.commands import Print
from pipeline.expand.run import Run
from pipeline.expand.cases import expand
from pipeline.spec.load import load_spec
from pipeline.vocabulary import METRICS

DIVISORS = (1, 2, 5, 10)  # the spec's rate and 1/2, 1/5, 1/10 of it


def sample_runs(runs: list[Run], k: int, seed: int) -> list[Run]:
    """``k`` runs drawn without replacement by the study seed (all of them if there are fewer),
    in study order; runs without valid parameters are left out."""
    valid = [r for r in runs if r.params is not None]
    picked = np.random.default_rng(seed).choice(len(valid), size=min(k, len(valid)), replace=False)
    return [valid[i] for i in sorted(picked)]


def at_rate(run: Run, divisor: int) -> Run | str:
    """The run with its dynamics rate divided by ``divisor``, or why that rate is not valid."""
    p = run.params
    hz, rest = divmod(p.dynamics_hz, divisor)
    if rest or hz % p.attitude_hz:
        return (f"{p.dynamics_hz} Hz / {divisor} is not a whole multiple of attitude_hz = {p.attitude_hz}"
                if not rest else f"{p.dynamics_hz} Hz is not divisible by {divisor}")
    return dataclasses.replace(run, params=dataclasses.replace(p, dynamics_hz=hz), keep_trace=False)


def fly(runs: list[Run], jobs: int) -> pd.DataFrame:
    """The stored rows of ``runs`` (through the study's worker code, in ``jobs`` threads), in the
    order given."""
    from joblib import Parallel, delayed

    from pipeline.execute.runner import backend_config
    from pipeline.execute.tasks import run_batch_here

    parts = [runs[i::jobs] for i in range(jobs) if runs[i::jobs]]
    with ExitStack() as stack:
        backend_config(stack, "threads", jobs, None)
        done = Parallel()(delayed(run_batch_here)(part, 0) for part in parts)
    rows = {row["run_id"]: row for part in done for row, _ in part}
    return pd.DataFrame([rows[r.run_id] for r in runs])


def changes(reference: pd.DataFrame, coarse: pd.DataFrame) -> dict[str, float]:
    """Per metric: the largest |coarse - reference| over the sample over the largest |reference|
    (a scale of the metric that a zero in one run cannot blow up), NaN for a metric no run measured
    at both rates (osc_tilt_deg below 40 s of flight); and how many runs changed status."""
    out: dict[str, float] = {}
    for m in METRICS:
        ref, new = reference[m].to_numpy(float), coarse[m].to_numpy(float)
        both = np.isfinite(ref) & np.isfinite(new)
        if not both.any():
            out[m] = math.nan
            continue
        scale = np.max(np.abs(ref[both]), initial=0.0)
        delta = np.max(np.abs(new[both] - ref[both]), initial=0.0)
        out[m] = 0.0 if delta == 0.0 else (delta / scale if scale > 0.0 else math.inf)
    out["status_changes"] = int((reference["status"].to_numpy() != coarse["status"].to_numpy()).sum())
    return out


def check_step(spec_path: str | Path, sample: int = 8, tolerance: float = 1e-4, jobs: int = 2,
               say: Print = print) -> pd.DataFrame:
    """Fly ``sample`` runs of the spec at its rate and at 1/2, 1/5 and 1/10 of it; print and return
    the largest relative change of each metric per rate, and name the coarsest rate within
    ``tolerance`` on every metric with no run changing status."""
    spec = load_spec(spec_path)
    picked = sample_runs(list(expand(spec)), sample, spec.seed)
    rates = sorted({r.params.dynamics_hz for r in picked})
    say(f"{spec.name}: {len(picked)} sampled runs at {', '.join(map(str, rates))} Hz and coarser")
    if any(r.params.noise_model == "process" and r.params.sensor_snr_db < math.inf for r in picked):
        say("note: process noise enters after every RK4 step, so a coarser rate also changes the noise "
            "itself; the changes below include that")
    reference = None
    table = []
    for d in DIVISORS:
        coarse = [at_rate(r, d) for r in picked]
        why = next((c for c in coarse if isinstance(c, str)), None)
        if why is not None:
            say(f"1/{d}: skipped, {why}")
            continue
        rows = fly(coarse, jobs)
        if reference is None:
            reference = rows
            continue
        hz = ", ".join(str(h) for h in sorted(set(rows["dynamics_hz"])))
        table.append({"rate": f"1/{d}", "dynamics_hz": hz, **changes(reference, rows)})
    result = pd.DataFrame(table)
    if result.empty:
        say("no coarser rate is valid for these runs")
        return result
    with pd.option_context("display.width", 200, "display.float_format", "{:.2g}".format):
        say(result.to_string(index=False))
    within = result[(result[list(METRICS)].max(axis=1) < tolerance) & (result["status_changes"] == 0)]
    if within.empty:
        say(f"no coarser rate keeps every metric within {tolerance:g} (relative): keep the spec's rate")
    else:
        best = within.iloc[-1]
        say(f"coarsest rate within {tolerance:g} (relative) on every metric, no status changed: {best['rate']} "
            f"of the spec's rate ({best['dynamics_hz']} Hz); set [simulation] dynamics_hz to use it")
    return result
