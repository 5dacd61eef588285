"""The result store of one study (docs/spec.md, "The result store"): study.toml, runs/, quarantine/, traces/, analysis/.

Chunks are written to a hidden temporary name and renamed into place, so a
crash at any instant leaves only whole files (a temporary's name ends in .tmp,
which no reader's glob of ``runs/**/*.parquet`` takes). A chunk that fails to
read is moved whole to quarantine/, out of every reader's way (pandas skips
names that start with _ or ., but duckdb and polars read every file a glob
finds). A lock file keeps one ``pipeline run`` per store. study.toml records
the code version that makes the rows; chunks of another version are moved to
stale/ when a run redoes them.
"""

from __future__ import annotations

import fcntl
import os
import tomllib
import uuid
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Iterator, NamedTuple

import pyarrow as pa
import pyarrow.parquet as pq
import tomli_w

from pipeline.errors import StoreBusy, StorePathError
from pipeline.store.columns import SCHEMA
from pipeline.version import CODE_VERSION, installed

if TYPE_CHECKING:
    import pandas as pd


PROVENANCE_LIBRARIES = ("numpy", "scipy", "numba", "pandas", "pyarrow", "control", "openturns", "SALib", "lander-mc")
LEGACY_CORRUPT = "_corrupt."  # how versions before quarantine/ hid a corrupt chunk inside runs/


class StoredRow(NamedTuple):
    """The identity of one stored row: what the inventory sets against the spec."""

    run_id: str
    code_version: str | None  # None in a chunk older than the column
    status: str
    file: Path


@dataclass(frozen=True)
class StoredRows:
    """The identity of every readable stored row (plain Python: a run's start needs no pandas),
    and the chunk files that cannot be read."""

    rows: list[StoredRow]
    corrupt: list[tuple[Path, str]]


class Store:
    """The folder of one study's results."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.runs = self.root / "runs"
        self.traces = self.root / "traces"
        self.analysis = self.root / "analysis"
        self.stale = self.root / "stale"
        self.quarantined = self.root / "quarantine"
        self.spec_path = self.root / "study.toml"

    def exists(self) -> bool:
        """True when a study has been frozen here."""
        return self.spec_path.is_file()

    def create(self) -> None:
        """Make the store's folder, or raise StorePathError saying in one line why it cannot be."""
        where = f"--store {self.root}"
        if self.root.exists() and not self.root.is_dir():
            raise StorePathError(f"{where}: is a file, not a store folder")
        if self.root.is_dir() and not self.exists():
            others = [p.name for p in self.root.iterdir() if not p.name.startswith(".")]
            if others:
                raise StorePathError(f"{where}: is a folder of other files ({', '.join(sorted(others)[:3])}"
                                     f"{', ...' if len(others) > 3 else ''}) with no study.toml; give a new "
                                     "or empty folder")
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            probe = self.root / f".probe.{os.getpid()}"
            probe.touch()
            probe.unlink()
        except OSError as err:
            raise StorePathError(f"{where}: cannot be created or written ({err.strerror})") from None

    @contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the store's lock (released by the OS even if the process is killed)."""
        self.create()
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
        """Write study.toml (atomically) with the provenance of this code: the version that makes
        the rows, and the numerical libraries that fly, choose, store or judge them (OpenTURNS picks
        the points of the rare-event designs, SALib those of [sensitivity], scipy those of the
        samplers and searches, pandas and pyarrow write the rows, control the margins)."""
        provenance = {"code_version": CODE_VERSION, **{lib: installed(lib) for lib in PROVENANCE_LIBRARIES}}
        self.root.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(self.spec_path, tomli_w.dumps({**document, "provenance": provenance}).encode())

    def code_version(self) -> str:
        """The code version study.toml records ("unknown" for a store older than provenance)."""
        with open(self.spec_path, "rb") as f:
            return str(tomllib.load(f).get("provenance", {}).get("code_version", "unknown"))

    def part_files(self) -> list[Path]:
        """The visible chunk files of runs/, in name order."""
        if not self.runs.is_dir():
            return []
        return sorted(p for p in self.runs.glob("*.parquet") if not p.name.startswith((".", "_")))

    def scan(self) -> StoredRows:
        """Read every chunk whole; a file that fails to read (truncated, corrupt) is reported."""
        rows: list[StoredRow] = []
        corrupt = []
        for path in self.part_files():
            try:  # pq.read_table would load pyarrow.dataset, and with it pandas
                with pq.ParquetFile(path) as chunk:
                    t = chunk.read()
            except (OSError, pa.ArrowException) as err:
                corrupt.append((path, str(err).splitlines()[0]))
                continue
            n = t.num_rows
            version = t.column("code_version").to_pylist() if "code_version" in t.column_names else [None] * n
            rows += [StoredRow(r, v, s, path) for r, v, s in zip(t.column("run_id").to_pylist(), version,
                                                                t.column("status").to_pylist())]
        return StoredRows(rows, corrupt)

    def quarantine(self, path: Path) -> Path:
        """Set a chunk that fails to read aside whole, in quarantine/ (kept for inspection, out of
        runs/, so that no reader's glob meets it); its new path."""
        self.quarantined.mkdir(parents=True, exist_ok=True)
        target = self.quarantined / path.name
        os.replace(path, target)
        return target

    def hidden_corrupt(self) -> list[Path]:
        """Corrupt chunks an older version hid inside runs/ as ``_corrupt.<name>``, which duckdb and
        polars still read (and fail on)."""
        return sorted(self.runs.glob(f"{LEGACY_CORRUPT}*")) if self.runs.is_dir() else []

    def move_hidden_corrupt(self) -> list[Path]:
        """Move what ``hidden_corrupt`` finds to quarantine/ under its own name; their new paths."""
        moved = []
        for path in self.hidden_corrupt():
            self.quarantined.mkdir(parents=True, exist_ok=True)
            target = self.quarantined / path.name.removeprefix(LEGACY_CORRUPT)
            os.replace(path, target)
            moved.append(target)
        return moved

    def set_aside(self, paths: list[Path]) -> None:
        """Move chunks out of runs/ into stale/ (kept, never deleted; no reader of runs/ sees them)."""
        self.stale.mkdir(parents=True, exist_ok=True)
        for path in paths:
            os.replace(path, self.stale / path.name)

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

    def read_runs(self, columns: list[str] | None = None, files: list[Path] | None = None) -> pd.DataFrame:
        """Every stored row (or those of the chunks ``files``) in this code's schema (a column a
        chunk lacks reads as null)."""
        import pyarrow.dataset as ds  # it loads pandas: a third of a second that a run's start skips

        files = self.part_files() if files is None else files
        table = ds.dataset(files, schema=SCHEMA, format="parquet").to_table(columns=columns) if files \
            else SCHEMA.empty_table().select(columns or SCHEMA.names)
        return table.to_pandas()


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
