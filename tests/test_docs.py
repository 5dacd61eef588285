"""The documents live in the repository and stand alone: the spec reference names what the code
takes (every parameter, table and command); README points to it and to the model, `pipeline --help`
to it; and no tracked file refers to a document that is not in the repository, to a section that
document does not have, by a relative path that climbs out of the repository, or by an absolute
path into /work (where the project's material outside a clone lives)."""

import argparse
import contextlib
import io
import re
import subprocess
from pathlib import Path

import pytest

from pipeline.cli import main, parser
from pipeline.sim.params import parameter_fields
from pipeline.spec.keys import DESIGN_TABLES, RARE_EVENT_KEYS, STOPPING_KEYS, STUDY_KEYS, WORST_CASE_KEYS
from pipeline.spec.parameters import spec_key_of

ROOT = Path(__file__).resolve().parents[1]
SPEC = (ROOT / "docs/spec.md").read_text()

WRITTEN = ("report.md",)
"""Markdown files the pipeline writes into a store (``STORE/analysis/report.md``), not documents of
the repository: a mention of one is not a reference to a missing file."""
DELIBERATE = {("tests/test_spec_errors.py", "../" "escape")}
"""(file, path) of paths that climb out of the repository on purpose: a study name the spec reader
must refuse, not a reference. (Here and below, a path or name that a clone must not refer to is
split into two strings, so that the scan of this file does not read it.)"""
MD_NAME = re.compile(r"(?<![\w./-])((?:\.\./)*(?:[\w.-]+/)*[\w-][\w.-]*\.md)(?![\w-])")
"""A Markdown file named in a text, with its folders: ``docs/model.md``, ``../README.md``."""
CLIMB = re.compile(r"(?<![\w./-])(?:\.\./)+[\w.-]*(?:/[\w.-]+)*")
"""A relative path that climbs out of its file's folder."""
ABSOLUTE = re.compile(r"(?<![\w.~-])/work" r"/[\w./-]*")
"""An absolute path into the machine's /work, where the project's material outside a clone lives."""
NAME = r'\\?"((?:[^"\\\n]|\n[ \t#]*)+)\\?"'  # a quoted section name, maybe escaped, maybe over a line break
SECTION_REF = re.compile(r"`?((?:[\w.-]+/)*[\w.-]+\.md)`?,?[ \t]+\(?" + NAME
                         + r"((?:(?:,|[ \t\n]+and)[ \t\n#]+" + NAME + r")*)")
"""A reference to a section of a document: ``docs/model.md, "Noise"``, ``docs/choices.md ("State
estimator")``, ``docs/model.md, "Engines" and "Control allocation"``."""


def tracked_text_files() -> dict[str, str]:
    """The text of every file git tracks in the repository, by its path from the root (binary files
    left out): what a clone holds."""
    names = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    texts = {}
    for name in filter(None, names.decode().split("\0")):
        path = ROOT / name
        if not path.is_file():  # tracked, but deleted in the work tree
            continue
        data = path.read_bytes()
        try:
            if b"\0" not in data:
                texts[name] = data.decode()
        except UnicodeDecodeError:
            pass  # binary
    return texts


def in_repository(path: Path) -> bool:
    """Whether ``path`` exists and lies inside the repository."""
    path = path.resolve()
    return path.exists() and (path == ROOT or ROOT in path.parents)


def resolves(name: str, path: str) -> Path | None:
    """The repository file a path mentioned in file ``name`` names: from the root or from the
    mentioning file's folder; None when it is in neither."""
    return next((p for p in (ROOT / path, (ROOT / name).parent / path) if in_repository(p)), None)


def sections(document: Path) -> set[str]:
    """The names a reference may give a section of a Markdown document: its headings (also the part
    before a colon), and the bold lead of a list item (``- **Noise draws.**``), backticks dropped."""
    names = set()
    for line in document.read_text().splitlines():
        heading = re.match(r"#+\s+(.+)", line)
        lead = re.match(r"\s*- \*\*(.+?)\.?\*\*", line)
        for text in ([heading.group(1), heading.group(1).split(":")[0]] if heading else []) + (
                [lead.group(1)] if lead else []):
            names.add(text.replace("`", "").strip())
    return names


def outside_references(texts: dict[str, str]) -> list[str]:
    """Every reference in ``texts`` (path -> text) that the repository cannot answer: a Markdown
    file it does not hold, a section its document does not have, a path that climbs out of its
    file's folder to no file or folder of the repository, an absolute path into /work."""
    found = []
    for name, text in texts.items():
        for m in MD_NAME.finditer(text):
            path = m.group(1)
            if Path(path).name not in WRITTEN and resolves(name, path) is None:
                found.append(f"{name}: {path} is not in the repository")
        for m in CLIMB.finditer(text):
            path = m.group(0).rstrip(".")
            if (name, path) not in DELIBERATE and not in_repository((ROOT / name).parent / path):
                found.append(f"{name}: {path} leads to no file or folder of the repository")
        found += [f"{name}: {m.group(0)} is outside the repository" for m in ABSOLUTE.finditer(text)]
        for m in SECTION_REF.finditer(text):
            document = resolves(name, m.group(1))
            if document is None:
                continue  # named above
            wanted = [m.group(2), *re.findall(NAME, m.group(3))]
            have = sections(document)
            found += [f"{name}: {m.group(1)} has no section \"{section}\"" for section in
                      (" ".join(w.replace("#", " ").split()) for w in wanted) if section not in have]
    return found


def test_no_tracked_file_refers_to_a_document_or_path_outside_the_repository():
    """A clone stands alone: every document, section and path the README, the docs, the code, the
    studies and the tests name is in it."""
    texts = tracked_text_files()
    assert "README.md" in texts and "tests/test_docs.py" in texts
    found = outside_references(texts)
    assert not found, "\n".join(found)
    for name, path in DELIBERATE:  # each exception still names what it excuses
        assert path in texts[name], (name, path)
    assert all(f'"{w}"' in texts["analysis/report.py"] for w in WRITTEN)  # the pipeline still writes them


def test_the_reference_check_finds_what_a_clone_would_lack():
    """The design files the project once cited outside the repository, a section a document lacks and
    a path out of the repository are each found; a document, a section and a folder of the repository
    are not (the names split as in ``DELIBERATE``)."""
    texts = {"README.md": "see MODEL" + ".md and STUDIES" + ".md, in .." + "/shared/design, or /wo" + "rk/shared",
             "pipeline/sim/noise.py": 'docs/model' + '.md, "Noise" and "Nois"; '
                                      'docs/spec.md, "Beyond crude Monte Carlo"',
             "docs/choices.md": "`docs/model" + ".md`, \"Frames and\n  attitude\" and ../README.md, ../docs/"}
    found = outside_references(texts)
    assert found == ["README.md: MODEL" + ".md is not in the repository",
                     "README.md: STUDIES" + ".md is not in the repository",
                     "README.md: .." + "/shared/design leads to no file or folder of the repository",
                     "README.md: /wo" + "rk/shared is outside the repository",
                     "pipeline/sim/noise.py: docs/model.md has no section \"Nois\""], found


def test_readme_points_to_the_spec_and_the_model_in_the_repository():
    readme = (ROOT / "README.md").read_text()
    assert "docs/spec.md" in readme and "docs/model.md" in readme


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
