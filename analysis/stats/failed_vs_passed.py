"""What separates failed runs from passed ones (failure_drivers.csv): does a dispersed parameter differ between them?

Per case and dispersed parameter, a two-sample Kolmogorov-Smirnov test
(``scipy.stats.ks_2samp``) between the parameter's values in failed and in
passed runs, its p-value Holm-adjusted over the case's parameters (one case
asks as many questions as it has parameters); and, for a parameter, the
failure rate per quintile of its values. For random samples only: the points
of an adaptive design or a Saltelli design are chosen, not drawn.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from pipeline.inference.intervals import proportion_interval
from pipeline.inference.requirements import fails_requirements


COLUMNS = ["parameter", "ks_stat", "p_value", "p_holm", "n_fail", "n_pass", "note"]


def holm(p: np.ndarray) -> np.ndarray:
    """Holm's step-down adjusted p-values (Holm 1979): the i-th smallest of m is multiplied by
    m - i + 1, made non-decreasing in that order and capped at 1; family-wise error control."""
    p = np.asarray(p, float)
    order = np.argsort(p, kind="stable")
    scaled = np.maximum.accumulate((len(p) - np.arange(len(p))) * p[order])
    out = np.empty_like(p)
    out[order] = np.minimum(scaled, 1.0)
    return out


def failure_drivers(runs: pd.DataFrame, case_cols: list[str], parameters: list[str],
                    requirements: dict[str, float], correlated: dict[str, list[str]] | None = None
                    ) -> pd.DataFrame:
    """Per case and parameter: ks_stat, p_value, its Holm adjustment over the case's parameters,
    n_fail, n_pass (cases with both kinds of run), and a note naming the parameters a copula
    correlates it with (``correlated``), whose influence a KS difference may be; the strongest
    driver first within each case."""
    runs = runs.assign(_failed=fails_requirements(runs, requirements).to_numpy())
    groups = runs.groupby(case_cols, sort=False, dropna=False) if case_cols else [((), runs)]
    rows = []
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        failed, passed = g[g["_failed"]], g[~g["_failed"]]
        if failed.empty or passed.empty:
            continue
        case_rows = []
        for p in parameters:
            a, b = failed[p].dropna().to_numpy(float), passed[p].dropna().to_numpy(float)
            if len(a) == 0 or len(b) == 0 or np.ptp(np.r_[a, b]) == 0:
                continue
            test = stats.ks_2samp(a, b)
            others = (correlated or {}).get(p, [])
            case_rows.append({**dict(zip(case_cols, key)), "parameter": p, "ks_stat": float(test.statistic),
                              "p_value": float(test.pvalue), "n_fail": len(a), "n_pass": len(b),
                              "note": f"correlated with {', '.join(others)}: the difference may be theirs"
                              if others else ""})
        for row, adjusted in zip(case_rows, holm([r["p_value"] for r in case_rows])):
            row["p_holm"] = float(adjusted)
        rows += case_rows
    out = pd.DataFrame(rows, columns=[*case_cols, *COLUMNS])
    if out.empty:
        return out
    order = case_cols + ["ks_stat"]
    return out.sort_values(order, ascending=[True] * len(case_cols) + [False], kind="stable").reset_index(drop=True)


def by_quintile(runs: pd.DataFrame, parameter: str, requirements: dict[str, float]) -> pd.DataFrame:
    """The failure rate (exact 95% interval) per quintile of a parameter's values."""
    x = runs[parameter].to_numpy(float)
    ok = np.isfinite(x)
    failed = fails_requirements(runs, requirements).to_numpy()[ok]
    band = pd.qcut(x[ok], 5, duplicates="drop")
    rows = []
    for interval in band.categories:
        inside = np.asarray(band == interval)
        p, lo, hi = proportion_interval(int(failed[inside].sum()), int(inside.sum()))
        rows.append({"parameter": parameter, "quintile": str(interval), "n": int(inside.sum()),
                     "p_fail": p, "p_fail_lo": lo, "p_fail_hi": hi})
    return pd.DataFrame(rows)
