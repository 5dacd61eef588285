"""verification.csv: per case and requirement of a store's study, verified, refuted or undecided,
with the bound the verdict rests on and its confidence (analysis/stats/verdicts.py).

- ``reliability``: P(success) by the exact one-sided bounds, a run succeeding when it ends ok and
  meets every ``<metric>_max`` / ``_min``; a [stopping] claim by its design's sequential verdict,
  a [stopping] study without one by its design's bounds (``stopping.success_bounds``).
- ``<metric>_max`` / ``_min``: the 95%-coverage tolerance bound over every run, one that did not
  end ok counted as worse than any value.
- ``gm_db_min``, ``pm_deg_min``: the worst loop of any run (margins table; ``gm_low_db``, where the
  table has it, must be at most minus the requirement).
- Adaptive designs judge what they estimate: a [rare_event] case its reliability by its interval,
  a [worst_case] case the requirement on its searched metric by the worst run found. Their other
  requirements are not judged (their runs are no random sample) and are listed as such.

Each row says what its bound is (``bound_kind``); a [rare_event] interval is approximate, and
`--strict` passes no verdict on one unless [verify] accept_approximate = true.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.margins.table import margins_table
from analysis.stats.summary import in_sweep_order, is_random
from pipeline.inference.requirements import fails_requirements
from analysis.stats.verdicts import (APPROXIMATE, REFUTED, UNDECIDED, VERIFIED, Verdict, bounds_verdict,
                                     margin_verdict, metric_verdict, rare_event_verdict, reliability_verdict,
                                     search_verdict, sequential_verdict)
from analysis.stored import case_columns, load, study
from pipeline.expand import adaptive, stopping
from pipeline.errors import SpecError
from pipeline.expand.cases import case_label, cases
from pipeline.spec.load import load_spec
from pipeline.spec.study import MARGIN_REQUIREMENTS, Spec

# after the case columns: verification.csv's columns (docs/spec.md, "Comparing and verifying"), then the EXTRA ones
COLUMNS = ["requirement", "verdict", "bound", "confidence", "n"]
EXTRA = ["limit", "method", "note", "bound_kind", "coverage"]


@dataclass(frozen=True)
class Verification:
    """A store's verdicts (verification.csv) and what was left unjudged, and why."""

    name: str
    version: str
    case_cols: list[str]
    reliability: float
    confidence: float
    table: pd.DataFrame
    unjudged: list[str]
    accept_approximate: bool = False  # [verify]: may --strict pass on an approximate bound?

    @property
    def on_approximate(self) -> pd.DataFrame:
        """The verified rows whose bound is approximate (a [rare_event] interval)."""
        t = self.table
        return t[(t["verdict"] == VERIFIED) & (t["bound_kind"] == APPROXIMATE)]

    @property
    def all_verified(self) -> bool:
        """Some requirement judged, and every one verified, none on an approximate bound unless
        [verify] accepts one (what `--strict` gates on)."""
        return (not self.table.empty and bool((self.table["verdict"] == VERIFIED).all())
                and (self.accept_approximate or self.on_approximate.empty))

    def gate_notes(self) -> list[str]:
        """Why --strict would not pass verified rows: they rest on an approximate bound."""
        if self.accept_approximate or self.on_approximate.empty:
            return []
        return [f"{len(self.on_approximate)} verdict(s) verified on an approximate bound (bound_kind, coverage in "
                "verification.csv): --strict does not pass them unless [verify] accept_approximate = true"]

    def headline(self) -> str:
        """The study, its code version, what was asked and how many verdicts of each kind."""
        counts = self.table["verdict"].value_counts()
        return (f"{self.name} (code version {self.version}): reliability {self.reliability:g}, confidence "
                f"{self.confidence:g}; " + ", ".join(f"{counts.get(v, 0)} {v}" for v in (VERIFIED, REFUTED, UNDECIDED)))


def metric_requirements(spec: Spec) -> dict[str, float]:
    """The ``<metric>_max`` / ``_min`` requirements (the margins' are judged apart)."""
    return {k: v for k, v in spec.requirements.items() if k not in MARGIN_REQUIREMENTS}


def worse_first(runs: pd.DataFrame, metric: str, upper: bool) -> np.ndarray:
    """A metric over every run, a run that did not end ok as the worst value (+inf for a maximum,
    -inf for a minimum)."""
    x = runs[metric].to_numpy(dtype=float).copy()
    x[(runs["status"] != "ok").to_numpy()] = math.inf if upper else -math.inf
    return x


def loop_margins(margins: pd.DataFrame, requirement: str) -> pd.Series:
    """Each loop's margin against a requirement: gm_db (or minus gm_low_db, where smaller) or
    pm_deg; an unstable loop -inf, a stable loop without a crossover +inf."""
    if requirement == "gm_db_min":
        m = margins["gm_db"].astype(float)
        if "gm_low_db" in margins:
            m = np.fmin(m, -margins["gm_low_db"].astype(float))
    else:
        m = margins["pm_deg"].astype(float).fillna(math.inf)
    return m.where(margins["stable"].astype(bool), -math.inf)


def margin_rows(case_runs: pd.DataFrame, margins: pd.DataFrame, spec: Spec, confidence: float,
                sample: bool) -> dict[str, Verdict]:
    """The margin requirements of one case by its worst run's loop (refutation only, when the runs
    are no random sample)."""
    m = margins[margins["run_id"].isin(case_runs["run_id"])]
    out = {}
    for req in (r for r in MARGIN_REQUIREMENTS if r in spec.requirements):  # defaults = false may drop them
        limit = spec.requirements[req]
        if m.empty:
            out[req] = Verdict(UNDECIDED, math.nan, confidence, 0, "the worst loop of any run", "no run has margins")
            continue
        values = loop_margins(m, req)
        i = values.idxmin()
        where = f"loop {m.at[i, 'loop']} of run {m.at[i, 'run_id']}"
        n = int(m["run_id"].nunique())
        v = margin_verdict(float(values[i]), where, limit, n, confidence, plant_varies=bool(spec.dispersions))
        if not sample and v.verdict == "verified":
            v = Verdict(UNDECIDED, v.bound, math.nan, n, v.method,
                        f"{v.note}; the runs are the design's, no random sample")
        out[req] = v
    return out


def random_sample_rows(case_runs: pd.DataFrame, spec: Spec, reliability: float, confidence: float,
                       state: stopping.CaseState | None) -> dict[str, Verdict]:
    """Reliability and every metric requirement of one case of a random sample (crude, QMC or
    sequential)."""
    random = is_random(case_runs)
    n = len(case_runs)
    if state is not None and state.claim:
        rel = sequential_verdict(state.claim, state.judged, confidence,  # a refutation rests on the upper bound
                                 stopping.success_bound(spec.stopping, state, confidence, state.claim == "refuted"))
    elif state is not None and random and state.judged > 0:  # the data chose n: the design's bounds
        b = stopping.success_bounds(spec.stopping, state, confidence)
        rel = bounds_verdict(b.lower, b.upper, reliability, confidence, state.judged, b.how, b.kind, state.failures)
    else:
        fails = int(fails_requirements(case_runs, metric_requirements(spec)).sum())
        rel = reliability_verdict(fails, n, reliability, confidence, random)
    out = {"reliability": rel}
    for req, limit in metric_requirements(spec).items():
        metric, _, side = req.rpartition("_")
        values = worse_first(case_runs, metric, side == "max")
        if np.isnan(values).all():  # no run measured it (docs/model.md, "Oscillation": not judged, said apart)
            continue
        out[req] = metric_verdict(values, limit, side == "max", confidence, random)
    return out


def adaptive_rows(case_runs: pd.DataFrame, spec: Spec, result, reliability: float,
                  confidence: float) -> dict[str, Verdict]:
    """What a [rare_event] or [worst_case] case's design judges (``result`` None while it runs; a
    search's worst is taken over its runs, one that did not end ok the worst of all)."""
    n = len(case_runs)
    if spec.rare_event:
        if result is None:
            return {"reliability": Verdict(UNDECIDED, math.nan, confidence, n, "the design's interval",
                                           "the estimate is not finished (pipeline run)")}
        if math.isnan(result.p_fail):  # no estimate: where the levels stopped is no confidence bound
            return {"reliability": Verdict(UNDECIDED, math.nan, confidence, n, "the design's estimate",
                                           f"no estimate: {result.note}")}
        v = rare_event_verdict(result.ci_lo, result.ci_hi, reliability, confidence, result.n_runs,
                               spec.rare_event.method)
        return {"reliability": Verdict(**{**asdict(v), "note": "; ".join(
            filter(None, [v.note, f"failure: {spec.rare_event.describe()} or not ok", result.note]))})}
    w = spec.worst_case
    req = f"{w.metric}_{'max' if w.maximize else 'min'}"
    if req not in spec.requirements:
        return {}
    if result is None:
        return {req: Verdict(UNDECIDED, math.nan, math.nan, n, "the worst run the search found",
                             "the search is not finished (pipeline run)")}
    valid = case_runs[case_runs["status"] != "error"]  # an impossible vehicle is never the worst
    values = worse_first(valid, w.metric, w.maximize)
    i = int(np.nanargmax(values) if w.maximize else np.nanargmin(values))
    v = search_verdict(float(values[i]), spec.requirements[req], w.maximize, result.n_runs)
    return {req: Verdict(**{**asdict(v), "note": f"{v.note}; run {valid['run_id'].iloc[i]} (pipeline replay)"})}


def unjudged(spec: Spec) -> list[str]:
    """The requirements an adaptive design leaves unjudged, and why."""
    if not spec.adaptive:
        return []
    judged = {"reliability"} if spec.rare_event else {
        f"{spec.worst_case.metric}_{'max' if spec.worst_case.maximize else 'min'}"}
    design = "[rare_event] estimate" if spec.rare_event else "[worst_case] search"
    return [f"{req}: not judged; the {design} chose these runs, which are no random sample"
            for req in spec.requirements if req not in judged]


def verification(store: str | Path, reliability: float | None = None, confidence: float | None = None,
                 runs: pd.DataFrame | None = None, margins: pd.DataFrame | None = None,
                 jobs: int = 2) -> Verification:
    """Every case's verdicts (``reliability`` and ``confidence`` default to the spec's [verify]);
    the runs and margins are computed unless given (from ``analyze``)."""
    spec = load_spec(Path(store) / "study.toml")
    doc = study(store)
    reliability = spec.verify.reliability if reliability is None else reliability
    confidence = spec.verify.confidence if confidence is None else confidence
    if spec.stopping and spec.stopping.claim and (reliability, confidence) != spec.stopping.claim:
        raise SpecError(Path(store) / "study.toml", "stopping.claim",
                        f"is {spec.stopping.claim[0]:g} at {spec.stopping.claim[1]:g}, which its sequential design "
                        f"judges; it cannot be verified at {reliability:g} and {confidence:g}")
    runs = load(store) if runs is None else runs
    if runs.empty:
        raise SpecError(store, None, "holds no runs of its study to verify (pipeline run first)")
    if margins is None:
        margins = margins_table(runs, jobs=jobs)
    states = stopping.case_states(spec, runs) if spec.stopping else {}
    results = adaptive.progress(spec, adaptive.stored_rows(runs)).results if spec.adaptive else {}
    by_id = dict(tuple(runs.groupby("case_id", sort=False)))
    cols = case_columns(doc)
    rows: list[dict] = []
    unmeasured: list[str] = []  # requirements no run of a case measured: not judged, said apart
    for case in cases(spec):
        case_runs = by_id.get(case.case_id)
        if case_runs is None:
            continue
        if spec.adaptive:
            verdicts = adaptive_rows(case_runs, spec, results.get(case.case_id), reliability, confidence)
        elif spec.sensitivity:
            verdicts = {req: Verdict(UNDECIDED, math.nan, confidence, len(case_runs), "the [sensitivity] design",
                                     "Saltelli rows with the noise held fixed: no random sample")
                        for req in ["reliability", *metric_requirements(spec)]}
        else:
            verdicts = random_sample_rows(case_runs, spec, reliability, confidence, states.get(case.case_id))
            unmeasured += [f"{req} ({case_label(case.values)}): not judged; no run measured {req.rpartition('_')[0]}"
                           " (osc_tilt_deg is empty below 40 s of flight)"
                           for req in metric_requirements(spec) if req not in verdicts]
        if not spec.adaptive:
            verdicts |= margin_rows(case_runs, margins, spec, confidence, sample=not spec.sensitivity)
        labels = case_runs.iloc[0][cols].to_dict()
        limits = {**spec.requirements, "reliability": reliability}
        rows += [{**labels, "requirement": req, **asdict(v), "limit": limits[req]} for req, v in verdicts.items()]
    table = pd.DataFrame(rows).reindex(columns=cols + COLUMNS + EXTRA)
    table.loc[table["bound"].isna(), "bound_kind"] = ""  # no bound, no kind of one
    return Verification(spec.name, doc.get("provenance", {}).get("code_version", "unknown"), cols, reliability,
                        confidence, in_sweep_order(table, doc.get("sweep")), unjudged(spec) + unmeasured,
                        spec.verify.accept_approximate)


def number(v: float) -> str:
    """A bound or confidence as printed: 4 significant digits, empty for none."""
    return "" if math.isnan(v) else f"{v:.4g}"


def verdicts_view(result: Verification) -> pd.DataFrame:
    """The verdicts as shown (screen, report): a row per case and requirement."""
    t = result.table
    rows = t[result.case_cols].astype(object).to_numpy().tolist()  # ints stay ints; rows even with no column
    cases = [", ".join(f"{c}={v}" for c, v in zip(result.case_cols, row)) or "(single case)" for row in rows]
    shown = pd.DataFrame({"case": cases, "requirement": t["requirement"], "limit": t["limit"].map(number),
                          "verdict": t["verdict"], "bound": t["bound"].map(number),
                          "confidence": t["confidence"].map(number), "n": t["n"], "kind": t["bound_kind"],
                          "why": t["note"]})
    return shown.fillna("")
