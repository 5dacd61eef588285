"""compare.png: the change of every metric's mean and of P(fail), per case, with its 95% interval."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the backend)
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from analysis.comparison import Comparison  # noqa: E402

BETTER, WORSE, NEITHER = "tab:green", "tab:red", "0.4"  # every metric and P(fail): lower is better


def case_labels(table: pd.DataFrame, cols: list[str]) -> list[str]:
    """One short label per row: its case values."""
    rows = table[cols].astype(object).to_numpy().tolist()  # ints stay ints; rows even with no column
    return [", ".join(f"{v}" for v in row) or "(single case)" for row in rows]


def colour(lo: float, hi: float) -> str:
    """Green when the interval lies below 0 (an improvement), red above, grey otherwise."""
    if hi < 0:
        return BETTER
    if lo > 0:
        return WORSE
    return NEITHER


def panel(ax: plt.Axes, labels: list[str], est: np.ndarray, lo: np.ndarray, hi: np.ndarray, title: str) -> None:
    """One metric: a point per case with its interval, and the line of no change."""
    y = np.arange(len(labels))[::-1]
    for yi, e, a, b in zip(y, est, lo, hi):
        have = math.isfinite(a) and math.isfinite(b)
        c = colour(a, b) if have else NEITHER
        if have:
            ax.plot([a, b], [yi, yi], color=c, lw=2)
        ax.plot([e], [yi], "o", color=c, ms=4)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(y, labels, fontsize=7)
    ax.set_title(title, fontsize=9)
    ax.tick_params(axis="x", labelsize=7)


def comparison_figure(result: Comparison, path: Path) -> Path:
    """Draw the changes (cand - base) of the cases both stores hold into ``path``."""
    both = result.table[result.table["present"] == "both"]
    metrics = list(dict.fromkeys(both["metric"]))
    first = both[both["metric"] == metrics[0]]
    labels = case_labels(first, result.case_cols)
    panels = [(m, both[both["metric"] == m]) for m in metrics]
    ncols = 4
    nrows = math.ceil((len(panels) + 1) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4 * ncols, 0.35 * len(labels) * nrows + 1.6 * nrows),
                             squeeze=False, sharey=True)
    flat = axes.ravel()
    for ax, (m, rows) in zip(flat, panels):
        panel(ax, labels, rows["diff"].to_numpy(float), rows["diff_lo"].to_numpy(float),
              rows["diff_hi"].to_numpy(float), f"{m} mean")
    panel(flat[len(panels)], labels, first["p_fail_diff"].to_numpy(float), first["p_fail_diff_lo"].to_numpy(float),
          first["p_fail_diff_hi"].to_numpy(float), "P(fail)")
    for ax in flat[len(panels) + 1:]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel(", ".join(result.case_cols), fontsize=8)
    fig.suptitle(f"{result.cand.name} ({result.cand.version}) - {result.base.name} ({result.base.version}), "
                 f"95% intervals; {result.why}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
