"""The figures of a descent study (docs/spec.md, "Landings"): where each case touched down, with its 99%
prediction ellipse and the landing circle (footprint.png), and how hard, against the gear's limits
(touchdown.png)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.patches import Circle, Ellipse, Rectangle

from analysis.figures import save
from analysis.tables import Analysis


def touched(a: Analysis) -> pd.DataFrame:
    """The runs that touched down (ok, with a touchdown point)."""
    r = a.runs
    return r[(r["status"] == "ok") & r["td_x_m"].notna()] if "td_x_m" in r else r.iloc[:0]


def footprint(a: Analysis, folder: Path) -> Path | None:
    """A panel per case: its touchdown points, their mean and 99% prediction ellipse, the landing circle."""
    if a.landing.empty:
        return None
    points = touched(a)
    fig, axes = grid(len(a.landing))
    for ax, (_, case) in zip(axes.flat, a.landing.iterrows()):
        p = a.of_case(points, case)
        ax.scatter(p["td_x_m"], p["td_y_m"], s=4, alpha=0.5, color="tab:blue",
                   label=f"touchdowns ({len(p)} of {int(case['n'])})")
        radius = case["landing_radius_m"]
        ax.add_patch(Circle((0.0, 0.0), radius, fill=False, color="k", lw=1.0, ls="--",
                            label=f"landing circle, {radius:g} m"))
        if not math.isnan(case["ellipse_a_m"]):
            ax.add_patch(Ellipse((case["td_x_mean"], case["td_y_mean"]), 2 * case["ellipse_a_m"],
                                 2 * case["ellipse_b_m"], angle=case["ellipse_angle_deg"], fill=False,
                                 color="tab:red", lw=1.2, label="99% prediction ellipse"))
            ax.plot(case["td_x_mean"], case["td_y_mean"], "+", color="tab:red", ms=10)
        reach = max(radius, case["ellipse_a_m"] if not math.isnan(case["ellipse_a_m"]) else 0.0,
                    float(np.nanmax(np.abs(p[["td_x_m", "td_y_m"]].to_numpy()))) if len(p) else 0.0) * 1.15
        reach += max(abs(case["td_x_mean"]), abs(case["td_y_mean"])) if not math.isnan(case["td_x_mean"]) else 0.0
        ax.set(xlim=(-reach, reach), ylim=(-reach, reach), aspect="equal", xlabel="td_x_m (m from the target)",
               ylabel="td_y_m (m)", title=a.label(case))
        ax.legend(fontsize=7, loc="upper right")
    return save(fig, folder / "footprint.png")


def grid(n: int) -> tuple[plt.Figure, np.ndarray]:
    """A figure of n square-ish panels, up to 3 a row, the spare ones blank."""
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.2 * rows), squeeze=False)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    return fig, axes


def touchdown(a: Analysis, folder: Path) -> Path | None:
    """A panel per case: vertical against horizontal speed at touchdown (log scale, so that a few mm/s
    and several m/s both show) and the gear's requirement box."""
    if a.landing.empty:
        return None
    points = touched(a)
    vh, vz = a.requirements.get("td_vh_m_s_max"), a.requirements.get("td_vz_m_s_max")
    moving = points["td_vh_m_s"][points["td_vh_m_s"] > 0]
    floor = 0.5 * float(moving.min()) if len(moving) else 1e-4  # the log axis' left end; a vertical landing sits on it
    right = max(vh or 0.0, float(points["td_vh_m_s"].max()) if len(points) else 0.0) * 2.0
    top = max(vz or 0.0, float(points["td_vz_m_s"].max()) if len(points) else 0.0) * 1.1
    fig, axes = grid(len(a.landing))
    for ax, (_, case) in zip(axes.flat, a.landing.iterrows()):
        p = a.of_case(points, case)
        outside = int(((p["td_vh_m_s"] > vh) | (p["td_vz_m_s"] > vz)).sum()) if vh is not None and vz is not None else 0
        ax.scatter(p["td_vh_m_s"].clip(lower=floor), p["td_vz_m_s"], s=5, alpha=0.5, color="tab:blue",
                   label=f"touchdowns ({len(p)}; {outside} outside the box)")
        if vh is not None and vz is not None:
            ax.add_patch(Rectangle((floor, 0.0), vh - floor, vz, fill=False, color="k", lw=1.0, ls="--",
                                   label=f"td_vh <= {vh:g}, td_vz <= {vz:g} m/s"))
        ax.set(xscale="log", xlim=(floor, right), ylim=(0.0, top), xlabel="td_vh_m_s (horizontal, m/s)",
               ylabel="td_vz_m_s (vertical, positive down, m/s)", title=a.label(case))
        ax.legend(fontsize=7, loc="lower right")
    return save(fig, folder / "touchdown.png")


def landing_figures(a: Analysis, folder: Path) -> list[Path]:
    """The landing figures that apply to the store (none without a descent case)."""
    folder.mkdir(parents=True, exist_ok=True)
    return [p for p in (footprint(a, folder), touchdown(a, folder)) if p is not None]
