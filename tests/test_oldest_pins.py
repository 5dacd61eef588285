""".ci/oldest.txt pins every dependency pyproject.toml declares at exactly its floor, so the
oldest environment CI builds from it tests the lower end of the declared range."""

import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]


def declared() -> list[Requirement]:
    """The runtime dependencies and every extra's, as pyproject.toml declares them."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    lines = project["dependencies"] + [r for extra in project["optional-dependencies"].values() for r in extra]
    return [Requirement(line) for line in lines]


def pins() -> dict[str, Version]:
    """The == pins of .ci/oldest.txt, by normalised name."""
    out = {}
    for line in (ROOT / ".ci" / "oldest.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            req = Requirement(line)
            (spec,) = req.specifier
            assert spec.operator == "==", f"{line}: a constraint of the oldest environment pins with =="
            out[norm(req.name)] = Version(spec.version)
    return out


def norm(name: str) -> str:
    return name.lower().replace("_", "-")


def floor(req: Requirement) -> Version:
    floors = [Version(s.version) for s in req.specifier if s.operator == ">="]
    assert floors, f"{req}: every dependency declares a floor"
    return max(floors)


def test_every_declared_dependency_is_pinned_at_its_floor():
    pinned = pins()
    for req in declared():
        assert norm(req.name) in pinned, f"{req.name} is not pinned in .ci/oldest.txt"
        assert pinned[norm(req.name)] == floor(req), f"{req.name}: pinned {pinned[norm(req.name)]}, floor {floor(req)}"
        for extra in req.extras:  # dask[distributed]: the extra's package at the same floor
            assert pinned.get(norm(extra)) == floor(req), f"{req.name}[{extra}] is not pinned at {floor(req)}"


def test_nothing_is_pinned_that_pyproject_does_not_declare():
    names = {norm(r.name) for r in declared()} | {norm(e) for r in declared() for e in r.extras}
    assert set(pins()) <= names, sorted(set(pins()) - names)
