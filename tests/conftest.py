"""Helpers shared by the pipeline tests: tiny specs on disk, the CLI in a subprocess, and the
Hypothesis profiles.

Hypothesis profiles, chosen by the HYPOTHESIS_PROFILE environment variable:

- ``dev`` (the default, the README's test command): a fifth of each test's example count (at least
  10), derandomized, so a run of the same code draws the same examples on every machine.
- ``ci`` (.ci/run sets it): derandomized too, with each test's full example count
  (``examples(n)`` gives n); a falsifying example CI finds is found again on a laptop with
  HYPOTHESIS_PROFILE=ci.
- ``random``: the full counts from fresh random draws, to hunt for new falsifying examples; keep
  each one found as an explicit ``@example`` on its test.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("random", derandomize=False, deadline=None, print_blob=True)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "dev")
settings.load_profile(PROFILE)


def examples(n: int) -> int:
    """A test's example count under the loaded profile: n, or under ``dev`` a fifth of it (>= 10).
    Tests give their count here, not to @settings directly, which would override the profile."""
    return max(10, n // 5) if PROFILE == "dev" else n

TINY = """
[study]
name = "tiny"
seed = 11
replicates = {replicates}

[simulation]
duration_s = {duration}

[sweep]
controller = ["linear", "weighted_geometric"]
snr_db = [inf, 40.0]

[dispersions]
mass_scale = {{ dist = "uniform", low = 0.9, high = 1.1 }}
"""


@pytest.fixture
def write_spec(tmp_path: Path):
    """Write a spec text (dedented) to tmp_path/<name>.toml and return its path."""
    def write(text: str, name: str = "spec") -> Path:
        path = tmp_path / f"{name}.toml"
        path.write_text(textwrap.dedent(text))
        return path
    return write


@pytest.fixture
def tiny_spec(write_spec):
    """A 4-case study with a dispersion and noise; replicates and duration set per test."""
    def make(replicates: int = 3, duration: float = 2.0, name: str = "spec") -> Path:
        return write_spec(TINY.format(replicates=replicates, duration=duration), name)
    return make


def cli(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run `pipeline ARGS` in a new interpreter."""
    return subprocess.run([sys.executable, "-m", "pipeline.cli", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


def start_run(spec: Path, store: Path, *options: str) -> subprocess.Popen:
    """`pipeline run` in its own process group, as a terminal runs it."""
    return subprocess.Popen([sys.executable, "-m", "pipeline.cli", "run", str(spec), "--store", str(store),
                             "--quiet", *options], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def kill_after_chunks(spec: Path, store, chunks: int, timeout: float = 120) -> None:
    """Start `pipeline run`, SIGKILL it once ``chunks`` chunks are stored (a store.Store)."""
    proc = start_run(spec, store.root)
    end = time.monotonic() + timeout
    while len(store.part_files()) < chunks:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < end, f"{chunks} chunks not written in time"
        time.sleep(0.02)
    proc.kill()
    proc.wait()


def assert_resumes_to(spec: Path, store, clean: Path, chunks: int) -> None:
    """SIGKILL `pipeline run` of ``spec`` once ``chunks`` chunks are in ``store`` (a store.Store),
    run it again, and find the rows of the uninterrupted store ``clean``."""
    kill_after_chunks(spec, store, chunks)
    assert 0 < len(pd.read_parquet(store.runs)) < len(sorted_rows(clean))
    resumed = cli("run", str(spec), "--store", str(store.root), "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    pd.testing.assert_frame_equal(sorted_rows(store.root), sorted_rows(clean))


def sorted_rows(store: Path) -> pd.DataFrame:
    """The stored rows in run_id order, without the timing column (the only one that may differ)."""
    rows = pd.read_parquet(store / "runs").drop(columns="wall_s")
    return rows.sort_values("run_id").reset_index(drop=True)


def assert_refused(folder: Path, text: str, key: str, allowed: str) -> None:
    """`pipeline run` of a spec text in ``folder`` exits 2, its one-line message names the key and
    what is allowed, and nothing is written. ``folder`` must be the working folder."""
    import contextlib
    import io

    from pipeline.cli import main

    spec = folder / "bad.toml"
    spec.write_text(text)
    with contextlib.redirect_stderr(io.StringIO()) as err:
        assert main(["run", str(spec)]) == 2
    message = err.getvalue()
    assert key in message and allowed in message and "Traceback" not in message, message
    assert sorted(p.name for p in folder.iterdir()) == ["bad.toml"]
