"""Reports say what is so: the noise model and duration the cells were flown under, figures and
quintile tables that keep the compared cases apart and name only what was flown."""

import numpy as np
import pandas as pd
import pytest

import analysis
from analysis import figures
from analysis.stats.table1 import PAPER, notes, table1
from analysis.tables import quintiles_per_case
from pipeline.commands.run import run_study

QUIET = {"quiet": True, "say": lambda s: None}


def paper_summary(growth: float) -> pd.DataFrame:
    """A summary of the paper's nine cells whose MSE z grows by ``growth`` with noise."""
    rows = []
    for (controller, snr), (x, y, z) in PAPER.items():
        mse = {"x": x, "y": y, "z": PAPER[(controller, np.inf)][2] * (1 if np.isinf(snr) else growth)}
        rows.append({"controller": controller, "snr_db": snr, "n": 10,
                     **{f"mse_{k}_{s}": v for k, v in mse.items() for s in ("mean", "mean_lo", "mean_hi")}})
    return pd.DataFrame(rows)


def test_table1_names_the_noise_model_and_the_duration_its_runs_flew():
    # a store of process-noise runs got "under the measurement model, at SNR 80 dB ..."
    process = notes(table1(paper_summary(12.0), {"noise_model": "process", "duration_s": 30.0}))
    noise = next(n for n in process if n.startswith("Noise degrades"))
    assert "under the process model" in noise and "measurement" not in noise and "1.1e+03%" in noise
    assert any("These flights last 30 s, the paper's 100 s" in n for n in process)
    paper_like = notes(table1(paper_summary(1.001), {"noise_model": "measurement", "duration_s": 100.0}))
    assert any("under the measurement model" in n and "1e-4 of the signal" in n for n in paper_like)
    assert not any("flights last" in n for n in paper_like)


def test_a_process_noise_store_gets_the_process_sentence(write_spec, tmp_path):
    spec = write_spec('[study]\nname = "p"\nseed = 3\nreplicates = 2\n[simulation]\nduration_s = 10.0\n'
                      '[noise]\nmodel = "process"\n[sweep]\ncontroller = ["linear", "geometric", '
                      '"weighted_geometric"]\nsnr_db = [inf, 90.0, 80.0]\n')
    run_study(spec, tmp_path / "s", **QUIET)
    a = analysis.analyze(tmp_path / "s", jobs=1)
    assert set(a.table1["noise_model"]) == {"process"} and set(a.table1["duration_s"]) == {10.0}
    assert any("under the process model" in n for n in a.table1_notes)
    assert any("These flights last 10 s" in n for n in a.table1_notes)


def test_the_failure_rate_per_quintile_is_per_case():
    # two controllers pooled in one quintile table hid that only one of them fails at high mass
    rng = np.random.default_rng(1)
    mass = rng.uniform(0.8, 1.2, 400)
    runs = pd.DataFrame({"controller": np.repeat(["linear", "geometric"], 200), "status": "ok",
                         "mass_scale": mass, "mse_z": np.where(np.arange(400) < 200, mass - 0.6, 0.0)})
    req = {"mse_z_max": 0.5}
    fail = pd.DataFrame({"controller": ["linear", "geometric"], "parameter": "mass_scale"})
    q = quintiles_per_case(runs, ["controller"], fail, req)
    assert list(q.columns[:3]) == ["controller", "parameter", "quintile"]
    by_case = q.groupby("controller", sort=False)
    assert by_case["n"].sum().to_dict() == {"linear": 200, "geometric": 200}
    assert (by_case["p_fail"].apply(list)["geometric"] == [0.0] * 5)
    linear = by_case["p_fail"].apply(list)["linear"]
    assert linear[0] == 0.0 and linear[-1] == 1.0  # mass above 1.1 fails, every run of its quintile


@pytest.fixture
def legends(monkeypatch):
    """The legend texts of each figure drawn, by file name."""
    seen: dict[str, list[str]] = {}
    save = figures.save

    def keep(fig, path):
        seen[path.name] = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
        return save(fig, path)

    monkeypatch.setattr(figures, "save", keep)
    return seen


def test_the_figures_keep_the_compared_cases_apart_and_name_only_what_was_flown(write_spec, tmp_path, legends):
    # one box per SNR pooled the estimator's cases, and the legend named geometric, never flown
    spec = write_spec('[study]\nname = "f"\nseed = 2\nreplicates = 3\n[simulation]\nduration_s = 2.0\n'
                      '[sweep]\ncontroller = ["linear", "weighted_geometric"]\nsnr_db = [inf, 40.0]\n'
                      'estimator = ["none", "kalman"]\n'
                      '[dispersions]\nmass_scale = { dist = "uniform", low = 0.9, high = 1.1 }\n')
    run_study(spec, tmp_path / "s", **QUIET)
    a = analysis.analyze(tmp_path / "s", jobs=1)
    figures.mse_by_snr(a, tmp_path)
    assert legends["mse_by_snr.png"] == ["linear, estimator=none", "linear, estimator=kalman",
                                         "weighted_geometric, estimator=none", "weighted_geometric, estimator=kalman"]
    figures.margins_scatter(a, tmp_path)
    assert set(legends["margins_scatter.png"]) <= {"linear", "weighted_geometric", "diverged (at top)"}


def test_a_fuel_burning_store_reports_its_margins_at_the_end_mass_too(write_spec, tmp_path):
    """With fuel_depletion the loops lose margin as the mass falls: the analysis line and the
    report's margins table give them at the end mass beside the start (docs/model.md, "Lag, delay
    and the flown engines"); the roll loop's gain margin falls by -20 log10(m_end / m0) = 1.60 dB over 100 s of
    the circle (the flown end mass: analysis/margins/phases.py)."""
    from analysis.report import margins_section
    from pipeline.commands.analyze import analyze_store, headline

    spec = write_spec('[study]\nname = "burn"\nseed = 3\nreplicates = 2\n[simulation]\nduration_s = 100.0\n'
                      'dynamics_hz = 1000\n[plant]\nfuel_depletion = true\n')
    run_study(spec, tmp_path / "s", **QUIET)
    a = analyze_store(tmp_path / "s", jobs=1, say=lambda s: None)
    line = next(s for s in headline(a) if s.startswith("at the end mass"))
    assert "roll 0%" not in line and "pitch" in line
    table = "\n".join(margins_section(a))
    assert "meets_end" in table and "gm_db_min_end" in table and "the requirement must hold at both" in table
    roll = a.margins[a.margins["loop"] == "roll"].iloc[0]
    assert roll["gm_db"] - roll["gm_db_end"] == pytest.approx(1.601, abs=2e-3)
