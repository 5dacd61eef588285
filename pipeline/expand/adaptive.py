"""Designs whose next runs depend on the last ones' results (pipeline/expand/rare_event.py,
pipeline/expand/worst_case.py), replayed against the store.

Both algorithms are seeded from the study seed and replayed from the start
whenever they are run: an ``Evaluate`` callback answers each batch from the
store and flies only the runs it lacks. The same requests come back in the
same order, so an interrupted study resumes where it stopped and any worker
count gives the same runs and the same estimate.
"""

from __future__ import annotations

from dataclasses import dataclass

from pipeline.expand.points import Evaluate
from pipeline.expand.rare_event import rare_event
from pipeline.expand.run import Run
from pipeline.expand.runs import Case
from pipeline.expand.worst_case import worst
from pipeline.spec.load import Spec


class Incomplete(Exception):
    """A replay reached runs the store does not hold yet."""

    def __init__(self, runs: list[Run]) -> None:
        super().__init__(f"{len(runs)} runs not stored yet")
        self.runs = runs


def replay(spec: Spec, case: Case, evaluate: Evaluate):
    """The case's algorithm (a rare-event estimate or a worst-case search) against ``evaluate``."""
    return rare_event(spec, case, evaluate) if spec.rare_event else worst(spec, case, evaluate)


def lookup(stored: dict[str, dict]) -> Evaluate:
    """An evaluator that answers from stored rows only (raises Incomplete at the first gap)."""
    def evaluate(runs: list[Run]) -> list[dict]:
        missing = [r for r in runs if r.run_id not in stored]
        if missing:
            raise Incomplete(missing)
        return [stored[r.run_id] for r in runs]
    return evaluate


@dataclass
class Progress:
    """A study's adaptive design replayed against its stored rows."""

    asked: dict[str, Run]  # every run the algorithms asked for so far, by id
    next_runs: list[Run]  # the batches they wait for (empty when every case is done)
    results: dict[str, object]  # case id -> RareResult or WorstResult, for the cases done


def progress(spec: Spec, stored: dict[str, dict]) -> Progress:
    """Replay every case against the stored rows (run id -> row), flying nothing."""
    from pipeline.expand.runs import cases

    asked: dict[str, Run] = {}
    base = lookup(stored)

    def evaluate(runs: list[Run]) -> list[dict]:
        asked.update((r.run_id, r) for r in runs)
        return base(runs)

    out = Progress(asked, [], {})
    for case in cases(spec):
        try:
            out.results[case.case_id] = replay(spec, case, evaluate)
        except Incomplete as gap:
            out.next_runs += gap.runs
    return out


def stored_rows(rows) -> dict[str, dict]:
    """Rows of a DataFrame by run id (status and metrics: what an evaluation needs)."""
    return {r["run_id"]: r for r in rows.to_dict("records")}
