"""The summary `pipeline run` prints: per case, runs stored, outcome counts and mean MSE."""

from __future__ import annotations

import pandas as pd

from pipeline.expand.runs import case_label, cases
from pipeline.spec.load import Spec
from pipeline.store.inventory import STATE_COLUMNS, study_rows, version_rows
from pipeline.store.store import Store
from pipeline.version import CODE_VERSION


def summary_text(spec: Spec, store: Store, expected: set[str]) -> str:
    """The summary table of the study's rows, as printed."""
    with pd.option_context("display.width", 160, "display.max_columns", 20,
                           "display.float_format", "{:.4g}".format):
        return summary_table(spec, study_table(spec, store, expected)).to_string()


def summary_table(spec: Spec, rows: pd.DataFrame) -> pd.DataFrame:
    """Per case: runs stored, ok / diverged / error counts and mean MSE x, y, z."""
    labels = {c.case_id: case_label(c.values) for c in cases(spec)}
    g = rows.groupby("case_id", sort=False)
    out = pd.DataFrame({"n": g.size()})
    for status in ("ok", "diverged", "error"):
        out[status] = g["status"].apply(lambda s, status=status: int((s == status).sum()))
    for m in ("mse_x", "mse_y", "mse_z"):
        out[m] = g[m].mean()
    out = out.loc[[c for c in labels if c in out.index]]
    out.index = pd.Index([labels[c] for c in out.index], name="case")
    return out


def study_table(spec: Spec, store: Store, expected: set[str]) -> pd.DataFrame:
    """The study's rows of this code version (for [stopping], those its decisions rest on; for an
    adaptive design, those its algorithms asked for)."""
    if spec.adaptive:
        from pipeline.expand.adaptive import progress, stored_rows

        rows = version_rows(store.read_runs(STATE_COLUMNS), CODE_VERSION)
        return rows[rows["run_id"].isin(progress(spec, stored_rows(rows)).asked)]
    rows = study_rows(store.read_runs(STATE_COLUMNS), expected, CODE_VERSION)
    if spec.stopping:
        from pipeline.expand.stopping import case_states, judged, run_ids_within

        rows = rows[rows["run_id"].isin(run_ids_within(spec, judged(case_states(spec, rows))))]
    return rows
