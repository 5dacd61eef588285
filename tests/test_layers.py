"""The stages import only downward: no stage of the pipeline imports the analysis that reads its
store, the analysis never imports the command line above it, and no module imports, even inside a
function, a module that imports it back (docs/architecture.md)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TOP = ("pipeline/cli.py", "pipeline/commands")  # the command line sits above the analysis


def module_name(path: Path) -> str:
    """The dotted name of a source file of the repo."""
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path, known: set[str]) -> set[str]:
    """The repo's modules that a file imports anywhere in it (a function's imports included)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            subs = [f"{node.module}.{a.name}" for a in node.names]  # `from package import module`
            names = [s for s in subs if s in known] or [node.module]
        else:
            continue
        found |= {n for n in names if n in known}
    return found


def graph() -> dict[str, set[str]]:
    """Module -> the repo modules it imports, over pipeline/ and analysis/."""
    files = [p for pkg in ("pipeline", "analysis") for p in (ROOT / pkg).rglob("*.py")]
    known = {module_name(p) for p in files}
    return {module_name(p): imports(p, known) - {module_name(p)} for p in files}


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected set of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in g.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                part.append(w)
                if w == v:
                    break
            if len(part) > 1:
                found.append(sorted(part))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return found


def test_no_stage_of_the_pipeline_imports_the_analysis() -> None:
    g = graph()
    below = {m for m in g if m.startswith("pipeline") and not any(
        m == t.replace("/", ".").removesuffix(".py") or m.startswith(t.replace("/", ".") + ".") for t in TOP)}
    offenders = {m: sorted(i for i in g[m] if i.startswith("analysis")) for m in sorted(below)}
    assert {m: i for m, i in offenders.items() if i} == {}


def test_the_analysis_never_imports_the_command_line() -> None:
    g = graph()
    offenders = {m: sorted(i for i in g[m] if i == "pipeline.cli" or i.startswith("pipeline.commands"))
                 for m in sorted(g) if m.startswith("analysis")}
    assert {m: i for m, i in offenders.items() if i} == {}


def test_no_import_cycle_among_the_modules() -> None:
    assert cycles(graph()) == []


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
