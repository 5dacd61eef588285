"""The columns of the run table (docs/spec.md, "The result store") as one fixed Arrow schema.

Every run parameter is a column (a vector one per element, ``{name}_{element}`` of
``params.ELEMENTS``: inertia as _xx/_yy/_zz, per engine _0 ... _7; the engine matrices
of a custom geometry as JSON text), so the table is self-describing and every
chunk file has the same schema. ``code_version`` names the code that made the
row (pipeline/version.py); the row itself is built in ``pipeline/store/row.py``.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import pyarrow as pa

from pipeline.sim.params import ELEMENTS, MATRIX_FIELDS, RunParams, stored_columns
from pipeline.vocabulary import METRICS

IDENTITY = [("run_id", pa.string()), ("case_id", pa.string()), ("replicate", pa.int64()),
            ("seed", pa.int64()), ("status", pa.string()), ("t_end_s", pa.float64()),
            ("error", pa.string()), ("cause", pa.string()), ("snr_db", pa.float64()),
            ("random", pa.bool_()), ("level", pa.int64()), ("code_version", pa.string())]


def parameter_columns() -> list[tuple[str, pa.DataType]]:
    """One column per scalar run parameter, one per element of a vector, JSON text per engine matrix."""
    cols: list[tuple[str, pa.DataType]] = []
    for f in fields(RunParams):
        if f.name == "seed":
            continue
        if f.name in ELEMENTS:
            cols += [(c, pa.float64()) for c in stored_columns(f.name)]
        elif isinstance(f.default, bool):
            cols.append((f.name, pa.bool_()))
        elif isinstance(f.default, str) or f.name in MATRIX_FIELDS:
            cols.append((f.name, pa.string()))
        elif isinstance(f.default, int) and not isinstance(f.default, bool):
            cols.append((f.name, pa.int64()))
        else:
            cols.append((f.name, pa.float64()))
    return cols


SCHEMA = pa.schema(IDENTITY + parameter_columns() + [(m, pa.float64()) for m in METRICS]
                   + [("wall_s", pa.float64())])


def table(rows: list[dict[str, Any]]) -> pa.Table:
    """Rows as an Arrow table of the fixed schema."""
    return pa.Table.from_pylist(rows, schema=SCHEMA)
