"""The requirements a spec's runs leave unjudged, said once by `expand` and `run`.

A metric that needs a long enough flight (``osc_tilt_deg``: 40 s, docs/model.md,
"Oscillation") is empty for a shorter run, and a touchdown metric for a run that
is no descent; a requirement on it is not judged for that run: neither a pass nor
a failure, counted apart (``n_not_judged``).
"""

from __future__ import annotations

from pipeline.spec.checks import flight_durations
from pipeline.spec.study import MEASURED_FROM_S, Spec, trajectory_kinds
from pipeline.vocabulary import TOUCHDOWN_METRICS


def unjudged_notes(spec: Spec) -> list[str]:
    """A line per requirement on a metric that some case's runs fly too short to measure, or that
    only a descent measures while some case flies another kind."""
    others = sorted(trajectory_kinds(spec.fixed, spec.sweep) - {"descent"})
    lines = [f"note: requirement {key} = {bound:g} is not judged on the runs of the {' and '.join(others)} cases: "
             f"only a descent touches down, and their {key.rpartition('_')[0]} is empty "
             "(docs/model.md, \"Descent and touchdown\"); they are counted as not judged (n_not_judged)"
             for key, bound in spec.requirements.items() if others and key.rpartition("_")[0] in TOUCHDOWN_METRICS]
    durations = flight_durations(spec)
    drawn = any(d.name == "duration_s" for d in spec.dispersions)
    for key, bound in spec.requirements.items():
        metric = key.rpartition("_")[0]
        needed = MEASURED_FROM_S.get(metric)
        short = sorted({d for d in durations if needed is not None and d < needed})
        if not short:
            continue
        if drawn:
            which = f"duration_s is dispersed down to {short[0]:g} s"
        elif len(short) == len(set(durations)):
            which = f"every case flies {', '.join(f'{d:g}' for d in short)} s"
        else:
            n = sum(d < needed for d in durations)
            which = f"{n} of {len(durations)} cases fly {', '.join(f'{d:g}' for d in short)} s"
        lines.append(f"note: requirement {key} = {bound:g} is not judged on runs that fly less than {needed:g} s "
                     f"({which}): their {metric} is empty (docs/model.md, \"Oscillation\"); they are counted as "
                     "not judged (n_not_judged), neither passes nor failures of it")
    return lines
