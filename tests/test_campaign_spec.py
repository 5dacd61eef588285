"""The campaign's parameters in a spec, the store and the analysis (issue #21): every existing
run id as before, a vector dispersed per element into a column per element, the frozen spec
read back, and the campaign studies expand."""

import hashlib
import json
import tomllib
import zlib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tomli_w
from scipy.stats import norm

from analysis.stats.rank_correlations import drivers
from analysis.stored import dispersed_columns
from pipeline.commands.run import run_study
from pipeline.expand.cases import cases, expand, run_ids
from pipeline.sim.params import ELEMENTS
from pipeline.spec.document import resolved_document
from pipeline.spec.joint import column_names, correlation_matrix
from pipeline.spec.load import load_spec
from pipeline.store.columns import SCHEMA
from pipeline.vocabulary import ENGINES

STUDIES = Path(__file__).resolve().parent.parent / "studies"
BEFORE = json.loads((Path(__file__).parent / "data" / "study_ids_before_campaign.json").read_text())
QUIET = {"quiet": True, "say": lambda s: None}


def sha(ids) -> str:
    return hashlib.sha256("\n".join(sorted(ids)).encode()).hexdigest()


@pytest.mark.parametrize("name", sorted(k for k in BEFORE if not k.startswith("_")))
def test_every_existing_study_keeps_its_run_and_case_ids(name):
    """The ids of commit a77b311 (before the campaign parameters), those of the truncated-normal
    studies since their quantile came from OpenTURNS (the file's ``_truncnorm``): a draw or a default
    that moved would change a run id (its hash holds every parameter off its default, drawn values
    included)."""
    spec = load_spec(STUDIES / f"{name}.toml")
    ids = run_ids(spec)
    assert len(ids) == BEFORE[name]["runs"]
    assert sha(ids) == BEFORE[name]["run_ids_sha256"]
    assert sha(c.case_id for c in cases(spec)) == BEFORE[name]["case_ids_sha256"]


def spec_of(folder: Path, text: str):
    """The validated spec of a spec text."""
    path = folder / "spec.toml"
    path.write_text(text)
    return load_spec(path)


def stream_uniforms(seed: int, name: str, n: int) -> np.ndarray:
    """A dispersion's first draw as docs/spec.md defines its stream: SeedSequence(seed, spawn_key
    = (1, crc32(name))), n uniforms, one per element."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1, zlib.crc32(name.encode())))).random(n)


def test_a_per_engine_dispersion_is_stored_one_column_per_element(write_spec, tmp_path):
    spec = write_spec("""
        [study]
        name = "per_engine"
        seed = 5
        replicates = 3
        [simulation]
        duration_s = 1.0
        dynamics_hz = 1000
        [dispersions]
        thrust_scale = { dist = "uniform", low = 0.9, high = 1.1 }
        misalignment_deg = { dist = "uniform", low = -0.5, high = 0.5 }
        cg_offset_m = { dist = "normal", mean = 0.0, std = 0.02 }
        """)
    run_study(spec, tmp_path / "s", **QUIET)
    runs = pd.read_parquet(tmp_path / "s" / "runs").sort_values("replicate")
    assert len(runs) == 3 and set(runs["status"]) == {"ok"}
    thrust = runs[[f"thrust_scale_{e}" for e in ENGINES]].to_numpy()
    mis = runs[[f"misalignment_deg_{e}" for e in ELEMENTS["misalignment_deg"]]].to_numpy()
    cg = runs[["cg_offset_m_x", "cg_offset_m_y", "cg_offset_m_z"]].to_numpy()
    for row, seed in enumerate(runs["seed"]):
        np.testing.assert_allclose(thrust[row], 0.9 + 0.2 * stream_uniforms(seed, "thrust_scale", 8), rtol=1e-15)
        np.testing.assert_allclose(mis[row], -0.5 + stream_uniforms(seed, "misalignment_deg", 16), rtol=1e-15)
        np.testing.assert_allclose(cg[row], norm.ppf(stream_uniforms(seed, "cg_offset_m", 3), 0.0, 0.02),
                                   rtol=1e-12)
    assert len(np.unique(thrust)) == thrust.size  # every engine of every run its own draw
    assert list(runs.columns[runs.columns.str.startswith("misalignment_deg_0")]) == [
        "misalignment_deg_0_x", "misalignment_deg_0_y"]
    # the analysis takes each element as a parameter: the rank correlations name its columns
    doc = tomllib.loads((tmp_path / "s" / "study.toml").read_text())
    columns = dispersed_columns(doc, runs)
    assert columns == [*(f"thrust_scale_{e}" for e in ENGINES),
                       *(f"misalignment_deg_{e}" for e in ELEMENTS["misalignment_deg"]),
                       "cg_offset_m_x", "cg_offset_m_y", "cg_offset_m_z"]
    assert set(drivers(runs, columns, None, ("fuel_kg",))["parameter"]) == set(columns)


def test_a_vector_drawn_per_element_names_store_columns_for_the_designs(tmp_path):
    """The design's columns (Sobol' indices, worst-case rows, design points) are store columns."""
    names = set(SCHEMA.names)
    for name in ELEMENTS:
        spec_text = f'[study]\nname = "x"\n[dispersions]\n{name} = {{ dist = "uniform", low = 0.95, high = 1.05' \
                    f'{", per_axis = true" if name.startswith("inertia") else ""} }}\n'
        spec = spec_of(tmp_path, spec_text)
        cols = column_names(spec.dispersions)
        assert cols == [f"{name}_{e}" for e in ELEMENTS[name]]
        assert set(cols) <= names


def test_two_vectors_of_the_same_axes_correlate_axis_by_axis(tmp_path):
    spec = spec_of(tmp_path, '[study]\nname = "x"\nreplicates = 2\n[dispersions]\n'
                   'position_bias_m = { dist = "normal", mean = 0.0, std = 0.05 }\n'
                   'position_error_m = { dist = "normal", mean = 0.0, std = 0.5 }\n'
                   '[[correlation]]\nparams = ["position_bias_m", "position_error_m"]\nrho = 0.6\n')
    expected = np.block([[np.eye(3), 0.6 * np.eye(3)], [0.6 * np.eye(3), np.eye(3)]])
    np.testing.assert_array_equal(correlation_matrix(spec.dispersions, spec.correlations), expected)


def test_a_support_box_of_many_engine_elements_is_checked_at_its_ends_only(tmp_path):
    """27 columns (8 thrusts, 16 angles, 3 offsets) would be 2^27 corners; their rules are per
    element, so a [sensitivity] study over them loads at once."""
    spec = spec_of(tmp_path, '[study]\nname = "x"\n[sensitivity]\nmethod = "sobol"\nn = 8\n[dispersions]\n'
                   'thrust_scale = { dist = "uniform", low = 0.95, high = 1.05 }\n'
                   'misalignment_deg = { dist = "uniform", low = -0.5, high = 0.5 }\n'
                   'cg_offset_m = { dist = "uniform", low = -0.02, high = 0.02 }\n')
    assert len(column_names(spec.dispersions)) == 27
    assert len(list(expand(spec))) == 8 * (27 + 2)


@pytest.mark.parametrize("name,runs", [("campaign", 2000), ("campaign_engine_out", 3600)])
def test_the_campaign_studies_expand_and_their_frozen_spec_reads_back_with_the_same_runs(name, runs, tmp_path):
    spec = load_spec(STUDIES / f"{name}.toml")
    ids = run_ids(spec)
    assert len(ids) == runs
    frozen = tmp_path / "study.toml"
    frozen.write_bytes(tomli_w.dumps(resolved_document(spec)).encode())
    again = load_spec(frozen)
    assert again.dispersions == spec.dispersions and again.fixed.keys() >= spec.fixed.keys()
    assert run_ids(again) == ids
    widths = {d.name: d.width for d in spec.dispersions}
    assert widths["thrust_scale"] == 8 and widths["misalignment_deg"] == 16 and widths["wind_m_s"] == 3
