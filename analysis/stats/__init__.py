"""Statistics of a result store: per-case summaries, paired comparisons, drivers, verdicts (the intervals they
rest on are pipeline/inference)."""
