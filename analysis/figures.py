"""Figures of a store's analysis (matplotlib, Agg, PNG): analogues of the paper's Figs. 3-5 and more.

Each function draws one figure into ``folder`` and returns its path, or None
when the store lacks what the figure needs. A figure never pools the cases a
study compares: what its axes do not show is a series of its own (a box, a
line) or a panel per controller, and its legend names only what was flown.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the backend)
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from analysis.stored import traces  # noqa: E402
from analysis.tables import Analysis  # noqa: E402
from pipeline.vocabulary import MSE_METRICS  # noqa: E402

CONTROLLERS = ("linear", "geometric", "weighted_geometric")
COLORS = {"linear": "tab:blue", "geometric": "tab:orange", "weighted_geometric": "tab:green"}


def save(fig: plt.Figure, path: Path) -> Path:
    """Write and close a figure."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def flown_controllers(a: Analysis) -> list[str]:
    """The controllers the study flew, in the paper's order."""
    have = set(a.runs["controller"])
    return [c for c in CONTROLLERS if c in have]


def case_text(values: dict[str, object]) -> str:
    """A legend's name of a case: its controller bare, then the other swept values."""
    return ", ".join(str(v) if k == "controller" else f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                     for k, v in values.items())


def series(table: pd.DataFrame, a: Analysis, shown: tuple[str, ...]) -> list[tuple[str, str, pd.DataFrame]]:
    """(label, colour, rows) of each combination of the case columns a figure does not put on its
    axes (``shown``), in the sweep's order (the summary's); the controller alone keeps its colour."""
    keys = [c for c in a.case_cols if c not in shown and c in table]
    if not keys:
        return [("all runs", "tab:gray", table)]
    out = []
    for values in a.summary[keys].drop_duplicates().to_dict("records"):
        rows = table[np.logical_and.reduce([(table[k] == v) | (table[k].isna() & pd.isna(v))
                                            for k, v in values.items()])]
        if not rows.empty:
            colour = COLORS.get(str(values.get("controller"))) if keys == ["controller"] else None
            out.append((case_text(values), colour or f"C{len(out) % 10}", rows))
    return out


def nearest(values: pd.Series, target: float) -> float:
    """The value of a swept column closest to ``target``."""
    u = np.unique(values.to_numpy(float))
    return float(u[np.argmin(np.abs(u - target))])


def gains_mse(a: Analysis, folder: Path) -> Path | None:
    """Fig. 3: MSE x against Kp_xy (at Kd_xy ~ 0.72) and Kd_xy (at Kp_xy ~ 0.16), 95% bands."""
    s = a.summary
    if not {"kp_xy", "kd_xy", "controller"} <= set(s.columns):
        return None
    fig, axes = plt.subplots(2, 1, figsize=(7, 7))
    for ax, (sweep, fixed, target) in zip(axes, (("kp_xy", "kd_xy", 0.72), ("kd_xy", "kp_xy", 0.16))):
        at = nearest(s[fixed], target)
        for label, colour, d in series(s[s[fixed] == at], a, ("kp_xy", "kd_xy")):
            d = d.sort_values(sweep)
            ax.plot(d[sweep], d["mse_x_mean"], "o-", color=colour, label=label)
            ax.fill_between(d[sweep], d["mse_x_mean_lo"], d["mse_x_mean_hi"], color=colour, alpha=0.25)
        ax.set(xscale="log", yscale="log", xlabel=sweep, ylabel="MSE x (m^2), runs that ended ok",
               title=f"{sweep} swept at {fixed} = {at:g}")
        ax.legend(fontsize=8)
    return save(fig, folder / "fig3_gains_mse.png")


def stability_map(a: Analysis, folder: Path) -> Path | None:
    """Divergence over the Kp_xy x Kd_xy grid per controller, with the margins' predicted boundary."""
    b = a.boundary
    if b.empty:
        return None
    flown = flown_controllers(a)
    fig, axes = plt.subplots(1, len(flown), figsize=(1 + 4 * len(flown), 4.2), sharey=True, squeeze=False)
    axes = axes[0]
    for ax, c in zip(axes, flown):
        d = b[b["controller"] == c]
        grid = d.pivot(index="kd_xy", columns="kp_xy", values="diverged")
        pred = d.pivot(index="kd_xy", columns="kp_xy", values="predicted_stable")
        im = ax.imshow(grid.to_numpy(), origin="lower", cmap="Reds", vmin=0, vmax=1, aspect="auto")
        for (i, j), ok in np.ndenumerate(pred.to_numpy()):
            ax.text(j, i, "" if ok else "x", ha="center", va="center", fontsize=9)
        ax.set_xticks(range(len(grid.columns)), [f"{v:g}" for v in grid.columns], rotation=45)
        ax.set_yticks(range(len(grid.index)), [f"{v:g}" for v in grid.index])
        ax.set(title=c, xlabel="kp_xy")
    axes[0].set_ylabel("kd_xy")
    fig.colorbar(im, ax=axes, label="fraction diverged; x = margins predict unstable", shrink=0.8)
    fig.savefig(folder / "stability_map.png", dpi=110)
    plt.close(fig)
    return folder / "stability_map.png"


def kept_trace(a: Analysis, store: Path, controller: str, noisiest: bool) -> pd.DataFrame:
    """The trace of replicate 0 of a controller at no noise (or at the lowest SNR with a trace),
    with its SNR and its case's label (``case``: the swept values it was flown with)."""
    runs = a.runs[(a.runs["controller"] == controller) & (a.runs["replicate"] == 0)]
    if "snr_db" in runs and runs["snr_db"].notna().any():
        runs = runs.sort_values("snr_db", ascending=noisiest, kind="stable")
    for _, run in runs.iterrows():
        t = traces(store, [run["run_id"]])
        if len(t) > 1:
            values = {"controller": controller, **{c: run[c] for c in a.case_cols if c != "controller"}}
            return t.assign(snr_db=float(run["snr_db"]), case=case_text(values))
    return pd.DataFrame()


def altitude_traces(a: Analysis, store: Path, folder: Path) -> Path | None:
    """Fig. 4: z(t) of each controller on the noise-free circle."""
    kept = {c: kept_trace(a, store, c, noisiest=False) for c in CONTROLLERS}
    kept = {c: t for c, t in kept.items() if not t.empty}
    if not kept:
        return None
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for c, t in kept.items():
        ax.plot(t["t"], t["z"], color=COLORS[c], label=f"{t['case'].iloc[0]} (SNR {t['snr_db'].iloc[0]:g} dB)")
    ax.plot(t["t"], t["z_d"], "k--", lw=1, label="desired")
    ax.set(xlabel="t (s)", ylabel="z (m)", title="Altitude on the circle (velocity jump at t = 0)")
    ax.legend(fontsize=8)
    return save(fig, folder / "fig4_altitude.png")


def noisy_trajectory(a: Analysis, store: Path, folder: Path) -> Path | None:
    """Fig. 5: the weighted geometric controller's path at the lowest SNR kept, against the circle."""
    t = kept_trace(a, store, "weighted_geometric", noisiest=True)
    if t.empty:
        return None
    fig, ax = plt.subplots(figsize=(5, 5))
    ax.plot(t["x_d"], t["y_d"], "k--", lw=1, label="desired")
    ax.plot(t["x"], t["y"], color=COLORS["weighted_geometric"], lw=1, label="flown")
    ax.set(xlabel="x (m)", ylabel="y (m)", aspect="equal", title=f"{t['case'].iloc[0]}, SNR {t['snr_db'].iloc[0]:g} dB")
    ax.legend(fontsize=8)
    return save(fig, folder / "fig5_trajectory.png")


def mse_by_snr(a: Analysis, folder: Path) -> Path | None:
    """Distributions of MSE z per SNR and controller (box plots, log scale)."""
    r = a.runs[a.runs["status"] == "ok"]
    if "snr_db" not in a.case_cols:
        return None
    levels = sorted(r["snr_db"].unique(), key=lambda v: -v)
    groups = series(r, a, ("snr_db",))
    fig, ax = plt.subplots(figsize=(max(9, 0.5 * len(levels) * len(groups)), 4))
    width = 0.8 / len(groups)
    for k, (label, colour, g) in enumerate(groups):
        data = [g[g["snr_db"] == s]["mse_z"].to_numpy() for s in levels]
        pos = np.arange(len(levels)) + (k - (len(groups) - 1) / 2) * width
        bp = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True, showfliers=False)
        for box in bp["boxes"]:
            box.set_facecolor(colour)
        ax.plot([], [], color=colour, lw=6, label=label)
    ax.set_xticks(range(len(levels)), ["none" if math.isinf(s) else f"{s:g}" for s in levels])
    ax.set(yscale="log", xlabel="SNR (dB)", ylabel="MSE z (m^2)", title="Vertical error against noise")
    ax.legend(fontsize=8)
    return save(fig, folder / "mse_by_snr.png")


def margins_scatter(a: Analysis, folder: Path) -> Path | None:
    """Each run's lateral and vertical phase margin against its MSE, diverged runs marked."""
    m = a.margins
    if m.empty:
        return None
    joined = m.merge(a.runs[["run_id", "status", "mse_x", "mse_z", "controller"]], on="run_id")
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, (loop, metric) in zip(axes, (("x", "mse_x"), ("z", "mse_z"))):
        d = joined[joined["loop"] == loop]
        for c in flown_controllers(a):
            e = d[(d["controller"] == c) & (d["status"] == "ok")]
            ax.scatter(e["pm_deg"], e[metric], s=6, alpha=0.5, color=COLORS[c], label=c)
        div = d[d["status"] == "diverged"]
        ax.scatter(div["pm_deg"], np.full(len(div), np.nanmax(d[metric]) if len(d) else 1), marker="x",
                   color="red", s=12, label="diverged (at top)")
        if "pm_deg_min" in a.requirements:
            ax.axvline(a.requirements["pm_deg_min"], color="k", lw=0.8, ls=":")
        ax.set(xlabel=f"{loop} loop phase margin (deg)", ylabel=metric, yscale="log")
        ax.legend(fontsize=7)
    return save(fig, folder / "margins_scatter.png")


def sensitivity_bars(a: Analysis, folder: Path) -> Path | None:
    """S1 and ST of each parameter for the MSEs (first case), with SALib's 95% intervals."""
    t = a.sensitivity
    if t.empty:
        return None
    metrics = [m for m in MSE_METRICS + ("max_tilt_deg",) if m in set(t["metric"])]  # a chosen subset
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.6 * len(metrics), 3.8), sharey=True, squeeze=False)
    first = t.drop_duplicates(a.case_cols).iloc[0] if a.case_cols else None
    for ax, m in zip(axes[0], metrics):
        d = t[t["metric"] == m]
        if first is not None:
            d = d[(d[a.case_cols] == first[a.case_cols]).all(axis=1)]
        x = np.arange(len(d))
        ax.bar(x - 0.2, d["S1"], 0.4, yerr=d["S1_conf"], label="S1", color="tab:blue")
        ax.bar(x + 0.2, d["ST"], 0.4, yerr=d["ST_conf"], label="ST", color="tab:orange")
        ax.set_xticks(x, d["parameter"], rotation=45, ha="right")
        ax.set(title=m, ylim=(-0.1, 1.1))
    axes[0][0].set_ylabel("Sobol' index")
    axes[0][0].legend(fontsize=8)
    return save(fig, folder / "sensitivity.png")


def rare_event_levels(a: Analysis, folder: Path) -> Path | None:
    """The runs of a subset simulation over the first one or two dispersed parameters, by level,
    with the failed runs ringed."""
    if a.rare_event.empty or "in_failure_set" not in a.runs:
        return None
    params = [c for c in a.dispersed if c in a.runs and a.runs[c].nunique() > 1][:2]
    if not params:
        return None
    fig, ax = plt.subplots(figsize=(6, 4.5))
    r = a.runs
    x = r[params[0]]
    y = r[params[1]] if len(params) > 1 else r[a.rare_metric]
    sc = ax.scatter(x, y, c=r["level"], s=5, cmap="viridis")
    failed = r["in_failure_set"]
    ax.scatter(x[failed], y[failed], s=20, facecolors="none", edgecolors="red", lw=0.8, label="failed")
    ax.set(xlabel=params[0], ylabel=params[1] if len(params) > 1 else a.rare_metric,
           title="Importance sampling: the search (0) and the samples (1)"
           if a.rare_event["method"].iloc[0] == "importance" else "Subset simulation: runs by level (all replications)")
    fig.colorbar(sc, ax=ax, label="level")
    ax.legend(fontsize=8)
    return save(fig, folder / "rare_event_levels.png")


def all_figures(a: Analysis, store: Path, folder: Path) -> list[Path]:
    """Every figure that applies to the store."""
    folder.mkdir(parents=True, exist_ok=True)
    made = [gains_mse(a, folder), stability_map(a, folder), altitude_traces(a, store, folder),
            noisy_trajectory(a, store, folder), mse_by_snr(a, folder), margins_scatter(a, folder),
            sensitivity_bars(a, folder), rare_event_levels(a, folder)]
    return [p for p in made if p is not None]
