"""The stored row of one finished run: its identity, parameters, outcome and metrics.

Kept free of pyarrow and pandas, so that a worker process starts quickly;
``pipeline/store/columns.py`` gives the same columns their Arrow types.
"""

from __future__ import annotations

import json
import math
from dataclasses import fields
from typing import TYPE_CHECKING, Any

from pipeline.expand.run import Run
from pipeline.sim.params import ELEMENTS, MATRIX_FIELDS, RunParams, elements, stored_columns
from pipeline.version import CODE_VERSION
from pipeline.vocabulary import METRICS

if TYPE_CHECKING:
    from pipeline.sim.flight import RunResult

def parameter_values(params: RunParams | None) -> dict[str, Any]:
    """The parameter columns of a run (all null when it has no valid parameters)."""
    if params is None:
        return {}
    out: dict[str, Any] = {}
    for f in fields(RunParams):
        value = getattr(params, f.name)
        if f.name == "seed":
            continue
        if f.name in ELEMENTS:
            out.update(element_columns(f.name, elements(f.name, value)))
        elif f.name in MATRIX_FIELDS:
            out[f.name] = None if value is None else json.dumps(value)
        else:
            out[f.name] = value
    return out


def element_columns(name: str, values: tuple) -> dict[str, Any]:
    """The columns of a vector parameter's elements (``ELEMENTS[name]`` order), by ``stored_columns``."""
    return dict(zip(stored_columns(name), values))


def refused_columns(case_params: RunParams, drawn: dict[str, Any]) -> dict[str, Any]:
    """The parameter columns of a run whose drawn values make no valid vehicle: its case's, with
    the values drawn (None where unknown) in the dispersed parameters' columns."""
    out = parameter_values(case_params)
    for name, value in drawn.items():
        if name in ELEMENTS:  # a draw of every element, one for all, or None (unknown)
            values = elements(name, value) if isinstance(value, tuple) else (value,) * len(ELEMENTS[name])
            out.update(element_columns(name, values))
        else:
            out[name] = value
    return out


def run_row(run: Run, result: RunResult | None, error: str, wall_s: float) -> dict[str, Any]:
    """The stored row of a run: its identity, parameters, outcome and metrics."""
    row: dict[str, Any] = {
        "run_id": run.run_id, "case_id": run.case_id, "replicate": run.replicate,
        "seed": run.params.seed if run.params else None, "snr_db": run.snr_db, "random": run.random, "level": run.level,
        "code_version": CODE_VERSION, "wall_s": wall_s,
        **(parameter_values(run.params) if run.params is not None else
           refused_columns(run.base, run.drawn or {}) if run.base is not None else {}),
    }
    if result is None:
        row.update(status="error", error=error, cause="", t_end_s=math.nan,
                   **{m: math.nan for m in METRICS})
    else:
        row.update(status=result.status, error=None, cause=result.cause,
                   t_end_s=result.metrics["t_end_s"], **{m: result.metrics[m] for m in METRICS})
    return row
