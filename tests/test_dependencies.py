"""This install meets pyproject.toml: every dependency has a floor and the installed release is within
its range, and the installed metadata is this pyproject's (a stale editable install is not). That the
floors themselves work is CI's oldest environment (.ci/oldest.txt, tests/test_oldest_pins.py)."""

import tomllib
from importlib.metadata import requires, version
from pathlib import Path

from packaging.requirements import Requirement
from packaging.version import Version

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def declared() -> dict[str, Requirement]:
    doc = tomllib.loads(PYPROJECT.read_text())
    return {r.name: r for r in map(Requirement, doc["project"]["dependencies"])}


def test_every_dependency_has_a_floor_the_installed_version_meets():
    for name, req in declared().items():
        assert any(s.operator == ">=" for s in req.specifier), f"{name} has no floor"
        assert Version(version(name)) in req.specifier, f"{name} {version(name)} is outside {req.specifier}"


def test_the_installed_metadata_is_this_pyproject():
    installed = {Requirement(r).name: Requirement(r) for r in requires("lander-mc") if "extra" not in r}
    assert {n: str(r.specifier) for n, r in installed.items()} == \
        {n: str(r.specifier) for n, r in declared().items()}, "reinstall: pip install -e '.[test]'"
