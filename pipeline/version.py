"""Provenance: the code version of the rows a worker makes, and a compiled cache keyed by it.

``CODE_VERSION`` hashes the source of every project module that turns a run
into a stored row: ``pipeline.execute.worker`` and everything it imports from
the project, found by reading their imports (``ast``), package ``__init__``
files included. numba's ``cache=True`` checks only the timestamp of the file
that defines a function, never of the files its callees live in, so a cached
kernel can outlive an edit of a callee. ``guard_compiled_cache`` therefore
points numba's cache at a folder named by the code version: changed sources
mean an empty cache, never stale machine code.
"""

from __future__ import annotations

import ast
import hashlib
import os
import shutil
import sys
from pathlib import Path

ROOT_MODULE = "pipeline.execute.worker"  # what turns a Run into a stored row
PROJECT_PACKAGES = ("pipeline", "analysis")
CACHE_ENV = "LANDER_MC_CACHE"  # base folder of the compiled caches (default ~/.cache/lander-mc)
CACHES_KEPT = 8  # compiled caches of other code versions kept, most recently used first


def module_file(name: str) -> Path | None:
    """The source file of a project module, or None when it is not one (or does not exist)."""
    if name.split(".")[0] not in PROJECT_PACKAGES:
        return None
    parts = name.split(".")
    base = Path(__file__).resolve().parent.parent
    for candidate in (base.joinpath(*parts).with_suffix(".py"), base.joinpath(*parts, "__init__.py")):
        if candidate.is_file():
            return candidate
    return None


def imported_modules(path: Path, name: str) -> set[str]:
    """The modules a source file imports (absolute names; relative imports resolved)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_bytes())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)  # `from pkg import module`
    return found


def source_files(root: str = ROOT_MODULE) -> dict[str, Path]:
    """Every project module that ``root`` imports, directly or not, with its parent packages."""
    seen: dict[str, Path] = {}
    todo = [root]
    while todo:
        name = todo.pop()
        names = [".".join(name.split(".")[:i]) for i in range(1, name.count(".") + 2)]
        for n in names:  # importing a.b.c runs a/__init__ and a/b/__init__ first
            path = module_file(n)
            if path is None or n in seen:
                continue
            seen[n] = path
            todo.extend(imported_modules(path, n))
    return seen


def code_version(root: str = ROOT_MODULE) -> str:
    """12 hex digits of a SHA-256 over the module names and bytes of ``source_files(root)``."""
    h = hashlib.sha256()
    for name, path in sorted(source_files(root).items()):
        h.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:12]


CODE_VERSION = code_version()


def cache_base() -> Path:
    """Where the compiled caches live: $LANDER_MC_CACHE, else ~/.cache/lander-mc."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "lander-mc"


def guard_compiled_cache() -> Path:
    """Point numba's cache at <cache base>/numba-<CODE_VERSION> before any kernel is decorated.

    The environment is set (numba reads it when imported, and again in its
    compiler; worker processes inherit it), and so is numba's loaded config when
    numba was imported first. Caches of other versions beyond CACHES_KEPT are removed.
    """
    folder = cache_base() / f"numba-{CODE_VERSION}"
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    if "numba" in sys.modules:
        sys.modules["numba"].config.CACHE_DIR = str(folder)
    prune_caches(folder)
    return folder


def prune_caches(current: Path) -> None:
    """Remove the least recently used caches of other code versions beyond CACHES_KEPT."""
    base = current.parent
    if not base.is_dir():
        return
    others = sorted((p for p in base.glob("numba-*") if p.is_dir() and p != current),
                    key=lambda p: p.stat().st_mtime, reverse=True)
    for old in others[CACHES_KEPT:]:
        shutil.rmtree(old, ignore_errors=True)


def installed(package: str) -> str:
    """The installed version of a library (recorded beside the code version), or ''."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(package)
    except PackageNotFoundError:
        return ""

