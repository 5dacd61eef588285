"""Designs whose next runs depend on the last ones' results (pipeline/expand/subset.py,
pipeline/expand/importance.py, pipeline/expand/worst_case.py), replayed against the store.

Both algorithms are seeded from the study seed and replayed from the start
whenever they are run: an ``Evaluate`` callback answers each batch from the
store and flies only the runs it lacks. The same requests come back in the
same order, so an interrupted study resumes where it stopped and any worker
count gives the same runs and the same estimate.
"""

from __future__ import annotations

from dataclasses import dataclass

from pipeline.errors import ReplayError
from pipeline.expand.importance import importance
from pipeline.expand.points import Evaluate
from pipeline.expand.run import Run
from pipeline.expand.cases import Case, case_label
from pipeline.expand.subset import subset
from pipeline.expand.worst_case import worst
from pipeline.spec.study import Spec


class Incomplete(Exception):
    """A replay reached runs the store does not hold yet."""

    def __init__(self, runs: list[Run]) -> None:
        super().__init__(f"{len(runs)} runs not stored yet")
        self.runs = runs


def replay(spec: Spec, case: Case, evaluate: Evaluate):
    """The case's algorithm (a rare-event estimate or a worst-case search) against ``evaluate``."""
    if spec.rare_event:
        return (importance if spec.rare_event.method == "importance" else subset)(spec, case, evaluate)
    return worst(spec, case, evaluate)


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
    waiting: dict[str, int]  # case id -> runs its next batch lacks, for the cases not done

    def finished(self, labels: dict[str, dict]) -> dict[str, object]:
        """The results of every case (labels: case id -> its swept values); raises ReplayError
        naming the cases whose design is not finished, rather than leave them out."""
        if self.waiting:
            cases = "; ".join(f"{case_label(labels[c])} waits for {n} runs" for c, n in self.waiting.items())
            raise ReplayError(f"the design is not finished: {cases} the store does not hold (an interrupted "
                              "study: pipeline run resumes it)")
        return self.results


def progress(spec: Spec, stored: dict[str, dict]) -> Progress:
    """Replay every case against the stored rows (run id -> row), flying nothing."""
    from pipeline.expand.cases import cases

    asked: dict[str, Run] = {}
    base = lookup(stored)

    def evaluate(runs: list[Run]) -> list[dict]:
        asked.update((r.run_id, r) for r in runs)
        return base(runs)

    out = Progress(asked, [], {}, {})
    for case in cases(spec):
        try:
            out.results[case.case_id] = replay(spec, case, evaluate)
        except Incomplete as gap:
            out.next_runs += gap.runs
            out.waiting[case.case_id] = len(gap.runs)
        except Exception as err:
            raise ReplayError(f"{case_label(case.values)}: the design's replay against the stored runs failed: "
                              f"{err}") from err
    return out


def stored_rows(rows) -> dict[str, dict]:
    """Rows of a DataFrame by run id (status and metrics: what an evaluation needs)."""
    return {r["run_id"]: r for r in rows.to_dict("records")}
