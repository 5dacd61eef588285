"""Stage 2: expand a spec into seeded runs."""

from pipeline.expand.runs import Run, case_label, estimated_seconds, expand

__all__ = ["Run", "case_label", "estimated_seconds", "expand"]
