"""The report's sections when a baseline is named: what changed against it, and each
requirement's verdict (`pipeline report STORE --baseline BASE`)."""

from __future__ import annotations

from analysis.comparison import Comparison, failures_view, means_view, notes
from analysis.cells import md
from analysis.verification import Verification, verdicts_view


def comparison_section(result: Comparison, figure: str) -> list[str]:
    """The changes against the baseline: means, P(fail) and the figure."""
    return [f"## Against the baseline `{result.base.name}`", "",
            "; ".join(notes(result)) + ". Every interval is 95%: paired t (or Welch) for a mean, Newcombe's "
            "score interval for P(fail), McNemar's exact test on the discordant pairs (compare.csv).", "",
            md(means_view(result)), "", md(failures_view(result)), "", f"![changes]({figure})", ""]


def verification_section(result: Verification) -> list[str]:
    """Every requirement's verdict with its bound and confidence (verification.csv)."""
    listed = result.unjudged + result.gate_notes()
    return (["## Verification", "", result.headline() + ". Reliability by exact one-sided Clopper-Pearson bounds "
             "(or the design's own verdict), each metric requirement by the 95%-coverage tolerance bound over "
             "every run, each margin requirement by the worst run's loop. `kind` is what each bound is: exact, "
             "conservative (a union over a sequential design's looks), approximate (a [rare_event] interval: no "
             "confidence, its measured coverage in verification.csv's `coverage`), a fact (one run, a "
             "counterexample) or a search (no probability).", "", md(verdicts_view(result)), ""]
            + [f"- {line}" for line in listed] + ([""] if listed else []))
