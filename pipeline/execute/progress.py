"""How far a study's runs have got, on stderr: tqdm's bar on a terminal, plain lines elsewhere.

Piped to a file, a bar would be one line rewritten with carriage returns (or
nothing at all): there a line is printed whenever another 5% of the runs is
done or 10 s have passed since the last one, and once at the end.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from tqdm import tqdm

LINE_FRACTION = 0.05  # a line per 5% of the runs
LINE_SECONDS = 10.0  # or per 10 s, whichever comes first


class Lines:
    """Progress as plain lines (``update`` as tqdm's): runs done of all, percent, time so far."""

    def __init__(self, total: int, out: TextIO) -> None:
        self.total, self.out = total, out
        self.done = self.shown = 0
        self.start = self.last = time.monotonic()

    def update(self, n: int) -> None:
        """Count ``n`` more runs done; print a line when 5% more are done or 10 s have passed."""
        self.done += n
        now = time.monotonic()
        if self.done - self.shown >= LINE_FRACTION * self.total or now - self.last >= LINE_SECONDS:
            self.line(now)

    def line(self, now: float) -> None:
        """Print where the runs are."""
        self.shown, self.last = self.done, now
        print(f"{self.done} of {self.total} runs ({self.done / max(self.total, 1):.0%}), {now - self.start:.0f} s",
              file=self.out, flush=True)

    def close(self) -> None:
        """The last line, unless the one before said the same."""
        if self.done != self.shown:
            self.line(time.monotonic())

    def __enter__(self) -> Lines:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def progress(total: int, quiet: bool) -> tqdm | Lines:
    """The progress display of ``total`` runs: none when ``quiet``, a bar on a terminal, else lines."""
    if quiet or sys.stderr.isatty():
        return tqdm(total=total, unit="run", disable=quiet, smoothing=0.05)
    return Lines(total, sys.stderr)
