"""`pipeline check-margins SPEC`: each sampled plant's gain margins beside the edge of stability
that its flown test hover finds, gains scaled per group (analysis/margins/flown.py). Stores nothing."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from analysis.margins.compute import loop_margins
from analysis.margins.flown import EXCITATION_N, FLIGHT_S, GROUPS, Edge, flown_edges, model_edge
from analysis.margins.linearise import run_loops
from pipeline.commands import Print
from pipeline.commands.check_step import sample_runs
from pipeline.errors import SpecError
from pipeline.expand.run import Run
from pipeline.expand.cases import expand
from pipeline.spec.load import load_spec
from pipeline.store.row import parameter_values

SHOWN = ["run_id", "controller", "mass_scale", "inertia_scale", "gains", "gm_db", "model_db", "flown_db",
         "flown_minus_gm_db", "lost_by"]


def inertia(run: Run) -> str:
    """The true inertia scale: one number when the three axes share it."""
    scales = run.params.inertia_scale
    return f"{scales[0]:.3g}" if len(set(scales)) == 1 else "/".join(f"{s:.3g}" for s in scales)


def edge_text(edge: Edge) -> str:
    """An edge as its bracket's middle and half-width, or the side of the range it lies beyond."""
    if edge.stable_db is None:
        return "< 0 (lost at its own gains)"
    if edge.lost_db is None:
        return f"> {edge.stable_db:g}"
    return f"{edge.db:.2f} +- {(edge.lost_db - edge.stable_db) / 2:.2f}"


def rows(run: Run, edges: dict[str, Edge]) -> list[dict]:
    """One row per gain group of a run: its loops' gm_db, the model's and the flown edge, and
    how far the flown edge lies from the least gm_db of the group's loops."""
    gm = {name: loop_margins(loop)["gm_db"] for name, loop in run_loops(parameter_values(run.params)).items()}
    out = []
    for group in GROUPS:
        edge, worst = edges[group.name], min(gm[name] for name in group.loops)
        out.append({"run_id": run.run_id, "controller": run.params.controller,
                    "mass_scale": round(run.params.mass_scale, 3), "inertia_scale": inertia(run),
                    "gains": group.name, "gm_db": " ".join(f"{name} {gm[name]:.2f}" for name in group.loops),
                    "model_db": model_edge(run.params, group), "flown_db": edge_text(edge),
                    "flown_minus_gm_db": edge.db - worst, "lost_by": edge.why, "edge_db": edge.db,
                    **{f"gm_db_{name}": gm[name] for name in group.loops}})
    return out


def check_margins(spec_path: str | Path, sample: int = 4, jobs: int = 2, say: Print = print) -> pd.DataFrame:
    """Fly ``sample`` runs of the spec as test hovers, bisect each gain group's flown edge of
    stability and print it beside the loops' predicted gm_db; return the table."""
    spec = load_spec(spec_path)
    picked = sample_runs(list(expand(spec)), sample, spec.seed)
    if not picked:
        raise SpecError(spec_path, None, "has no run with valid parameters to check")
    say(f"{spec.name}: {len(picked)} sampled plants, each flown as a {FLIGHT_S:g} s hover excited by "
        f"{EXCITATION_N:g} N of thruster noise, one gain group scaled at a time until it loses stability "
        "(diverged, saturated, or an error's spread grown tenfold)")
    edges = flown_edges([r.params for r in picked], jobs)
    table = pd.DataFrame([row for run, e in zip(picked, edges) for row in rows(run, e)])
    shown = table[SHOWN].assign(model_db=table["model_db"].map("{:.2f}".format),
                                flown_minus_gm_db=table["flown_minus_gm_db"].map("{:+.2f}".format))
    with pd.option_context("display.width", 250, "display.max_colwidth", 40):
        say(shown.to_string(index=False))
    finite = table["flown_minus_gm_db"].map(math.isfinite)
    if finite.any():
        worst = table.loc[table.loc[finite, "flown_minus_gm_db"].abs().idxmax()]
        say(f"largest |flown edge - gm_db|: {abs(worst['flown_minus_gm_db']):.2f} dB "
            f"({worst['gains']} gains of {worst['run_id']})")
    return table
