"""`pipeline report STORE [--baseline BASE]`: the figures and STORE/analysis/report.md (analyzing
first); with a baseline, the comparison against it and the verification too."""

from __future__ import annotations

from pathlib import Path

from analysis.comparison import compare
from analysis.figures import all_figures
from analysis.gate_report import comparison_section, verification_section
from analysis.landing_figures import landing_figures
from analysis.report import write_report
from analysis.verification import verification
from pipeline.commands import Print
from pipeline.commands.analyze import analyze_store
from pipeline.commands.compare import COMPARE_FIGURE, write_comparison
from pipeline.commands.status import open_store
from pipeline.commands.verify import write_verification
from pipeline.store.store import atomic_write_bytes


def report_store(store_dir: str | Path, jobs: int = 2, say: Print = print, baseline: str | Path | None = None) -> Path:
    """Analyze the store, draw its figures and write its report; return the report's path. A
    baseline is compared before anything is written, so that a bad one writes nothing."""
    comparison = compare(open_store(baseline).root, open_store(store_dir).root) if baseline is not None else None
    result = analyze_store(store_dir, jobs, say)
    folder = Path(store_dir) / "analysis"
    figures = all_figures(result, Path(store_dir), folder) + landing_figures(result, folder)
    for f in figures:
        say(f"wrote {f}")
    extra: list[str] = []
    if comparison is not None:  # written before report.md, which lists the folder's tables
        verdicts = verification(store_dir, runs=result.runs, margins=result.margins)
        for f in [*write_comparison(comparison, folder), write_verification(verdicts, folder)]:
            say(f"wrote {f}")
        extra = comparison_section(comparison, COMPARE_FIGURE) + verification_section(verdicts)
    path = write_report(result, folder, figures)
    if extra:
        atomic_write_bytes(path, (path.read_text() + "\n" + "\n".join(extra)).encode())
    say(f"wrote {path}")
    return path
