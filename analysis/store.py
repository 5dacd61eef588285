"""Read a result store for analysis: its runs as a DataFrame, its frozen study and its traces."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import pandas as pd


def load(store: str | Path) -> pd.DataFrame:
    """The runs of a store, one row per run (``pd.read_parquet(store/'runs')``)."""
    return pd.read_parquet(Path(store) / "runs")


def study(store: str | Path) -> dict[str, Any]:
    """The resolved spec frozen in study.toml."""
    with open(Path(store) / "study.toml", "rb") as f:
        return tomllib.load(f)


def case_columns(doc: dict[str, Any]) -> list[str]:
    """The swept parameters: the columns that tell the cases apart (controller first)."""
    names = list(doc.get("sweep", {}))
    return sorted(names, key=lambda n: n != "controller")


def dispersed_columns(doc: dict[str, Any], runs: pd.DataFrame) -> list[str]:
    """The run columns that dispersions draw (per-axis inertia as its three columns)."""
    out = []
    for name, d in doc.get("dispersions", {}).items():
        axes = [f"{name}_{a}" for a in ("xx", "yy", "zz")]
        out += axes if all(c in runs for c in axes) and name not in runs else [name]
    return out


def traces(store: str | Path, run_ids: list[str] | None = None) -> pd.DataFrame:
    """The kept time series (all, or of some runs), with their run_id column."""
    folder = Path(store) / "traces"
    files = sorted(folder.glob("*.parquet")) if folder.is_dir() else []
    if run_ids is not None:
        files = [f for f in files if f.stem in set(run_ids)]
    if not files:
        return pd.DataFrame(columns=["run_id", "t"])
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
