"""`pipeline expand SPEC`: the cases, the run count and the estimated compute time; runs nothing."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from pipeline.commands import Print
from pipeline.expand.draws import design_warnings
from pipeline.expand.cases import cases, estimated_seconds
from pipeline.sim.params import VECTOR_FIELDS
from pipeline.spec.box import vertex_count
from pipeline.spec.dispersions import Dispersion
from pipeline.spec.load import load_spec
from pipeline.spec.study import Spec
from pipeline.spec.unjudged import unjudged_notes
from pipeline.version import CODE_VERSION, cache_base

COMPILE_SECONDS = 30  # the kernel's first compile (README; python benchmarks/bench_sim.py: 25 to 30 s)


def expand_study(spec_path: str | Path, jobs: int = 2, say: Print = print) -> pd.DataFrame:
    """Print (and return) one line per case; the last lines give counts and time estimates."""
    spec = load_spec(spec_path)
    found = cases(spec)
    table = pd.DataFrame([{"case_id": c.case_id, **c.values, "random": c.random, "runs": c.replicates}
                          for c in found])
    with pd.option_context("display.max_rows", 200, "display.width", 160):
        say(table.to_string(index=False))
    seconds = estimated_seconds(spec)
    dispersed = ", ".join(f"{d.name} ~ {d.dist}{dict(d.args)}{drawn_apart(d)}" for d in spec.dispersions) or "none"
    fixed = [c for c in found if not c.random]
    runs = sum(c.replicates for c in found)
    once = f", {len(fixed)} of them run once" if fixed else ""
    say(f"{spec.name}: {len(found)} cases x {spec.replicates} replicates{once} = {runs} runs")
    if fixed:
        saved = len(fixed) * (spec.replicates - 1)
        say(f"{len(fixed)} of {len(found)} cases have no random input (no dispersion, no noise): each is "
            f"one experiment, run once, which saves {saved} of {len(found) * spec.replicates} runs")
    say(f"dispersions: {dispersed}")
    for line in design_lines(spec):
        say(line)
    say(f"estimated compute: {duration(seconds)} on one core, {duration(seconds / jobs)} on {jobs} cores"
        + ("" if kernel_compiled() else f", after about {COMPILE_SECONDS} s to compile the simulator: no "
           f"compiled kernel of code version {CODE_VERSION} in {kernel_cache()} yet"))
    return table


def drawn_apart(d: Dispersion) -> str:
    """How a vector's elements are drawn: inertia per axis when asked, a campaign vector per element."""
    if not d.per_axis:
        return ""
    return " per axis" if d.name in VECTOR_FIELDS else f" per element ({d.width} draws)"


def duration(seconds: float) -> str:
    """A time estimate in words a reader takes in at once (two significant digits, minutes, hours)."""
    if seconds < 60:
        return f"{seconds:.2g} s"
    return f"{seconds / 60:.2g} min" if seconds < 3600 else f"{seconds / 3600:.2g} h"


def kernel_cache() -> Path:
    """numba's cache folder of this code version (``pipeline.version.guard_compiled_cache``)."""
    return cache_base() / f"numba-{CODE_VERSION}"


def kernel_compiled() -> bool:
    """True when that folder holds the compiled kernel (numba's index of ``kernel.fly``)."""
    return any(kernel_cache().rglob("kernel.fly-*.nbi"))


def design_lines(spec: Spec) -> list[str]:
    """How the runs are chosen, and what the user should know about it."""
    lines = []
    if spec.sampler != "random":
        lines.append(f"sampler: {spec.sampler} (replicate r of every case takes point r of one scrambled design)")
    for c in spec.correlations:
        lines.append(f"correlation: {c.a} ~ {c.b}, rho = {c.rho:g} (Gaussian copula)")
    if spec.stopping:
        st = spec.stopping
        lines.append(f"stopping: batches of {st.batch} up to {st.max_replicates} replicates per case; the run "
                     "count above is the most it can take")
    if spec.sensitivity:
        lines.append(f"sensitivity: Saltelli design, n = {spec.sensitivity.n}: {spec.replicates} runs per case")
    if spec.rare_event and spec.rare_event.method == "importance":
        r = spec.rare_event
        lines.append(f"rare event: importance sampling of P({r.describe()} or not ok) around every design point "
                     f"MultiFORM finds: a search of at most {r.search_budget} runs (noise fixed), then {r.samples} "
                     "runs: the run count above is the most it can take")
    elif spec.rare_event:
        r = spec.rare_event
        lines.append(f"rare event: {r.replications} independent subset simulations of P({r.describe()} or not ok), "
                     f"{r.samples_per_level} runs per level each, p0 = {r.p0:g}, at most {r.max_levels} levels "
                     "past the first: the run count above is the most it can take")
    if spec.worst_case:
        w = spec.worst_case
        corners = vertex_count(sum(d.width for d in spec.dispersions))
        first = f"its {corners} vertices, then " if corners else "no vertices (too many), "
        lines.append(f"worst case: {'maximize' if w.maximize else 'minimize'} {w.metric} over the box, "
                     f"{w.budget} runs per case: {first}differential evolution")
    return lines + design_warnings(spec) + unjudged_notes(spec)
