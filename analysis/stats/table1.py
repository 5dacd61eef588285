"""The paper's Table 1 beside ours: MSE x/y/z per controller with no noise, SNR 90 and 80 dB."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from pipeline.vocabulary import POSITION_AXES

# docs/model.md, "What the paper found" (m^2); one noise realisation per cell in the paper
PAPER = {
    ("linear", math.inf): (0.34, 0.30, 3.40), ("linear", 90.0): (0.40, 0.43, 4.00),
    ("linear", 80.0): (3.30, 1.80, 15.20),
    ("geometric", math.inf): (0.38, 0.29, 0.39), ("geometric", 90.0): (0.84, 0.87, 2.00),
    ("geometric", 80.0): (1.44, 3.86, 66.56),
    ("weighted_geometric", math.inf): (0.39, 0.29, 0.06), ("weighted_geometric", 90.0): (1.00, 0.45, 0.38),
    ("weighted_geometric", 80.0): (2.97, 2.73, 17.77),
}
PAPER_DURATION_S = 100.0  # docs/model.md, "Timing": the paper's flights
FLIGHT = ("noise_model", "duration_s")  # what a cell's runs were flown under, beside the paper's


def flight_values(runs: pd.DataFrame) -> dict[str, object]:
    """The noise model and duration the runs share (``FLIGHT``); a value that varies is left out
    (the summary then carries it as a case column, if it is swept)."""
    return {c: runs[c].iloc[0] for c in FLIGHT if c in runs and len(runs) and runs[c].nunique() == 1}


def table1(summary: pd.DataFrame, flight: dict[str, object] | None = None) -> pd.DataFrame:
    """Rows of the paper's cells found in a summary (needs controller and snr_db columns), per noise
    model when it is swept, with each cell's MSE z over the same controller's noise-free MSE z
    (its interval from the mean's: the noise-free run is one experiment) beside the paper's.
    Every row says its noise model and duration: swept (a summary column) or ``flight``'s."""
    if not {"controller", "snr_db"} <= set(summary.columns):
        return pd.DataFrame()
    summary = summary.assign(**{k: v for k, v in (flight or {}).items() if k not in summary})
    models = list(dict.fromkeys(summary["noise_model"])) if "noise_model" in summary else [None]
    rows = []
    for model in models:
        s_model = summary if model is None else summary[summary["noise_model"] == model]
        for (controller, snr), paper in PAPER.items():
            hit = s_model[(s_model["controller"] == controller) & (s_model["snr_db"] == snr)]
            base = s_model[(s_model["controller"] == controller) & (s_model["snr_db"] == math.inf)]
            if hit.empty:
                continue
            s = hit.iloc[0]
            row = {"controller": controller, "noise": "none" if math.isinf(snr) else f"SNR {snr:g} dB",
                   **({"noise_model": model} if model is not None else {}),
                   **({"duration_s": float(s["duration_s"])} if "duration_s" in s else {}), "n": int(s["n"])}
            for axis, p in zip(POSITION_AXES, paper):
                m = f"mse_{axis}"
                row[f"{m}"] = s[f"{m}_mean"]
                row[f"{m}_lo"], row[f"{m}_hi"] = s[f"{m}_mean_lo"], s[f"{m}_mean_hi"]
                row[f"paper_{m}"] = p
            z0 = float(base["mse_z_mean"].iloc[0]) if not base.empty else math.nan
            row["ratio_z"], row["ratio_z_lo"], row["ratio_z_hi"] = (s["mse_z_mean"] / z0, s["mse_z_mean_lo"] / z0,
                                                                    s["mse_z_mean_hi"] / z0)
            row["paper_ratio_z"] = paper[2] / PAPER[(controller, math.inf)][2]
            rows.append(row)
    return pd.DataFrame(rows)


def cell(t: pd.DataFrame, controller: str, noise: str, metric: str) -> float:
    """One number of the reproduction (of the first noise model in the table)."""
    if "noise_model" in t:
        t = t[t["noise_model"] == t["noise_model"].iloc[0]]
    return float(t[(t["controller"] == controller) & (t["noise"] == noise)][metric].iloc[0])


def reading(t: pd.DataFrame) -> str | None:
    """Which noise model's growth of MSE z matches the paper's, by the mean |log(ratio / paper's)|
    (when the table has more than one)."""
    if "noise_model" not in t or t["noise_model"].nunique() < 2:
        return None
    noisy = t[t["noise"] != "none"].dropna(subset=["ratio_z"])
    if noisy.empty:
        return None
    error = {m: float(np.mean(np.abs(np.log(g["ratio_z"] / g["paper_ratio_z"]))))
             for m, g in noisy.groupby("noise_model")}
    best = min(error, key=error.get)
    detail = "; ".join(f"{m}: a factor {math.exp(e):.2g} off on average" for m, e in error.items())
    at90 = noisy[(noisy["noise_model"] == best) & (noisy["noise"] == "SNR 90 dB")]
    cells = ", ".join(f"{c} {r:.3g} (paper {p:.3g})" for c, r, p in
                      zip(at90["controller"], at90["ratio_z"], at90["paper_ratio_z"]))
    return (f"Which SNR did the paper mean? The growth of MSE z with noise (ratio to the noise-free run) "
            f"supports the {best} model ({detail}); at 90 dB it gives {cells}.")


def notes(t: pd.DataFrame) -> list[str]:
    """Where our numbers agree with the paper's qualitative findings and where they differ."""
    if t.empty or len(t.drop_duplicates(["controller", "noise"])) < 9:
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
    out.append(noise_note(t, z))
    if reading(t):
        out.append(reading(t))
    if duration_note(t):
        out.append(duration_note(t))
    out.append("Absolute values differ: the paper gives neither its vehicle nor its circle, and used one "
               "noise realisation per cell; these numbers are means over seeded replicates of the "
               "documented estimates of docs/model.md, with 95% t intervals.")
    return out


def noise_note(t: pd.DataFrame, z: dict[str, float]) -> str:
    """How much noise degrades each controller's vertical error, under the noise model of the cells
    ``cell`` reads (the table's first), and what that model does with an SNR."""
    worse = [c for c in z if cell(t, c, "SNR 80 dB", "mse_z") > z[c]]
    rel = max(cell(t, c, "SNR 80 dB", "mse_z") / z[c] for c in z)
    model = t["noise_model"].iloc[0] if "noise_model" in t else "measurement"  # the default noise model
    why = ("With the measurement model's sigma = rms(signal) 10^(-SNR/20), 80 dB is 1e-4 of the signal (about "
           "1 mm of position noise): too little to matter; the process model (docs/model.md, \"Process noise\") puts "
           "the noise into the flown state at every step instead." if model == "measurement" else
           "The process model (docs/model.md, \"Process noise\") puts the noise into the flown state after every "
           "dynamics step, where the controllers cannot tell it from the motion.")
    return (f"Noise degrades all three: the direction {'agrees' if len(worse) == 3 else 'differs'} "
            f"({len(worse)} of 3 grow); under the {model} model, at SNR 80 dB the vertical MSE grows by "
            f"at most {(rel - 1) * 100:.3g}% here, against 4x to 300x in the paper. {why}")


def duration_note(t: pd.DataFrame) -> str | None:
    """What a flight of another length than the paper's 100 s does to the comparison, if it differs."""
    if "duration_s" not in t:
        return None
    other = sorted({float(d) for d in t["duration_s"] if float(d) != PAPER_DURATION_S})
    if not other:
        return None
    return (f"These flights last {', '.join(f'{d:g}' for d in other)} s, the paper's {PAPER_DURATION_S:g} s: an "
            "MSE is a mean over the flight, so the start-up transient after the velocity jump at t = 0 weighs "
            "more in a shorter one (and less in a longer one); the cells are not comparable number for number.")
