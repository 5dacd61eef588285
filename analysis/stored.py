"""Read a result store for analysis: its runs as a DataFrame, its frozen study and its traces."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline.expand.cases import run_ids
from pipeline.expand import adaptive, stopping
from pipeline.sim.params import stored_columns
from pipeline.spec.load import load_spec
from pipeline.store.inventory import study_rows, version_rows
from pipeline.store.store import Store


def load(store: str | Path) -> pd.DataFrame:
    """The runs of a store's study, one row per run id in id order: the rows of its frozen spec
    made by the code version study.toml records; for a [stopping] study those its decisions rest
    on, for an adaptive design those its algorithms asked for (``pd.read_parquet(store/'runs')``
    gives every stored row, stale or foreign included)."""
    s = Store(store)
    spec = load_spec(s.spec_path)
    if spec.adaptive:  # the runs its algorithms asked for
        rows = version_rows(s.read_runs(), s.code_version())
        return rows[rows["run_id"].isin(adaptive.progress(spec, adaptive.stored_rows(rows)).asked)] \
            .reset_index(drop=True)
    rows = study_rows(s.read_runs(), run_ids(spec), s.code_version())
    if spec.stopping:  # only the replicates its decisions rest on
        rows = rows[rows["run_id"].isin(stopping.run_ids_within(spec, stopping.judged(stopping.case_states(spec, rows))))]
    return rows.reset_index(drop=True)


def study(store: str | Path) -> dict[str, Any]:
    """The resolved spec frozen in study.toml."""
    with open(Path(store) / "study.toml", "rb") as f:
        return tomllib.load(f)


def case_columns(doc: dict[str, Any]) -> list[str]:
    """The columns that tell the cases apart (controller first): each swept parameter's column,
    or the element columns of a swept vector such as inertia_scale."""
    names = sorted(doc.get("sweep", {}), key=lambda n: n != "controller")
    return [c for n in names for c in stored_columns(n)]


def dispersed_columns(doc: dict[str, Any], runs: pd.DataFrame) -> list[str]:
    """The run columns that dispersions draw (a vector as its elements' columns)."""
    return [c for name in doc.get("dispersions", {}) for c in stored_columns(name) if c in runs]


def traces(store: str | Path, run_ids: list[str] | None = None) -> pd.DataFrame:
    """The kept time series (all, or of some runs), with their run_id column."""
    folder = Path(store) / "traces"
    files = sorted(folder.glob("*.parquet")) if folder.is_dir() else []
    if run_ids is not None:
        files = [f for f in files if f.stem in set(run_ids)]
    if not files:
        return pd.DataFrame(columns=["run_id", "t"])
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
