"""Stage 5, above the analysis: one module per CLI command, and ``repeated.py``, the repeated
studies (run, then analysed) that the coverage checks of an interval fly."""

from typing import Callable

Print = Callable[[str], None]  # where a command writes its lines (print, or a test's collector)


def text_table(df) -> str:
    """A table of strings as printed: every column left-aligned under its name, no index."""
    widths = {c: max([len(str(c))] + [len(str(v)) for v in df[c]]) for c in df}
    lines = ["  ".join(str(c).ljust(widths[c]) for c in df)]
    lines += ["  ".join(str(v).ljust(widths[c]) for c, v in zip(df, row)) for row in df.itertuples(index=False)]
    return "\n".join(line.rstrip() for line in lines)
