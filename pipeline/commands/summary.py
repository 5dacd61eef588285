"""The summary `pipeline run` prints: per case, runs stored, outcome counts, mean MSE, P(fail) and
the runs that broke each requirement."""

from __future__ import annotations

import pandas as pd

from pipeline.inference.requirements import (broken, fails_requirements, not_judged, requirement_label,
                                         run_requirements)
from pipeline.expand.cases import case_label, cases
from pipeline.spec.study import Spec
from pipeline.store.inventory import STATE_COLUMNS, study_rows, version_rows
from pipeline.store.store import Store
from pipeline.version import CODE_VERSION
from pipeline.vocabulary import MSE_METRICS, RUN_STATUSES


def summary_text(spec: Spec, store: Store, expected: set[str]) -> str:
    """The summary table of the study's rows, as printed, and what its last columns count."""
    table = summary_table(spec, study_table(spec, store, expected))
    with pd.option_context("display.width", 200, "display.max_columns", 30,
                           "display.float_format", "{:.4g}".format):
        return table.to_string() + "\n" + legend(spec, "not judged" in table)


def legend(spec: Spec, unjudged: bool) -> str:
    """What the table's P(fail) and requirement columns count."""
    names = ", ".join(requirement_label(k, spec.requirements) for k in run_requirements(spec.requirements))
    text = "P(fail): the runs that did not end ok or broke a requirement"
    text += f"; {names}: the ok runs that broke each" if names else ""
    if unjudged:
        text += ("; not judged: the ok runs with an empty metric (osc_tilt_deg below 40 s of flight, a touchdown "
                 "metric off a descent), whose requirement on it is not judged")
    return text


def summary_table(spec: Spec, rows: pd.DataFrame) -> pd.DataFrame:
    """Per case: runs stored, ok / diverged / (when some descent did not land) no_touchdown / error
    counts, mean MSE x, y, z, P(fail) (runs that did
    not end ok or broke a requirement) and, per requirement, the ok runs that broke it; ``not
    judged`` when some ok run's metric was empty (a requirement on it is then not judged)."""
    labels = {c.case_id: case_label(c.values) for c in cases(spec)}
    req = spec.requirements
    flags = pd.DataFrame({"_fail": fails_requirements(rows, req),
                          **{requirement_label(k, req): v for k, v in broken(rows, req).items()}})
    unjudged = not_judged(rows, req).any(axis=1)
    if unjudged.any():
        flags["not judged"] = unjudged
    g = rows.assign(**flags).groupby("case_id", sort=False)
    out = pd.DataFrame({"n": g.size()})
    for status in (s for s in RUN_STATUSES if s != "no_touchdown" or (rows["status"] == s).any()):
        out[status] = g["status"].apply(lambda s, status=status: int((s == status).sum()))
    for m in MSE_METRICS:
        out[m] = g[m].mean()
    out["P(fail)"] = g["_fail"].mean()
    for column in flags.columns[1:]:
        out[column] = g[column].sum().astype(int)
    out = out.loc[[c for c in labels if c in out.index]]
    out.index = pd.Index([labels[c] for c in out.index], name="case")
    return out


def study_table(spec: Spec, store: Store, expected: set[str]) -> pd.DataFrame:
    """The study's rows of this code version (for [stopping], those its decisions rest on; for an
    adaptive design, those its algorithms asked for)."""
    if spec.adaptive:
        from pipeline.expand.adaptive import progress, stored_rows

        rows = version_rows(store.read_runs(STATE_COLUMNS), CODE_VERSION)
        return rows[rows["run_id"].isin(progress(spec, stored_rows(rows)).asked)]
    rows = study_rows(store.read_runs(STATE_COLUMNS), expected, CODE_VERSION)
    if spec.stopping:
        from pipeline.expand.stopping import case_states, judged, run_ids_within

        rows = rows[rows["run_id"].isin(run_ids_within(spec, judged(case_states(spec, rows))))]
    return rows
