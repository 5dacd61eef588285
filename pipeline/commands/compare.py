"""`pipeline compare BASE CAND [--out DIR]`: compare.csv, compare.png and the changes on screen."""

from __future__ import annotations

from pathlib import Path

from analysis.comparison import Comparison, compare, failures_view, means_view, notes
from analysis.comparison_figure import comparison_figure
from pipeline.commands import Print, text_table
from pipeline.commands.status import open_store
from pipeline.errors import SpecError
from pipeline.store.store import atomic_write_bytes

COMPARE_FIGURE = "compare.png"


def out_folder(out: str | Path | None, cand: Path) -> Path:
    """Where the files go (default CAND/analysis/), refused when it is a file."""
    folder = Path(out) if out is not None else cand / "analysis"
    if folder.exists() and not folder.is_dir():
        raise SpecError(folder, None, "is a file; --out must name a folder")
    return folder


def compare_stores(base_dir: str | Path, cand_dir: str | Path, out: str | Path | None = None,
                   say: Print = print) -> Comparison:
    """Compare two stores, write compare.csv and compare.png, print the changes; nothing is
    written when either store or their pairing of cases is at fault."""
    base, cand = open_store(base_dir), open_store(cand_dir)
    folder = out_folder(out, cand.root)
    result = compare(base.root, cand.root)
    written = write_comparison(result, folder)
    for line in notes(result):
        say(line)
    say(text_table(means_view(result)))
    say(text_table(failures_view(result)))
    for path in written:
        say(f"wrote {path}")
    return result


def write_comparison(result: Comparison, folder: Path) -> list[Path]:
    """compare.csv (atomically) and compare.png in ``folder``; their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "compare.csv"
    atomic_write_bytes(path, result.table.to_csv(index=False).encode())
    return [path, comparison_figure(result, folder / COMPARE_FIGURE)]
