"""`pipeline report STORE`: the figures and STORE/analysis/report.md (analyzing first)."""

from __future__ import annotations

from pathlib import Path

from analysis.figures import all_figures
from analysis.report import write_report
from pipeline.commands.analyze import analyze_store
from pipeline.commands import Print


def report_store(store_dir: str | Path, jobs: int = 2, say: Print = print) -> Path:
    """Analyze the store, draw its figures and write its report; return the report's path."""
    result = analyze_store(store_dir, jobs, say)
    folder = Path(store_dir) / "analysis"
    figures = all_figures(result, Path(store_dir), folder)
    for f in figures:
        say(f"wrote {f}")
    path = write_report(result, folder, figures)
    say(f"wrote {path}")
    return path
