"""Statistics of a result store: intervals, per-case summaries, paired comparisons, drivers."""
