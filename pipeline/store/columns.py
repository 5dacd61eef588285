"""The columns of the run table (STUDIES.md) and the row of one finished run.

Every run parameter is a column (vectors as _xx/_yy/_zz, the engine matrices
of a custom geometry as JSON text), so the table is self-describing and every
chunk file has the same Arrow schema. ``code_version`` names the code that
made the row (pipeline/version.py).
"""

from __future__ import annotations

import json
import math
from dataclasses import fields
from typing import Any

import pyarrow as pa

from pipeline.expand.run import Run
from pipeline.sim.params import MATRIX_FIELDS, VECTOR_FIELDS, RunParams
from pipeline.sim.simulate import RunResult
from pipeline.version import CODE_VERSION

AXES = ("xx", "yy", "zz")
METRIC_COLUMNS = ("mse_x", "mse_y", "mse_z", "max_tilt_deg", "sat_frac", "fuel_kg", "max_err_m",
                  "final_err_m")
IDENTITY = [("run_id", pa.string()), ("case_id", pa.string()), ("replicate", pa.int64()),
            ("seed", pa.int64()), ("status", pa.string()), ("t_end_s", pa.float64()),
            ("error", pa.string()), ("cause", pa.string()), ("snr_db", pa.float64()),
            ("random", pa.bool_()), ("code_version", pa.string())]


def parameter_columns() -> list[tuple[str, pa.DataType]]:
    """One column per scalar run parameter, three per vector, JSON text per engine matrix."""
    cols: list[tuple[str, pa.DataType]] = []
    for f in fields(RunParams):
        if f.name == "seed":
            continue
        if f.name in VECTOR_FIELDS:
            cols += [(f"{f.name}_{a}", pa.float64()) for a in AXES]
        elif isinstance(f.default, str) or f.name in MATRIX_FIELDS:
            cols.append((f.name, pa.string()))
        elif isinstance(f.default, int) and not isinstance(f.default, bool):
            cols.append((f.name, pa.int64()))
        else:
            cols.append((f.name, pa.float64()))
    return cols


SCHEMA = pa.schema(IDENTITY + parameter_columns() + [(m, pa.float64()) for m in METRIC_COLUMNS]
                   + [("wall_s", pa.float64())])


def parameter_values(params: RunParams | None) -> dict[str, Any]:
    """The parameter columns of a run (all null when it has no valid parameters)."""
    if params is None:
        return {}
    out: dict[str, Any] = {}
    for f in fields(RunParams):
        value = getattr(params, f.name)
        if f.name == "seed":
            continue
        if f.name in VECTOR_FIELDS:
            out.update({f"{f.name}_{a}": v for a, v in zip(AXES, value)})
        elif f.name in MATRIX_FIELDS:
            out[f.name] = None if value is None else json.dumps(value)
        else:
            out[f.name] = value
    return out


def run_row(run: Run, result: RunResult | None, error: str, wall_s: float) -> dict[str, Any]:
    """The stored row of a run: its identity, parameters, outcome and metrics."""
    row: dict[str, Any] = {
        "run_id": run.run_id, "case_id": run.case_id, "replicate": run.replicate,
        "seed": run.params.seed if run.params else None, "snr_db": run.snr_db, "random": run.random,
        "code_version": CODE_VERSION, "wall_s": wall_s, **parameter_values(run.params),
    }
    if result is None:
        row.update(status="error", error=error, cause="", t_end_s=math.nan,
                   **{m: math.nan for m in METRIC_COLUMNS})
    else:
        row.update(status=result.status, error=None, cause=result.cause,
                   t_end_s=result.metrics["t_end_s"], **{m: result.metrics[m] for m in METRIC_COLUMNS})
    return row


def table(rows: list[dict[str, Any]]) -> pa.Table:
    """Rows as an Arrow table of the fixed schema."""
    return pa.Table.from_pylist(rows, schema=SCHEMA)
