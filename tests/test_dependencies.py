"""The declared dependency floors are true: each is at least the release that has what the code calls."""

import tomllib
from importlib.metadata import requires, version
from pathlib import Path

import control
import pandas as pd
from joblib import Parallel
from packaging.requirements import Requirement
from packaging.version import Version
from scipy import stats

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"
# package: (the first release with what the project calls, what it is, a check that this install has it)
FLOORS = {
    "control": ("0.10.2", "control.disk_margins", lambda: hasattr(control, "disk_margins")),
    "joblib": ("1.4", 'Parallel(return_as="generator_unordered")',
               lambda: Parallel(n_jobs=1, return_as="generator_unordered") is not None),  # else ValueError
    "pandas": ("2.1", "DataFrame.map", lambda: hasattr(pd.DataFrame, "map")),
    "openturns": ("1.25", "QuantileConfidence", lambda: hasattr(__import__("openturns"), "QuantileConfidence")
                  or hasattr(__import__("openturns.experimental").experimental, "QuantileConfidence")),
    "SALib": ("1.5", "SALib.sample.sobol", lambda: __import__("SALib.sample.sobol") is not None),
    "scipy": ("1.11", "stats.binomtest(...).proportion_ci", lambda: hasattr(stats.binomtest(1, 2), "proportion_ci")),
}


def declared() -> dict[str, Requirement]:
    doc = tomllib.loads(PYPROJECT.read_text())
    return {r.name: r for r in map(Requirement, doc["project"]["dependencies"])}


def floor(req: Requirement) -> Version:
    return min(Version(s.version) for s in req.specifier if s.operator in (">=", "=="))


def test_each_floor_is_at_least_the_release_the_code_needs():
    reqs = declared()
    for package, (needed, what, present) in FLOORS.items():
        assert floor(reqs[package]) >= Version(needed), f"{package}: {what} needs >= {needed}"
        assert present(), f"{package} {version(package)} lacks {what}"


def test_every_dependency_has_a_floor_the_installed_version_meets():
    for name, req in declared().items():
        assert any(s.operator == ">=" for s in req.specifier), f"{name} has no floor"
        assert Version(version(name)) in req.specifier, f"{name} {version(name)} is below {req.specifier}"


def test_the_installed_metadata_is_this_pyproject():
    installed = {Requirement(r).name: Requirement(r) for r in requires("lander-mc") if "extra" not in r}
    assert {n: str(r.specifier) for n, r in installed.items()} == \
        {n: str(r.specifier) for n, r in declared().items()}, "reinstall: pip install -e '.[test]'"
