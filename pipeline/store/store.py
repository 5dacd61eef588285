"""The result store of one study (STUDIES.md): study.toml, runs/, traces/, analysis/.

Chunks are written to a hidden temporary name and renamed into place, so a
crash at any instant leaves only whole files; hidden (. and _) files are
skipped by pandas/pyarrow readers. A lock file keeps one ``pipeline run`` per
store.
"""

from __future__ import annotations

import fcntl
import os
import uuid
from collections import Counter
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import tomli_w

from pipeline.store.columns import SCHEMA


class StoreBusy(RuntimeError):
    """Another process holds the store's lock."""


@dataclass(frozen=True)
class PartScan:
    """What the run chunks hold: the ids of whole files and the files that cannot be read."""

    run_ids: set[str]
    statuses: Counter  # rows by status
    corrupt: list[tuple[Path, str]]


class Store:
    """The folder of one study's results."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.runs = self.root / "runs"
        self.traces = self.root / "traces"
        self.analysis = self.root / "analysis"
        self.spec_path = self.root / "study.toml"

    def exists(self) -> bool:
        """True when a study has been frozen here."""
        return self.spec_path.is_file()

    @contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the store's lock (released by the OS even if the process is killed)."""
        self.root.mkdir(parents=True, exist_ok=True)
        with open(self.root / ".lock", "a+") as f:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                f.seek(0)
                holder = f.read().strip() or "another process"
                raise StoreBusy(f"{self.root} is in use by {holder}; wait for it to finish") from None
            f.truncate(0)
            f.write(f"pid {os.getpid()}")
            f.flush()
            try:
                yield
            finally:
                f.truncate(0)

    def freeze(self, document: dict) -> None:
        """Write study.toml (atomically)."""
        self.root.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(self.spec_path, tomli_w.dumps(document).encode())

    def part_files(self) -> list[Path]:
        """The visible chunk files of runs/, in name order."""
        if not self.runs.is_dir():
            return []
        return sorted(p for p in self.runs.glob("*.parquet") if not p.name.startswith((".", "_")))

    def scan(self) -> PartScan:
        """Read every chunk whole; a file that fails to read (truncated, corrupt) is reported."""
        ids: set[str] = set()
        statuses: Counter = Counter()
        corrupt = []
        for path in self.part_files():
            try:
                t = pq.read_table(path, schema=SCHEMA)
            except (OSError, pa.ArrowException) as err:
                corrupt.append((path, str(err).splitlines()[0]))
                continue
            ids.update(t.column("run_id").to_pylist())
            statuses.update(t.column("status").to_pylist())
        return PartScan(ids, statuses, corrupt)

    def quarantine(self, path: Path) -> Path:
        """Hide a corrupt chunk from readers (kept for inspection as _corrupt.<name>)."""
        target = path.with_name(f"_corrupt.{path.name}")
        os.replace(path, target)
        return target

    def remove_temporaries(self) -> None:
        """Delete half-written temporary files left by a killed run."""
        for folder in (self.runs, self.traces):
            if folder.is_dir():
                for p in folder.glob(".*.tmp"):
                    p.unlink()

    def write_rows(self, table: pa.Table) -> Path:
        """Append one chunk of rows as a new Parquet file."""
        self.runs.mkdir(parents=True, exist_ok=True)
        path = self.runs / f"part-{uuid.uuid4().hex}.parquet"
        atomic_write_table(table, path)
        return path

    def write_trace(self, run_id: str, trace: pd.DataFrame) -> Path:
        """Keep the time series of one run as traces/<run_id>.parquet."""
        self.traces.mkdir(parents=True, exist_ok=True)
        path = self.traces / f"{run_id}.parquet"
        atomic_write_table(pa.Table.from_pandas(trace.assign(run_id=run_id), preserve_index=False), path)
        return path

    def read_runs(self, columns: list[str] | None = None) -> pd.DataFrame:
        """The stored rows (what ``pd.read_parquet(store/'runs')`` gives), or some of their columns."""
        if not self.part_files():
            empty = SCHEMA.empty_table()
            return (empty.select(columns) if columns else empty).to_pandas()
        return pd.read_parquet(self.runs, columns=columns)


@contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A hidden temporary path to write; on success it is fsynced and renamed to ``path``."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def atomic_write_table(table: pa.Table, path: Path) -> None:
    """Write a Parquet file atomically."""
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    pa.default_memory_pool().release_unused()  # keep a long study's memory flat


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write a small file atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
