"""The paper's Table 1 beside ours: MSE x/y/z per controller with no noise, SNR 90 and 80 dB."""

from __future__ import annotations

import math

import pandas as pd

# MODEL.md, "What the paper found" (m^2); one noise realisation per cell in the paper
PAPER = {
    ("linear", math.inf): (0.34, 0.30, 3.40), ("linear", 90.0): (0.40, 0.43, 4.00),
    ("linear", 80.0): (3.30, 1.80, 15.20),
    ("geometric", math.inf): (0.38, 0.29, 0.39), ("geometric", 90.0): (0.84, 0.87, 2.00),
    ("geometric", 80.0): (1.44, 3.86, 66.56),
    ("weighted_geometric", math.inf): (0.39, 0.29, 0.06), ("weighted_geometric", 90.0): (1.00, 0.45, 0.38),
    ("weighted_geometric", 80.0): (2.97, 2.73, 17.77),
}
AXES = ("x", "y", "z")


def table1(summary: pd.DataFrame) -> pd.DataFrame:
    """Rows of the paper's cells found in a summary (needs controller and snr_db columns)."""
    if not {"controller", "snr_db"} <= set(summary.columns):
        return pd.DataFrame()
    rows = []
    for (controller, snr), paper in PAPER.items():
        hit = summary[(summary["controller"] == controller) & (summary["snr_db"] == snr)]
        if hit.empty:
            continue
        s = hit.iloc[0]
        row = {"controller": controller, "noise": "none" if math.isinf(snr) else f"SNR {snr:g} dB",
               "n": int(s["n"])}
        for axis, p in zip(AXES, paper):
            m = f"mse_{axis}"
            row[f"{m}"] = s[f"{m}_mean"]
            row[f"{m}_lo"], row[f"{m}_hi"] = s[f"{m}_mean_lo"], s[f"{m}_mean_hi"]
            row[f"paper_{m}"] = p
        rows.append(row)
    return pd.DataFrame(rows)


def cell(t: pd.DataFrame, controller: str, noise: str, metric: str) -> float:
    """One number of the reproduction."""
    return float(t[(t["controller"] == controller) & (t["noise"] == noise)][metric].iloc[0])


def notes(t: pd.DataFrame) -> list[str]:
    """Where our numbers agree with the paper's qualitative findings and where they differ."""
    if t.empty or len(t) < 9:
        return ["Table 1 needs the three controllers at no noise, SNR 90 and 80 dB."]
    out = []
    lat = [cell(t, c, "none", "mse_x") for c in ("linear", "geometric", "weighted_geometric")]
    verdict = "agrees" if max(lat) / min(lat) < 2 else "differs"
    out.append(f"Lateral errors similar across controllers ({verdict}): noise-free MSE x spans "
               f"{min(lat):.3g} to {max(lat):.3g} m^2 (paper 0.34 to 0.39).")
    z = {c: cell(t, c, "none", "mse_z") for c in ("linear", "geometric", "weighted_geometric")}
    order = z["linear"] > z["geometric"] > z["weighted_geometric"]
    out.append(f"Vertical error orders linear > geometric > weighted ({'agrees' if order else 'differs'}): "
               f"{z['linear']:.3g} > {z['geometric']:.3g} > {z['weighted_geometric']:.3g} m^2 "
               f"(paper 3.40 > 0.39 > 0.06). The linear law ignores the tilt, so its vertical force "
               f"falls short by (1 - cos tilt); ours is {z['linear'] / z['weighted_geometric']:.1f}x the "
               f"weighted controller's (paper 57x).")
    worse = [c for c in z if cell(t, c, "SNR 80 dB", "mse_z") > z[c]]
    rel = max(cell(t, c, "SNR 80 dB", "mse_z") / z[c] for c in z)
    out.append(f"Noise degrades all three: the direction {'agrees' if len(worse) == 3 else 'differs'} "
               f"({len(worse)} of 3 grow), the size differs: at SNR 80 dB the vertical MSE grows by at most "
               f"{(rel - 1) * 100:.2g}% here, against 4x to 300x in the "
               "paper. With sigma = rms(signal) 10^(-SNR/20), 80 dB is 1e-4 of the signal (about 1 mm of "
               "position noise, 0.1 N of thrust noise): too little to matter. The paper's growth implies a "
               "far larger noise, so its SNR must be defined otherwise (it gives no definition); see the "
               "SNR sweep down to 20 dB for where noise starts to bite.")
    out.append("Absolute values differ: the paper gives neither its vehicle nor its circle, and used one "
               "noise realisation per cell; these numbers are means over seeded replicates of MODEL.md's "
               "documented estimates, with 95% t intervals.")
    return out
