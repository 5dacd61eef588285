"""`pipeline verify STORE [--strict]`: verification.csv and the verdicts on screen; with --strict,
exit 3 unless every requirement is verified (a CI gate)."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from analysis.verification import Verification, verification
from pipeline.commands import Print, text_table
from pipeline.commands.status import open_store
from pipeline.store.store import atomic_write_bytes

def number(v: float) -> str:
    """A bound or confidence as printed: 4 significant digits, empty for none."""
    return "" if math.isnan(v) else f"{v:.4g}"


def verdicts_text(result: Verification) -> str:
    """The screen's table: a row per case and requirement."""
    t = result.table
    cases = [", ".join(f"{c}={v}" for c, v in zip(result.case_cols, row)) or "(single case)"
             for row in t[result.case_cols].itertuples(index=False)]
    shown = pd.DataFrame({"case": cases, "requirement": t["requirement"], "limit": t["limit"].map(number),
                          "verdict": t["verdict"], "bound": t["bound"].map(number),
                          "confidence": t["confidence"].map(number), "n": t["n"], "why": t["note"]})
    return text_table(shown)


def verify_store(store_dir: str | Path, reliability: float | None = None, confidence: float | None = None,
                 jobs: int = 2, say: Print = print) -> Verification:
    """Judge every requirement of the store's study, write analysis/verification.csv, print the table."""
    store = open_store(store_dir)
    result = verification(store.root, reliability, confidence, jobs=jobs)
    store.analysis.mkdir(parents=True, exist_ok=True)
    path = store.analysis / "verification.csv"
    atomic_write_bytes(path, result.table.to_csv(index=False).encode())
    counts = result.table["verdict"].value_counts()
    say(f"{result.name} (code version {result.version}): reliability {result.reliability:g}, confidence "
        f"{result.confidence:g}; " + ", ".join(f"{counts.get(v, 0)} {v}" for v in ("verified", "refuted", "undecided")))
    say(verdicts_text(result))
    for line in result.unjudged:
        say(line)
    say(f"wrote {path}")
    return result
