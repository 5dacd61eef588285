"""Variance-based sensitivity (Sobol' indices) of a [sensitivity] study, with SALib.

Replicate r of a case is row r of the study's Saltelli design (pipeline/expand/draws.py), so the
metric in replicate order is SALib's Y; ``SALib.analyze.sobol.analyze`` gives the first-order and
total indices with their bootstrap 95% intervals.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.vocabulary import MSE_METRICS

SOBOL_METRICS = MSE_METRICS + ("max_tilt_deg", "fuel_kg")
"""The metrics a Sobol' study reports (sensitivity.csv): the tracking errors, the tilt and the fuel, a
chosen subset of the metrics."""


def sobol_indices(runs: pd.DataFrame, case_cols: list[str], parameters: list[str], n_rows: int,
                  seed: int, metrics: tuple[str, ...] = SOBOL_METRICS) -> pd.DataFrame:
    """Per case, parameter and metric: S1, S1_conf, ST, ST_conf. ``parameters`` are the design's
    columns in order; a case is analyzed once all its ``n_rows`` runs have the metric."""
    from SALib.analyze import sobol

    problem = {"num_vars": len(parameters), "names": parameters, "bounds": [[0.0, 1.0]] * len(parameters)}
    groups = runs.groupby(case_cols, sort=False, dropna=False) if case_cols else [((), runs)]
    rows = []
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        g = g.sort_values("replicate")
        if list(g["replicate"]) != list(range(n_rows)):
            continue
        for m in metrics:
            y = g[m].to_numpy(float)
            if not np.all(np.isfinite(y)) or np.ptp(y) == 0:
                continue
            res = sobol.analyze(problem, y, calc_second_order=False, print_to_console=False, seed=seed)
            for i, p in enumerate(parameters):
                rows.append({**dict(zip(case_cols, key)), "parameter": p, "metric": m,
                             "S1": float(res["S1"][i]), "S1_conf": float(res["S1_conf"][i]),
                             "ST": float(res["ST"][i]), "ST_conf": float(res["ST_conf"][i])})
    return pd.DataFrame(rows)
