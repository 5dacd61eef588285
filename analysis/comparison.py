"""What changed between two stores of the same question (compare.csv): per case and metric the two
means and the change with its 95% interval, and P(fail) in each with the interval of their change.

Runs are paired by replicate only when the two frozen specs show that replicate r saw the same
draw in both (same seed, dispersions, sampler and correlations; for a QMC sampler the same
design size too). Paired: the paired t interval over the pairs where both runs ended ok, McNemar's
exact test and Newcombe's paired score interval for P(fail) over every pair. Unpaired: Welch's
interval over each store's ok runs, Newcombe's hybrid score interval for P(fail). A case with no
random input is one known value, against which the other store's sample is shifted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from analysis.stats.differences import (mcnemar_exact, mean_change_from, newcombe_paired, newcombe_unpaired,
                                        paired_mean_change, proportion_change_from, welch_mean_change)
from analysis.stats.summary import in_sweep_order, is_random
from analysis.stored import case_columns, load, study
from pipeline.errors import SpecError
from pipeline.inference.requirements import fails_requirements
from pipeline.spec.load import load_spec
from pipeline.spec.study import Spec
from pipeline.vocabulary import METRICS

# after the case columns: compare.csv's columns (docs/spec.md, "Comparing and verifying"), then the EXTRA ones
COLUMNS = ["metric", "base_mean", "cand_mean", "diff", "diff_lo", "diff_hi", "paired", "n_pairs", "p_fail_base",
           "p_fail_cand", "p_fail_diff_lo", "p_fail_diff_hi"]
EXTRA = ["present", "n_base", "n_cand", "p_fail_diff", "runs_base", "runs_cand", "fail_base_only",
         "fail_cand_only", "mcnemar_p", "base_version", "cand_version"]


@dataclass(frozen=True)
class Side:
    """One store as a comparison reads it: its study's rows, its frozen spec and code version."""

    root: Path
    name: str
    version: str
    doc: dict[str, Any]
    spec: Spec
    runs: pd.DataFrame


@dataclass(frozen=True)
class Comparison:
    """compare.csv's table, the case columns it matched on, and whether (and why) runs were paired."""

    base: Side
    cand: Side
    case_cols: list[str]
    paired: bool
    why: str  # what the specs showed
    table: pd.DataFrame


def read_side(root: Path) -> Side:
    """A store's study rows (at the code version study.toml records), refused when it holds none or
    is not a random sample."""
    spec = load_spec(root / "study.toml")
    design = "sensitivity" if spec.sensitivity else "rare_event" if spec.rare_event else \
        "worst_case" if spec.worst_case else None
    if design:
        raise SpecError(root, design, "compare needs random samples of each case; this design's runs are "
                                      "its own (its estimate is in analysis/)")
    doc = study(root)
    runs = load(root)
    if runs.empty:
        raise SpecError(root, None, "holds no runs of its study yet (pipeline run first)")
    return Side(root, spec.name, doc.get("provenance", {}).get("code_version", "unknown"), doc, spec, runs)


def pairing(base: Spec, cand: Spec) -> tuple[bool, str]:
    """Whether replicate r of both studies saw the same draw and noise, from their frozen specs,
    and what decided it."""
    checks = [("seed", base.seed, cand.seed), ("dispersions", base.dispersions, cand.dispersions),
              ("sampler", base.sampler, cand.sampler), ("correlations", base.correlations, cand.correlations)]
    if base.sampler != "random":  # one scrambled design over all replicates: its size sets every point
        checks.append(("replicates (the QMC design's size)", base.replicates, cand.replicates))
    differ = [name for name, a, b in checks if a != b]
    if differ:
        return False, "unpaired: the specs differ in " + ", ".join(differ)
    return True, f"paired by replicate: same seed ({base.seed}), dispersions, sampler ({base.sampler}) and correlations"


def matching_columns(base: Side, cand: Side) -> list[str]:
    """Every case column of either store (a parameter one sweeps and the other fixes is matched on
    the other's value), each a column of both stores' rows."""
    cols = list(dict.fromkeys(case_columns(base.doc) + case_columns(cand.doc)))
    for side in (base, cand):
        missing = [c for c in cols if c not in side.runs]
        if missing:
            raise SpecError(side.root, None, f"its rows have no column {', '.join(missing)}, a case column of "
                                             "the other store: the two cannot be matched case by case")
    return cols


def key(values: tuple) -> tuple:
    """A case's values as a dictionary key (NaN, as an snr_db of unequal SNRs, equal to itself)."""
    return tuple(None if isinstance(v, float) and math.isnan(v) else v for v in values)


def by_case(runs: pd.DataFrame, cols: list[str]) -> dict[tuple, pd.DataFrame]:
    """The rows of each case, by its values of ``cols``."""
    if not cols:
        return {(): runs}
    return {key(k if isinstance(k, tuple) else (k,)): g for k, g in runs.groupby(cols, sort=False, dropna=False)}


def ok_values(runs: pd.DataFrame, metric: str) -> pd.Series:
    """A metric's values over the runs that ended ok (and measured it), by replicate."""
    ok = runs[(runs["status"] == "ok") & np.isfinite(runs[metric].to_numpy(float))]
    return ok.set_index("replicate")[metric].astype(float)


def mean_of(values: pd.Series) -> float:
    """The mean, NaN for no value."""
    return float(values.mean()) if len(values) else math.nan


def metric_change(base: pd.DataFrame, cand: pd.DataFrame, metric: str, paired: bool) -> dict[str, Any]:
    """Both means and the change of one metric in one case (means over ok runs; paired: over the
    pairs where both ended ok)."""
    b, c = ok_values(base, metric), ok_values(cand, metric)
    fixed_b, fixed_c = not is_random(base), not is_random(cand)
    if fixed_b or fixed_c:  # a known value: the other sample's interval, shifted
        est, pairs = known_change(b, c, fixed_b, fixed_c)
        pairs = pairs if paired else 0
    elif paired:
        common = b.index.intersection(c.index)
        b, c = b.loc[common], c.loc[common]
        est, pairs = paired_mean_change(b.to_numpy(), c.to_numpy()), len(common)
    else:
        est, pairs = welch_mean_change(b.to_numpy(), c.to_numpy()), 0
    return {"metric": metric, "base_mean": mean_of(b), "cand_mean": mean_of(c),
            "diff": est[0], "diff_lo": est[1], "diff_hi": est[2], "n_pairs": pairs, "n_base": len(b), "n_cand": len(c)}


def known_change(b: pd.Series, c: pd.Series, fixed_b: bool, fixed_c: bool) -> tuple[tuple[float, float, float], int]:
    """The change when one side (or both) is a case with no random input, one run whose value is what
    every replicate would give; and the pairs it makes (that value against each of the other's)."""
    if len(b) == 0 or len(c) == 0:  # the one run did not end ok (or no run of the other did)
        return (math.nan, math.nan, math.nan), 0
    if fixed_b and fixed_c:
        return (float(c.iloc[0] - b.iloc[0]), math.nan, math.nan), 1
    if fixed_b:
        return mean_change_from(float(b.iloc[0]), c.to_numpy(), +1), len(c)
    return mean_change_from(float(c.iloc[0]), b.to_numpy(), -1), len(b)


def failure_change(base: pd.DataFrame, cand: pd.DataFrame, requirements: dict[str, float],
                   paired: bool) -> dict[str, Any]:
    """P(fail) in each and the interval of cand - base (paired: over the replicates both stores hold)."""
    fb = fails_requirements(base, requirements).set_axis(base["replicate"])
    fc = fails_requirements(cand, requirements).set_axis(cand["replicate"])
    fixed_b, fixed_c = not is_random(base), not is_random(cand)
    out = {"mcnemar_p": math.nan, "fail_base_only": math.nan, "fail_cand_only": math.nan}
    if paired and not (fixed_b or fixed_c):
        common = fb.index.intersection(fc.index)
        fb, fc = fb.loc[common].to_numpy(), fc.loc[common].to_numpy()
        both, cand_only, base_only = int((fb & fc).sum()), int((fc & ~fb).sum()), int((fb & ~fc).sum())
        est = newcombe_paired(both, cand_only, base_only, int((~fb & ~fc).sum()))
        out |= {"mcnemar_p": mcnemar_exact(cand_only, base_only), "fail_base_only": base_only,
                "fail_cand_only": cand_only}
    elif fixed_b and fixed_c:
        est = (float(fc.iloc[0]) - float(fb.iloc[0]), math.nan, math.nan)
    elif fixed_b:
        est = proportion_change_from(float(fb.iloc[0]), int(fc.sum()), len(fc), +1)
    elif fixed_c:
        est = proportion_change_from(float(fc.iloc[0]), int(fb.sum()), len(fb), -1)
    else:
        est = newcombe_unpaired(int(fb.sum()), len(fb), int(fc.sum()), len(fc))
    return out | {"p_fail_base": float(np.mean(fb)), "p_fail_cand": float(np.mean(fc)), "p_fail_diff": est[0],
                  "p_fail_diff_lo": est[1], "p_fail_diff_hi": est[2], "runs_base": len(fb), "runs_cand": len(fc)}


def one_side(runs: pd.DataFrame, requirements: dict[str, float], metrics: list[str], side: str) -> list[dict]:
    """The rows of a case only one store holds: that store's means and P(fail), no change."""
    fails = fails_requirements(runs, requirements)
    return [{"metric": m, f"{side}_mean": mean_of(ok_values(runs, m)),
             f"n_{side}": len(ok_values(runs, m)), f"p_fail_{side}": float(fails.mean()), f"runs_{side}": len(runs),
             "present": f"{side} only"} for m in metrics]


def compare(base_root: str | Path, cand_root: str | Path) -> Comparison:
    """Compare the study rows of two stores case by case; raises SpecError when they share no case."""
    base, cand = read_side(Path(base_root)), read_side(Path(cand_root))
    paired, why = pairing(base.spec, cand.spec)
    cols = matching_columns(base, cand)
    cases_b, cases_c = by_case(base.runs, cols), by_case(cand.runs, cols)
    common = [k for k in cases_b if k in cases_c]
    if not common:
        raise SpecError(cand.root, None, f"shares no case with {base.root} (matched on {', '.join(cols) or 'no column'}"
                                         f"; base: {describe(cols, cases_b)}; cand: {describe(cols, cases_c)}): "
                                         "they are not two stores of the same question")
    requirements = dict(base.spec.requirements)  # the question is the baseline's
    metrics = [m for m in METRICS if m in base.runs and m in cand.runs]
    rows = []
    for k in common:
        failures = failure_change(cases_b[k], cases_c[k], requirements, paired)
        for m in metrics:
            rows.append({**dict(zip(cols, k)), **metric_change(cases_b[k], cases_c[k], m, paired), **failures,
                         "paired": paired, "present": "both"})
    for side, cases, other in (("base", cases_b, cases_c), ("cand", cases_c, cases_b)):
        rows += [{**dict(zip(cols, k)), **row} for k in cases if k not in other
                 for row in one_side(cases[k], requirements, metrics, side)]
    table = pd.DataFrame(rows).reindex(columns=cols + COLUMNS + EXTRA)
    table["base_version"], table["cand_version"] = base.version, cand.version
    order = {**cand.doc.get("sweep", {}), **base.doc.get("sweep", {})}
    return Comparison(base, cand, cols, paired, why, in_sweep_order(table, order))


def with_interval(est: float, lo: float, hi: float) -> str:
    """'est [lo, hi]', or the value alone where there is no interval."""
    if math.isnan(lo) and math.isnan(hi):
        return "" if math.isnan(est) else f"{est:.4g}"
    return f"{est:.4g} [{lo:.4g}, {hi:.4g}]"


def case_label(row: pd.Series, cols: list[str]) -> str:
    """A case's values, e.g. 'controller=linear, snr_db=40.0'."""
    return ", ".join(f"{c}={row[c]}" for c in cols) or "(single case)"


def means_view(result: Comparison) -> pd.DataFrame:
    """The table of metric changes as shown (screen, report): a row per case and metric both stores hold."""
    t = result.table[result.table["present"] == "both"]
    return pd.DataFrame({"case": [case_label(r, result.case_cols) for _, r in t.iterrows()], "metric": t["metric"],
                         "base": t["base_mean"].map("{:.4g}".format), "cand": t["cand_mean"].map("{:.4g}".format),
                         "cand - base [95%]": [with_interval(*v) for v in zip(t["diff"], t["diff_lo"], t["diff_hi"])],
                         "pairs": t["n_pairs"].astype(int)})


def failures_view(result: Comparison) -> pd.DataFrame:
    """The table of P(fail) as shown (screen, report): a row per case, both stores or one."""
    t = result.table.drop_duplicates(result.case_cols + ["present"]) if result.case_cols else result.table.head(1)
    return pd.DataFrame({"case": [case_label(r, result.case_cols) for _, r in t.iterrows()], "in": t["present"],
                         "P(fail) base": t["p_fail_base"].map("{:.3g}".format),
                         "P(fail) cand": t["p_fail_cand"].map("{:.3g}".format),
                         "cand - base [95%]": [with_interval(*v) for v in zip(t["p_fail_diff"], t["p_fail_diff_lo"],
                                                                             t["p_fail_diff_hi"])],
                         "McNemar p": t["mcnemar_p"].map(lambda p: "" if math.isnan(p) else f"{p:.3g}")})


def notes(result: Comparison) -> list[str]:
    """What was compared, at which code versions, and how."""
    b, c = result.base, result.cand
    lines = [f"base {b.root} ({b.name}, code version {b.version}); cand {c.root} ({c.name}, code version {c.version})",
             result.why + "; matched on " + (", ".join(result.case_cols) or "the single case"),
             "means are over the runs that ended ok" + (" (over the pairs in which both did)" if result.paired else "")
             + "; P(fail) counts every run, failure as the base's [requirements] define it"]
    if dict(b.spec.requirements) != dict(c.spec.requirements):
        lines.append(f"note: the cand's [requirements] differ ({dict(c.spec.requirements)}); the base's are used")
    only = result.table[result.table["present"] != "both"].drop_duplicates(result.case_cols + ["present"])
    for _, row in only.iterrows():
        lines.append(f"in {row['present'].replace(' only', '')} only: {case_label(row, result.case_cols)}")
    return lines


def describe(cols: list[str], cases: dict[tuple, pd.DataFrame]) -> str:
    """The cases of a store, as a short list of their values."""
    labels = [", ".join(f"{c}={v}" for c, v in zip(cols, k)) for k in list(cases)[:4]]
    return "; ".join(labels) + (f" and {len(cases) - 4} more" if len(cases) > 4 else "")
