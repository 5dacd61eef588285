"""Which stored rows belong to a study: set arithmetic on run ids and code versions, never counts.

A row belongs to the study of a store when its run id is a run of the frozen
spec and its code version is the one study.toml records. `run`, `status` and
`analyze` all count through here, so they agree on the same set of rows.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from pipeline.vocabulary import METRICS
from pipeline.store.store import StoredRows

if TYPE_CHECKING:
    import pandas as pd

# what a summary or a design's decisions read of a row: its identity, outcome and every metric
STATE_COLUMNS = ["run_id", "code_version", "case_id", "replicate", "status", "t_end_s", *METRICS]


@dataclass(frozen=True)
class Inventory:
    """The stored rows of a store set against the run ids of its spec and a code version."""

    expected: set[str]  # run ids of the spec
    done: set[str]  # ... stored by the code version
    stale: int  # rows of the spec stored by another code version
    stale_versions: tuple[str, ...]
    stale_files: tuple[Path, ...]  # the chunks that hold them
    foreign: int  # rows whose id is no run of the spec
    statuses: Counter  # the study's rows (one per done id) by status

    @property
    def missing(self) -> set[str]:
        """Run ids of the spec with no row of the code version."""
        return self.expected - self.done


def take_inventory(stored: StoredRows, expected: set[str], version: str) -> Inventory:
    """Set the stored rows against the spec's run ids and the code version."""
    of_spec = [r for r in stored.rows if r.run_id in expected]
    current = [r for r in of_spec if r.code_version == version]
    stale = [r for r in of_spec if r.code_version != version]
    done: dict[str, str] = {}  # run id: status of its first row
    for r in current:
        done.setdefault(r.run_id, r.status)
    return Inventory(
        expected=set(expected), done=set(done), stale=len(stale),
        stale_versions=tuple(sorted({r.code_version or "unknown" for r in stale})),
        stale_files=tuple(dict.fromkeys(r.file for r in stale)), foreign=len(stored.rows) - len(of_spec),
        statuses=Counter(done.values()))


def study_rows(runs: pd.DataFrame, expected: set[str], version: str) -> pd.DataFrame:
    """The rows of ``runs`` that belong to the study (one per run id), in run id order."""
    keep = runs["run_id"].isin(expected) & (runs["code_version"] == version)
    return (runs[keep].drop_duplicates("run_id").sort_values("run_id", kind="stable")
            .reset_index(drop=True))


def version_rows(runs: pd.DataFrame, version: str) -> pd.DataFrame:
    """The rows of ``runs`` made by a code version (one per run id), in run id order."""
    return study_rows(runs, set(runs["run_id"]), version)
