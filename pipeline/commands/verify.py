"""`pipeline verify STORE [--strict]`: verification.csv and the verdicts on screen; with --strict,
exit 3 unless every requirement is verified (a CI gate)."""

from __future__ import annotations

from pathlib import Path

from analysis.verification import Verification, verdicts_view, verification
from pipeline.commands import Print, text_table
from pipeline.commands.status import open_store
from pipeline.store.store import atomic_write_bytes


def verify_store(store_dir: str | Path, reliability: float | None = None, confidence: float | None = None,
                 jobs: int = 2, say: Print = print) -> Verification:
    """Judge every requirement of the store's study, write analysis/verification.csv, print the table."""
    store = open_store(store_dir)
    result = verification(store.root, reliability, confidence, jobs=jobs)
    path = write_verification(result, store.analysis)
    say(result.headline())
    say(text_table(verdicts_view(result)))
    for line in result.unjudged + result.gate_notes():
        say(line)
    say(f"wrote {path}")
    return result


def write_verification(result: Verification, folder: Path) -> Path:
    """verification.csv in ``folder``, atomically; its path."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "verification.csv"
    atomic_write_bytes(path, result.table.to_csv(index=False).encode())
    return path
