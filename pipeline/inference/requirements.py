"""Which runs meet the study's requirements, each ``<metric>_max`` / ``<metric>_min`` judged apart.

A run that did not end ok fails. An ok run breaks a requirement when its metric
passes the bound. When the metric is empty (NaN: the ``osc_tilt_deg`` of a run
that flew less than 40 s, docs/model.md, "Oscillation") the requirement is not
judged for that run: neither a pass nor a failure, and counted apart. pandas
only (no scipy.stats), so that `pipeline run`'s table loads nothing more.
"""

from __future__ import annotations

import pandas as pd

MARGIN_REQUIREMENTS = ("gm_db_min", "pm_deg_min")  # judged on the margins table, not on a run's metrics


def run_requirements(requirements: dict[str, float]) -> dict[str, tuple[str, str, float]]:
    """The requirements a run's own metrics are judged by: key -> (metric, "max" or "min", bound)."""
    out = {}
    for key, bound in requirements.items():
        metric, _, side = key.rpartition("_")
        if side in ("max", "min") and key not in MARGIN_REQUIREMENTS:
            out[key] = (metric, side, float(bound))
    return out


def requirement_label(key: str, requirements: dict[str, float]) -> str:
    """A requirement as the condition that breaks it, e.g. ``mse_z>1`` for ``mse_z_max = 1``."""
    metric, side, bound = run_requirements(requirements)[key]
    return f"{metric}{'>' if side == 'max' else '<'}{bound:g}"


def metric_of(runs: pd.DataFrame, key: str, metric: str) -> pd.Series:
    """The metric a requirement reads, as floats; a KeyError naming both if the runs lack it."""
    if metric not in runs:
        raise KeyError(f"requirement {key} needs the column {metric!r}, which these runs lack")
    return runs[metric].astype(float)


def broken(runs: pd.DataFrame, requirements: dict[str, float]) -> pd.DataFrame:
    """Per requirement (a column each): True for an ok run whose metric passes the bound."""
    ok = runs["status"] == "ok"
    out = {}
    for key, (metric, side, bound) in run_requirements(requirements).items():
        value = metric_of(runs, key, metric)
        out[key] = ok & (value > bound if side == "max" else value < bound)
    return pd.DataFrame(out, index=runs.index, dtype=bool)


def not_judged(runs: pd.DataFrame, requirements: dict[str, float]) -> pd.DataFrame:
    """Per requirement (a column each): True for an ok run whose metric is empty (NaN), on which
    the requirement cannot be judged."""
    ok = runs["status"] == "ok"
    out = {key: ok & metric_of(runs, key, metric).isna()
           for key, (metric, _, _) in run_requirements(requirements).items()}
    return pd.DataFrame(out, index=runs.index, dtype=bool)


def fails_requirements(runs: pd.DataFrame, requirements: dict[str, float]) -> pd.Series:
    """True for a run that did not end ok or broke a <metric>_max / <metric>_min bound; a bound
    on an empty metric is not judged (``not_judged``), so it fails no run."""
    return (runs["status"] != "ok") | broken(runs, requirements).any(axis=1)
