"""Running studies into the store: reproducibility, errors as data, the frozen spec, lock, corruption."""

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from conftest import cli, sorted_rows
from pipeline.cli import main
from pipeline.commands.expand import expand_study
from pipeline.commands.run import run_study
from pipeline.commands.status import store_status
from pipeline.store.store import Store, StoreBusy

QUIET = {"quiet": True, "say": lambda s: None}


def test_one_and_two_jobs_give_identical_rows_in_threads_and_in_processes(tiny_spec, tmp_path):
    from pipeline.sim.kernel import fly

    assert fly.targetoptions["nogil"]  # else the two threads would take turns, not two cores
    spec = tiny_spec(replicates=16)  # 64 runs: batches of 4 on two threads (or workers) at once
    run_study(spec, tmp_path / "one", jobs=1, **QUIET)
    run_study(spec, tmp_path / "threads", jobs=2, backend="threads", **QUIET)
    run_study(spec, tmp_path / "loky", jobs=2, backend="loky", **QUIET)
    one = sorted_rows(tmp_path / "one")
    assert len(one) == 64 and set(one["status"]) == {"ok"}
    pd.testing.assert_frame_equal(sorted_rows(tmp_path / "threads"), one)
    pd.testing.assert_frame_equal(sorted_rows(tmp_path / "loky"), one)


def test_what_a_command_imports_is_frozen_out_of_the_collectors_reach_which_then_runs_again():
    import gc

    from pipeline.cli import long_lived

    gc.unfreeze()
    with long_lived():
        assert not gc.isenabled()
        made = [[i] for i in range(1000)]  # tracked containers, as a module's import makes them
    assert gc.isenabled() and gc.get_freeze_count() >= len(made)
    gc.disable()
    try:
        with pytest.raises(ImportError), long_lived():
            raise ImportError("a failed import")
        assert not gc.isenabled()  # a collector that was off stays off
    finally:
        gc.enable()
        gc.unfreeze()


def test_the_script_exits_with_the_status_of_main_and_leaves_its_objects_frozen(tiny_spec, monkeypatch):
    import gc

    from pipeline.cli import script

    gc.unfreeze()
    for argv, status in ((["expand", str(tiny_spec())], 0), (["expand", "no-such-spec.toml"], 2)):
        monkeypatch.setattr(sys, "argv", ["pipeline", *argv])
        with pytest.raises(SystemExit) as stop:
            script()
        assert stop.value.code == status and gc.get_freeze_count() > 0
        gc.unfreeze()


def test_a_plain_study_reaches_its_first_batch_without_pandas_and_never_loads_scipy_stats(tiny_spec, tmp_path):
    """pandas and scipy.stats take most of a second to import, a third of a short study's start-up:
    the way to the first batch (spec, store scan, inventory, expansion) needs neither, and a study
    without stopping rules, adaptive designs, truncated normals or QMC designs never loads scipy.stats."""
    store = tmp_path / "s"
    run_study(tiny_spec(replicates=1), store, **QUIET)  # stored rows for the scan to read
    code = textwrap.dedent(f"""
        import sys
        import pipeline.commands.run as run
        real, loaded = run.execute, lambda: sorted(m for m in ("pandas", "scipy.stats") if m in sys.modules)
        def execute(*args, **kwargs):
            print("at the first batch:", loaded())
            return real(*args, **kwargs)
        run.execute = execute
        run.run_study({str(tiny_spec(replicates=2))!r}, {str(store)!r}, quiet=True)
        print("at the end:", loaded())
        """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "tiny: 8 runs, 4 already stored, running 4" in out
    assert "at the first batch: []" in out.splitlines()
    assert out.splitlines()[-1] == "at the end: ['pandas']"

def test_an_unknown_backend_is_refused_by_name(tiny_spec, tmp_path):
    with pytest.raises(ValueError, match="threads, loky or dask, got 'threading'"):
        run_study(tiny_spec(replicates=1), tmp_path / "s", backend="threading", **QUIET)


def test_a_second_run_on_a_finished_store_runs_nothing(tiny_spec, tmp_path, capsys):
    spec = tiny_spec(replicates=2)
    assert main(["run", str(spec), "--store", str(tmp_path / "s"), "--quiet"]) == 0
    files = Store(tmp_path / "s").part_files()
    assert main(["run", str(spec), "--store", str(tmp_path / "s"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "8 already stored, running 0" in out
    assert "controller=linear, snr_db=inf" in out and "mse_z" in out
    assert Store(tmp_path / "s").part_files() == files


def test_a_run_that_raises_becomes_an_error_row(tiny_spec, tmp_path, monkeypatch):
    import pipeline.execute.worker as worker

    real = worker.prepare

    def flaky(params, t):
        if params.controller == "linear" and params.sensor_snr_db == 40.0:
            raise FloatingPointError("boom in the linear noisy case")
        return real(params, t)

    monkeypatch.setattr(worker, "prepare", flaky)
    run_study(tiny_spec(replicates=2), tmp_path / "s", jobs=1, **QUIET)  # one job runs in this process
    rows = pd.read_parquet(tmp_path / "s" / "runs")
    errors = rows[rows["status"] == "error"]
    assert len(rows) == 8 and len(errors) == 2
    assert set(errors["error"]) == {"FloatingPointError: boom in the linear noisy case"}
    assert errors["mse_z"].isna().all()
    assert (rows.loc[rows["status"] == "ok", "error"].isna()).all()


def test_a_changed_spec_is_refused_but_more_replicates_are_added(tiny_spec, write_spec, tmp_path, capsys):
    store = tmp_path / "s"
    run_study(tiny_spec(replicates=2), store, **QUIET)
    frozen = (store / "study.toml").read_text()
    changed = tiny_spec(replicates=2, duration=3.0, name="changed")
    assert main(["run", str(changed), "--store", str(store), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "simulation.duration_s" in err and "frozen" in err and "--store" in err
    assert (store / "study.toml").read_text() == frozen
    assert len(pd.read_parquet(store / "runs")) == 8

    more = tiny_spec(replicates=3, name="more")
    assert main(["run", str(more), "--store", str(store), "--quiet"]) == 0
    assert "spec adds 4 runs" in capsys.readouterr().out
    assert len(pd.read_parquet(store / "runs")) == 12


def test_a_second_run_on_a_locked_store_is_refused(tiny_spec, tmp_path):
    spec = tiny_spec(replicates=1)
    store = Store(tmp_path / "s")
    with store.locked():
        with pytest.raises(StoreBusy, match="in use by pid"):
            run_study(spec, tmp_path / "s", **QUIET)
        result = cli("run", str(spec), "--store", str(tmp_path / "s"))
        assert result.returncode == 1 and "in use" in result.stderr
    assert not store.part_files()


def test_a_corrupt_chunk_is_reported_then_set_aside_and_redone(tiny_spec, tmp_path, capsys):
    spec = tiny_spec(replicates=2)
    store = Store(tmp_path / "s")
    run_study(spec, store.root, **QUIET)
    clean = sorted_rows(store.root)
    part = store.part_files()[0]
    part.write_bytes(part.read_bytes()[: part.stat().st_size // 2])  # truncated mid-file
    counts = store_status(store.root)
    assert counts["corrupt_files"] == 1 and counts["missing"] == 8
    assert "corrupt chunk" in capsys.readouterr().out
    run_study(spec, store.root, **QUIET)
    assert store_status(store.root, say=lambda s: None)["corrupt_files"] == 0
    pd.testing.assert_frame_equal(sorted_rows(store.root), clean)
    assert [p.name for p in store.quarantined.iterdir()] == [part.name]  # set aside whole, out of runs/
    assert [p.name for p in store.runs.iterdir()] == [p.name for p in store.part_files()]


def test_duckdb_and_polars_read_the_store_after_torn_chunks_are_set_aside(tiny_spec, tmp_path):
    # a torn chunk used to stay in runs/ as _corrupt.<name>: pandas skips such a name, but duckdb
    # ("No magic bytes found at end of file") and polars read every file their glob finds
    import duckdb
    import polars

    spec = tiny_spec(replicates=2)
    store = Store(tmp_path / "s")
    run_study(spec, store.root, **QUIET)
    part = store.part_files()[0]
    part.write_bytes(part.read_bytes()[: part.stat().st_size // 2])  # torn mid-file
    (store.runs / "_corrupt.part-old.parquet").write_bytes(b"PAR1 torn")  # as an older version hid one
    out = []
    run_study(spec, store.root, quiet=True, say=out.append)
    assert sum("corrupt chunk" in line for line in out) == 2, out
    assert sorted(p.name for p in store.quarantined.iterdir()) == sorted([part.name, "part-old.parquet"])
    glob = f"{store.runs}/**/*.parquet"
    assert duckdb.sql(f"SELECT count(*) FROM '{glob}'").fetchall() == [(8,)]
    assert polars.scan_parquet(glob).select(polars.len()).collect().item() == 8
    assert set(polars.read_parquet(glob)["run_id"]) == set(sorted_rows(store.root)["run_id"])


def test_pandas_reads_the_store_without_project_code(tiny_spec, tmp_path):
    run_study(tiny_spec(replicates=2), tmp_path / "s", **QUIET)
    code = textwrap.dedent(f"""
        import sys, pandas as pd
        rows = pd.read_parquet({str(tmp_path / 's' / 'runs')!r})
        assert not any(m.startswith(("pipeline", "analysis")) for m in sys.modules), "project imported"
        print(len(rows), sorted(set(rows["controller"])), rows["mse_z"].notna().all())
        """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/",
                         check=True).stdout
    assert out.split() == ["8", "['linear',", "'weighted_geometric']", "True"]


def test_store_columns_are_the_contract(tiny_spec, tmp_path):
    run_study(tiny_spec(replicates=1), tmp_path / "s", **QUIET)
    rows = pd.read_parquet(tmp_path / "s" / "runs")
    contract = ("run_id case_id replicate seed status t_end_s error controller snr_db sensor_snr_db "
                "thruster_snr_db mass_scale inertia_scale_xx inertia_scale_yy inertia_scale_zz kp_xy "
                "kd_xy kp_z kd_z kp_att kd_att kp_yaw kd_yaw weight mse_x mse_y mse_z max_tilt_deg "
                "sat_frac fuel_kg max_err_m final_err_m wall_s").split()
    assert set(contract) <= set(rows.columns)
    assert rows["mass_scale"].between(0.9, 1.1).all() and rows["mass_scale"].nunique() == 1


def test_replay_matches_and_writes_the_trace(tiny_spec, tmp_path):
    run_study(tiny_spec(replicates=1), tmp_path / "s", **QUIET)
    run_id = pd.read_parquet(tmp_path / "s" / "runs")["run_id"].iloc[2]
    result = cli("replay", str(tmp_path / "s"), run_id)
    assert result.returncode == 0, result.stderr
    assert "matches the store bit for bit" in result.stdout
    trace = pd.read_parquet(tmp_path / "s" / "traces" / f"{run_id}.parquet")
    assert len(trace) == 2.0 * 20 and {"t", "z", "z_d", "thrust_7"} <= set(trace.columns)
    full = cli("replay", str(tmp_path / "s"), run_id, "--hz", "5000")
    assert full.returncode == 0, full.stderr
    assert len(pd.read_parquet(tmp_path / "s" / "traces" / f"{run_id}.parquet")) == 2.0 * 5000
    assert cli("replay", str(tmp_path / "s"), run_id, "--hz", "3").returncode == 2
    unknown = cli("replay", str(tmp_path / "s"), "0123456789abcdef")
    assert unknown.returncode == 2 and "is not a run of study" in unknown.stderr


def test_expand_lists_cases_and_counts_and_writes_nothing(tiny_spec, tmp_path, monkeypatch, capsys):
    spec = tiny_spec(replicates=5)
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["expand", str(spec)]) == 0
    out = capsys.readouterr().out
    assert "4 cases x 5 replicates = 20 runs" in out
    assert "mass_scale ~ uniform" in out and "estimated compute" in out
    assert out.count("weighted_geometric") == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_expand_adds_the_first_compile_to_its_estimate_until_the_kernel_is_compiled(tiny_spec, tmp_path,
                                                                                   monkeypatch):
    # "estimated compute: 0.0 s" then took half a minute: the kernel's first compile
    from pipeline.execute.worker import ensure_kernel

    ensure_kernel()  # this code version's kernel is in its cache now
    out = []
    expand_study(tiny_spec(replicates=5), say=out.append)
    assert out[-1].startswith("estimated compute: ") and "compile" not in out[-1], out[-1]
    monkeypatch.setenv("LANDER_MC_CACHE", str(tmp_path / "fresh"))  # a machine that never compiled it
    out.clear()
    expand_study(tiny_spec(replicates=5), say=out.append)
    assert "after about 30 s to compile the simulator" in out[-1] and str(tmp_path / "fresh") in out[-1]


@pytest.mark.slow
def test_no_run_s_wall_time_holds_the_kernel_s_first_compile(tiny_spec, tmp_path):
    # the first batch's runs shared the compile: 22 s of wall_s against 0.004 s
    env = {**os.environ, "LANDER_MC_CACHE": str(tmp_path / "fresh")}  # nothing compiled yet
    done = subprocess.run([sys.executable, "-m", "pipeline.cli", "run", str(tiny_spec(replicates=8)), "--store",
                           str(tmp_path / "s"), "--jobs", "1", "--quiet"], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert any((tmp_path / "fresh").rglob("kernel.fly-*.nbi"))  # it did compile
    assert pd.read_parquet(tmp_path / "s" / "runs")["wall_s"].max() < 0.5


@pytest.mark.parametrize("where", ["a file", "under a file", "a folder of other files", "not creatable"])
def test_a_store_path_that_cannot_be_a_store_is_a_one_line_usage_error(tiny_spec, tmp_path, where):
    spec = tiny_spec(replicates=1)
    target = tmp_path / "target"
    if where == "a file":
        target.write_text("not a store")
        store = target
    elif where == "under a file":
        target.write_text("not a store")
        store = target / "store"
    elif where == "a folder of other files":
        target.mkdir()
        (target / "thesis.tex").write_text("keep me")
        store = target
    else:
        store = Path("/proc/lander-mc-store")  # not even root makes a folder here
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    result = cli("run", str(spec), "--store", str(store), "--quiet")
    assert result.returncode == 2, result.stderr
    assert result.stderr.count("\n") == 1 and f"--store {store}" in result.stderr
    assert "Traceback" not in result.stderr
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before  # nothing written


def test_run_status_and_analyze_agree_on_the_rows_of_the_spec(tiny_spec, write_spec, tmp_path, capsys):
    import analysis
    from pipeline.expand.cases import run_ids
    from pipeline.spec import load_spec

    a, b = tmp_path / "a", tmp_path / "b"
    run_study(tiny_spec(replicates=2), a, **QUIET)
    other = write_spec(textwrap.dedent(TINY_OTHER), "other")
    run_study(other, b, **QUIET)
    for part in Store(b).part_files():  # rows of another spec land in a's runs/
        shutil.copy(part, Store(a).runs / part.name)
    counts = store_status(a, say=lambda s: None)
    assert (counts["done"], counts["missing"], counts["foreign"]) == (8, 0, 6)
    more = tiny_spec(replicates=3, name="more")
    assert main(["run", str(more), "--store", str(a), "--quiet"]) == 0
    assert "8 already stored, running 4" in capsys.readouterr().out
    counts = store_status(a, say=lambda s: None)
    assert (counts["expected"], counts["done"], counts["missing"], counts["foreign"]) == (12, 12, 0, 6)
    runs = analysis.load(a)
    assert set(runs["run_id"]) == run_ids(load_spec(more)) and len(runs) == 12
    assert main(["analyze", str(a), "--jobs", "1"]) == 0
    assert pd.read_csv(a / "analysis" / "summary.csv")["n"].sum() == 12


TINY_OTHER = """
[study]
name = "other"
seed = 99
replicates = 1
[simulation]
duration_s = 1.0
[noise]
snr_db = 50.0
[sweep]
controller = ["linear", "geometric", "weighted_geometric"]
kp_z = [0.5, 0.6]
"""


def test_a_custom_engine_geometry_is_stored_as_json_text(write_spec, tmp_path):
    import json

    from pipeline.sim.engines import msl_engines

    e = msl_engines()
    spec = write_spec(f"""
        [study]
        name = "custom"
        [simulation]
        duration_s = 0.5
        [engines]
        engine_geometry = "custom"
        engine_positions_m = {e.positions.tolist()}
        engine_directions = {e.directions.tolist()}
        """)
    run_study(spec, tmp_path / "s", **QUIET)
    row = pd.read_parquet(tmp_path / "s" / "runs").iloc[0]
    assert json.loads(row["engine_positions_m"]) == e.positions.tolist()
    assert row["engine_geometry"] == "custom"


def test_a_batch_that_raises_is_flown_run_by_run_so_only_the_failing_run_is_an_error(tiny_spec, tmp_path,
                                                                                    monkeypatch):
    import pipeline.execute.worker as worker

    real = worker.fly_prepared

    def fails_with_a_heavy_lane(t, lanes):
        if any(lane["plant"][0] > 2050.0 for lane in lanes):  # mass_scale > 1.025
            raise MemoryError("no room for this lane")
        return real(t, lanes)

    spec = tiny_spec(replicates=6)
    run_study(spec, tmp_path / "clean", jobs=1, **QUIET)
    monkeypatch.setattr(worker, "fly_prepared", fails_with_a_heavy_lane)
    run_study(spec, tmp_path / "s", jobs=1, **QUIET)
    rows, clean = sorted_rows(tmp_path / "s"), sorted_rows(tmp_path / "clean")
    heavy = clean["mass_scale"] > 1.025
    assert 0 < heavy.sum() < len(clean)
    assert (rows.loc[heavy, "error"] == "MemoryError: no room for this lane").all()
    pd.testing.assert_frame_equal(rows[~heavy], clean[~heavy])


def test_a_study_whose_stderr_is_no_terminal_prints_progress_lines(tiny_spec, tmp_path, capsys):
    # piped to a file, the bar printed nothing between the study's first line and its table; how
    # often a line comes (5% or 10 s) is the clock's business: test_progress_lines_come_per_5_percent...
    run_study(tiny_spec(replicates=50), tmp_path / "s", quiet=False, say=lambda s: None)
    lines = capsys.readouterr().err.splitlines()
    done = [int(line.split(" of ")[0]) for line in lines]
    assert all(line.endswith(" s") and " of 200 runs (" in line for line in lines), lines
    assert len(done) >= 2 and done == sorted(set(done)) and done[-1] == 200
    assert lines[-1].startswith("200 of 200 runs (100%), ")


def test_progress_lines_come_per_5_percent_or_per_10_s_whichever_first(monkeypatch):
    """The Lines display on a clock this test moves: a line when 5% more runs are done, or when
    10 s have passed with any progress, and a last line at the end unless it would repeat one."""
    import io

    from pipeline.execute import progress

    now = [100.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: now[0])
    out = io.StringIO()
    with progress.Lines(200, out) as lines:
        for _ in range(9):  # 9 runs in 9 s: under 5% (10 runs) and under 10 s
            now[0] += 1.0
            lines.update(1)
        assert out.getvalue() == ""
        now[0] += 1.0
        lines.update(1)  # the 10th run: 5%
        now[0] += 9.5
        lines.update(3)  # 13 runs, 9.5 s after the last line: nothing
        now[0] += 0.5
        lines.update(1)  # 14 runs, 10 s after it: a line though under 5% more
        lines.update(10)  # 24: 5% more at once
        now[0] += 1.0
        lines.update(176)  # 200
    assert out.getvalue().splitlines() == ["10 of 200 runs (5%), 10 s", "14 of 200 runs (7%), 20 s",
                                           "24 of 200 runs (12%), 20 s", "200 of 200 runs (100%), 21 s"]
    out = io.StringIO()
    with progress.Lines(40, out) as lines:
        lines.update(38)
        lines.update(1)  # 39: under 5% (2 runs) more and no time: the close prints the end
    assert out.getvalue().splitlines() == ["38 of 40 runs (95%), 0 s", "39 of 40 runs (98%), 0 s"]
