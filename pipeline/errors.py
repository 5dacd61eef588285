"""The errors the command line reports in one line: exit 2 for a bad spec or usage, 1 for the rest.

Kept apart and light, so that `pipeline` can handle them without importing the
stages that raise them.
"""

from __future__ import annotations

from pathlib import Path


class SpecError(ValueError):
    """A spec no run can be made from: the file, the key at fault and what is allowed."""

    def __init__(self, path: Path | str, key: str | None, message: str) -> None:
        where = f"{path}: {key}" if key else f"{path}"
        super().__init__(f"{where}: {message}")


class StorePathError(ValueError):
    """The store's folder cannot be one: a file, a folder of other things, or not creatable."""


class StoreBusy(RuntimeError):
    """Another process holds the store's lock."""


class VersionMismatch(RuntimeError):
    """Rows came back from a worker whose sources differ from this pipeline's (another version)."""


class ReplayError(RuntimeError):
    """An adaptive design's replay against the stored runs did not give every case's result."""


USAGE_ERRORS = (SpecError, StorePathError)  # exit 2
RUN_ERRORS = (StoreBusy, VersionMismatch, ReplayError)  # exit 1
