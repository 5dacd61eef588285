"""`pipeline compare BASE CAND [--out DIR]`: compare.csv, compare.png and the changes on screen."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from analysis.comparison import Comparison, compare
from analysis.comparison_figure import comparison_figure
from pipeline.commands import Print, text_table
from pipeline.commands.status import open_store
from pipeline.errors import SpecError
from pipeline.store.store import atomic_write_bytes


def with_interval(est: float, lo: float, hi: float) -> str:
    """'est [lo, hi]', or the value alone where there is no interval."""
    if math.isnan(lo) and math.isnan(hi):
        return "" if math.isnan(est) else f"{est:.4g}"
    return f"{est:.4g} [{lo:.4g}, {hi:.4g}]"


def case_label(row: pd.Series, cols: list[str]) -> str:
    """A case's values, e.g. 'controller=linear, snr_db=40.0'."""
    return ", ".join(f"{c}={row[c]}" for c in cols) or "(single case)"


def means_text(result: Comparison) -> pd.DataFrame:
    """The screen's table of metric changes: a row per case and metric both stores hold."""
    t = result.table[result.table["present"] == "both"]
    return pd.DataFrame({"case": [case_label(r, result.case_cols) for _, r in t.iterrows()], "metric": t["metric"],
                         "base": t["base_mean"].map("{:.4g}".format), "cand": t["cand_mean"].map("{:.4g}".format),
                         "cand - base [95%]": [with_interval(*v) for v in zip(t["diff"], t["diff_lo"], t["diff_hi"])],
                         "pairs": t["n_pairs"].astype(int)})


def failures_text(result: Comparison) -> pd.DataFrame:
    """The screen's table of P(fail): a row per case, both stores or one."""
    t = result.table.drop_duplicates(result.case_cols + ["present"]) if result.case_cols else result.table.head(1)
    return pd.DataFrame({"case": [case_label(r, result.case_cols) for _, r in t.iterrows()], "in": t["present"],
                         "P(fail) base": t["p_fail_base"].map("{:.3g}".format),
                         "P(fail) cand": t["p_fail_cand"].map("{:.3g}".format),
                         "cand - base [95%]": [with_interval(*v) for v in zip(t["p_fail_diff"], t["p_fail_diff_lo"],
                                                                             t["p_fail_diff_hi"])],
                         "McNemar p": t["mcnemar_p"].map(lambda p: "" if math.isnan(p) else f"{p:.3g}")})


def summary_lines(result: Comparison) -> list[str]:
    """What was compared, at which code versions, and how."""
    b, c = result.base, result.cand
    lines = [f"base {b.root} ({b.name}, code version {b.version}); cand {c.root} ({c.name}, code version {c.version})",
             result.why + "; matched on " + (", ".join(result.case_cols) or "the single case"),
             "means are over the runs that ended ok" + (" (over the pairs in which both did)" if result.paired else "")
             + "; P(fail) counts every run, failure as the base's [requirements] define it"]
    if dict(b.spec.requirements) != dict(c.spec.requirements):
        lines.append(f"note: the cand's [requirements] differ ({dict(c.spec.requirements)}); the base's are used")
    only = result.table[result.table["present"] != "both"].drop_duplicates(result.case_cols + ["present"])
    for _, row in only.iterrows():
        lines.append(f"in {row['present'].replace(' only', '')} only: {case_label(row, result.case_cols)}")
    return lines


def out_folder(out: str | Path | None, cand: Path) -> Path:
    """Where the files go (default CAND/analysis/), refused when it is a file."""
    folder = Path(out) if out is not None else cand / "analysis"
    if folder.exists() and not folder.is_dir():
        raise SpecError(folder, None, "is a file; --out must name a folder")
    return folder


def compare_stores(base_dir: str | Path, cand_dir: str | Path, out: str | Path | None = None,
                   say: Print = print) -> Comparison:
    """Compare two stores, write compare.csv and compare.png, print the changes; nothing is
    written when either store or their pairing of cases is at fault."""
    base, cand = open_store(base_dir), open_store(cand_dir)
    folder = out_folder(out, cand.root)
    result = compare(base.root, cand.root)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "compare.csv"
    atomic_write_bytes(path, result.table.to_csv(index=False).encode())
    figure = comparison_figure(result, folder / "compare.png")
    for line in summary_lines(result):
        say(line)
    say(text_table(means_text(result)))
    say(text_table(failures_text(result)))
    say(f"wrote {path}")
    say(f"wrote {figure}")
    return result
