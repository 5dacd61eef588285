"""`pipeline analyze` and `pipeline report` on a real (tiny) store: the files other tools read."""

import pandas as pd

import analysis
from analysis.stored import load
from pipeline.cli import main
from pipeline.commands.run import run_study


def test_analyze_and_report_write_the_contracted_outputs(tiny_spec, tmp_path, capsys):
    store = tmp_path / "s"
    run_study(tiny_spec(replicates=4), store, quiet=True, say=lambda s: None)
    assert main(["analyze", str(store), "--jobs", "1"]) == 0
    summary = pd.read_csv(store / "analysis" / "summary.csv")
    assert len(summary) == 4 and {"controller", "snr_db", "n", "mse_z_mean", "mse_z_mean_lo",
                                  "mse_z_mean_hi", "mse_z_p95", "mse_z_p99", "p_fail", "p_fail_lo",
                                  "p_fail_hi"} <= set(summary.columns)
    assert list(summary["controller"]) == ["linear", "linear", "weighted_geometric", "weighted_geometric"]
    margins = pd.read_parquet(store / "analysis" / "margins.parquet")
    assert {"run_id", "loop", "gm_db", "gm_low_db", "pm_deg", "wgc_rad_s", "wpc_rad_s", "delay_margin_s",
            "disk_margin", "stable", "meets_requirement"} <= set(margins.columns)
    assert len(margins) == 16 * 6 and set(margins["run_id"]) == set(load(store)["run_id"])
    assert "loops meeting GM/PM requirements" in capsys.readouterr().out

    assert main(["report", str(store), "--jobs", "1"]) == 0
    report = (store / "analysis" / "report.md").read_text()
    listed = report.split("Tables are also in this folder: ")[1].split(" and margins.parquet")[0].split(", ")
    assert listed == sorted(f.name for f in (store / "analysis").glob("*.csv")) and "summary.csv" in listed
    assert "sensitivity.csv" not in listed  # no [sensitivity] design: not written, not named
    for heading in ("## Outcomes per case", "## Paired comparisons", "## Linearised stability margins",
                    "### Margins against outcomes"):
        assert heading in report
    for png in ("mse_by_snr.png", "margins_scatter.png"):
        assert (store / "analysis" / png).stat().st_size > 10_000
        assert f"]({png})" in report


def test_analyze_refuses_a_folder_that_is_no_store(tmp_path, capsys):
    assert main(["analyze", str(tmp_path)]) == 2
    assert "not a result store" in capsys.readouterr().err


def test_the_notebook_api_gives_the_store_and_its_tables(tiny_spec, tmp_path):
    store = tmp_path / "s"
    run_study(tiny_spec(replicates=2), store, quiet=True, say=lambda s: None)
    runs = analysis.load(store)
    raw = pd.read_parquet(store / "runs").sort_values("run_id").reset_index(drop=True)
    pd.testing.assert_frame_equal(runs, raw)  # a clean store: every row is the study's, in id order
    table = analysis.summary(runs, ["controller", "snr_db"], {"mse_z_max": 1.0})
    assert len(table) == 4 and (table["n"] == 2).all()
    assert len(analysis.margins_table(runs, jobs=1)) == 8 * 6


def test_a_swept_vector_is_analyzed_per_value(write_spec, tmp_path):
    """`inertia_scale = [1.0, 0.7]` (each value the three axes alike) once crashed analyze: the store
    splits the vector into _xx/_yy/_zz columns, and the summary must group by those."""
    spec = write_spec("""
        [study]
        name = "vector"
        seed = 3
        replicates = 2
        [simulation]
        duration_s = 1.0
        [sweep]
        inertia_scale = [1.0, 0.7]
        [dispersions]
        mass_scale = { dist = "uniform", low = 0.9, high = 1.1 }
        """)
    store = tmp_path / "s"
    run_study(spec, store, quiet=True, say=lambda s: None)
    assert main(["analyze", str(store), "--jobs", "1"]) == 0
    summary = pd.read_csv(store / "analysis" / "summary.csv")
    assert sorted(summary["inertia_scale_yy"]) == [0.7, 1.0] and (summary["n"] == 2).all()
    assert (summary["inertia_scale_xx"] == summary["inertia_scale_zz"]).all()
