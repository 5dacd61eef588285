"""The tables of a study's design beyond its random sample: where each [stopping] case closed
(stopping.csv) and the summary it gives, the [rare_event] and [worst_case] rows replayed on the
stored runs, and the summary of chosen (not drawn) points."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from pipeline.expand.adaptive import progress, stored_rows
from pipeline.expand.cases import cases as cases_of
from pipeline.expand.stopping import case_states, design_figures, estimate
from pipeline.spec.joint import column_names
from pipeline.spec.study import Spec


def adaptive_tables(spec: Spec, runs: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """rare_event.csv and worst_case.csv: each case's algorithm replayed on the stored rows (a
    case whose design is not finished is an error that names it, never a missing row)."""
    empty = {"rare_event": pd.DataFrame(), "worst_case": pd.DataFrame()}
    if not spec.adaptive:
        return empty
    labels = {c.case_id: c.values for c in cases_of(spec)}
    done = progress(spec, stored_rows(runs)).finished(labels)
    rows = [rare_event_row(spec, res) if spec.rare_event else worst_case_row(spec, res) for res in done.values()]
    rows = [{**labels[case_id], **row} for case_id, row in zip(done, rows)]
    return {**empty, "rare_event" if spec.rare_event else "worst_case": pd.DataFrame(rows)}


def rare_event_row(spec: Spec, res) -> dict:
    """A case's row of rare_event.csv: the estimate, its interval and what it rests on."""
    r = spec.rare_event
    return {"method": r.method, "failure": r.describe() + " or not ok", "p_fail": res.p_fail, "cov": res.cov,
            "ci_lo": res.ci_lo, "ci_hi": res.ci_hi, "n_independent": res.n_independent, "interval": res.interval,
            "levels": res.levels, "n_runs": res.n_runs,
            "thresholds": " | ".join(" ".join(f"{t:.4g}" for t in ts) for ts in res.thresholds),
            "design_point": "; ".join(" ".join(f"{k}={v:.4g}" for k, v in point.items()) + f" (beta {b:.3g})"
                                      for point, b in zip(res.design_points, res.betas)),
            "beta": min(res.betas, default=math.nan), "note": res.note}


def worst_case_row(spec: Spec, res) -> dict:
    """A case's row of worst_case.csv: the worst run found and where it is."""
    w = spec.worst_case
    return {"metric": w.metric, "goal": "maximize" if w.maximize else "minimize", "value": res.value,
            "status": res.row["status"], "run_id": res.run.run_id,
            **{c: res.row.get(c) for c in column_names(spec.dispersions)}, "n_runs": res.n_runs}


def not_a_sample(summ: pd.DataFrame) -> pd.DataFrame:
    """The summary of a design's chosen points (levels, searches, Saltelli rows): their counts and
    extremes, without the estimates that would take them for a random sample (rare_event.csv,
    worst_case.csv or sensitivity.csv has the design's own), marked random = false."""
    estimates = [c for c in summ if c.endswith(("_lo", "_hi", "_tol_95_95", "_mean", "_std", "_median", "_p95",
                                                "_p99"))
                 or c in ("p_fail", "p_diverge", "success_lower_95") or c.startswith("claim_")]
    blank = pd.DataFrame(math.nan, index=summ.index, columns=estimates)  # in one block: the metrics make hundreds
    kept = pd.concat([summ.drop(columns=estimates), blank], axis=1)[list(summ.columns)]
    return kept.assign(random=False, random_sample=False, mean_no_interval="")


def stopping_table(spec: Spec, runs: pd.DataFrame) -> pd.DataFrame:
    """Per case of a [stopping] study: replicates judged, closed or not and why, the measures,
    P(fail) with its interval (exact for the sequential design where it can be), and the design's
    exact error rates and expected runs at the claimed reliability."""
    labels = {c.case_id: c.values for c in cases_of(spec)}
    figures = design_figures(spec.stopping)
    rows = []
    for case_id, s in case_states(spec, runs).items():
        e = estimate(spec.stopping, s)
        rows.append({**labels[case_id], "case_id": case_id, "replicates": s.judged, "closed": s.closed,
                     "why": s.why, "failures": s.failures, "p_fail": e.p_fail, "p_fail_lo": e.lo,
                     "p_fail_hi": e.hi, "success_lower_95": e.success_lower_95, "interval": e.how,
                     "p_fail_halfwidth": s.p_fail_halfwidth,
                     **{f"{m}_mean_halfwidth": hw for m, hw in s.mean_halfwidths.items()}, "claim": s.claim,
                     **figures})
    return pd.DataFrame(rows)


def sequential_summary(summ: pd.DataFrame, runs: pd.DataFrame, stopping: pd.DataFrame) -> pd.DataFrame:
    """The summary of a [stopping] study: each random case's P(fail) interval and success bound
    from its sequential design (stopping.csv), the fixed-n zero-failure claim left empty (the data
    chose n), and a note on the t intervals, which are fixed-n intervals on that sample."""
    by_case = stopping.set_index("case_id")
    keys = [c for c in summ.columns[:list(summ.columns).index("n")] if c in runs]
    out = summ.copy()
    for i in range(len(summ)):
        inside = np.ones(len(runs), bool)
        for c in keys:  # NaN-aware: a case column may be empty
            v = summ.at[i, c]
            inside &= runs[c].isna().to_numpy() if pd.isna(v) else (runs[c] == v).to_numpy()
        case_id = runs.loc[inside, "case_id"].iloc[0]
        st = by_case.loc[case_id]
        if not summ.at[i, "random"]:
            continue
        out.loc[i, ["p_fail_lo", "p_fail_hi", "success_lower_95"]] = \
            [st["p_fail_lo"], st["p_fail_hi"], st["success_lower_95"]]
        out.loc[i, "interval_note"] = (f"P(fail) interval {st['interval']}; metric t intervals are fixed-n "
                                       "intervals on a sample whose size the data chose")
    return out.assign(**{c: math.nan for c in out if c.startswith("claim_")})

