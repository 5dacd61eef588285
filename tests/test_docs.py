"""The spec reference lives in the repository and names what the code takes: every parameter, table
and command; README and `pipeline --help` point there, never outside the repository."""

import argparse
import contextlib
import io
import re
from pathlib import Path

import pytest

from pipeline.cli import main, parser
from pipeline.sim.params import parameter_fields
from pipeline.spec.keys import DESIGN_TABLES, RARE_EVENT_KEYS, STOPPING_KEYS, STUDY_KEYS, WORST_CASE_KEYS
from pipeline.spec.parameters import spec_key_of

ROOT = Path(__file__).resolve().parents[1]
SPEC = (ROOT / "docs" / "spec.md").read_text()


def test_readme_points_to_the_spec_reference_in_the_repository():
    readme = (ROOT / "README.md").read_text()
    assert "docs/spec.md" in readme and "../shared" not in readme


def test_the_spec_reference_names_every_key_a_spec_takes():
    keys = {spec_key_of(f.metadata["table"], n) for n, f in parameter_fields().items()}
    keys |= STUDY_KEYS | set(STOPPING_KEYS) | set(RARE_EVENT_KEYS) | set(WORST_CASE_KEYS)
    missing = sorted(k for k in keys if f"`{k}`" not in SPEC)
    assert not missing, f"docs/spec.md does not name {missing}"
    tables = (*DESIGN_TABLES, "requirements", "traces", "sweep", "dispersions", "verify")
    assert all(f"`[{t}]`" in SPEC for t in tables)


def test_the_spec_reference_names_every_command_and_option():
    sub = next(a for a in parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name, command in sub.choices.items():
        assert re.search(rf"^pipeline {name} ", SPEC, re.M), name
        options = [o for a in command._actions for o in a.option_strings if o.startswith("--") and o != "--help"]
        assert all(o in SPEC for o in options), (name, options)


def test_pipeline_help_names_the_reference_and_the_exit_codes():
    with contextlib.redirect_stdout(io.StringIO()) as out, pytest.raises(SystemExit):
        main(["--help"])
    text = " ".join(out.getvalue().split())
    assert "docs/spec.md" in text and "0 done, 2 a bad spec or usage" in text and "1 anything else" in text
    assert "3 `verify --strict`" in text
