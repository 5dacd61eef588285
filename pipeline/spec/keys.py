"""How a key of a spec file is read: the TOML document, the names of its tables and keys, and
the checks of a key's value whose errors name the key (docs/spec.md, "A study spec (TOML)").

Nothing here computes with a value: it is read, its type and range checked, and returned.
"""

from __future__ import annotations

import difflib
import tomllib
from pathlib import Path
from typing import Any

from pipeline.errors import SpecError

STUDY_KEYS = {"name", "description", "seed", "replicates", "sampler"}
TRACE_KEYS = {"hz", "replicates"}
PROVENANCE = "provenance"  # what a store records of the code (study.toml); ignored in a spec
SAMPLERS = ("random", "lhs", "sobol")
DESIGN_TABLES = ("stopping", "sensitivity", "rare_event", "worst_case")
STOPPING_KEYS = ("batch", "max_replicates", "p_fail_halfwidth", "mean_halfwidth", "claim")
CLAIM_KEYS = ("reliability", "confidence")
DEFAULTS_KEY = "defaults"  # [requirements] defaults = false: only the requirements the spec gives
SENSITIVITY_KEYS = ("method", "n")
SENSITIVITY_METHODS = ("sobol",)
SUBSET_KEYS = ("samples_per_level", "p0", "max_levels", "replications")
IMPORTANCE_KEYS = ("samples", "search_budget")
RARE_EVENT_KEYS = ("method", "failure", *SUBSET_KEYS, *IMPORTANCE_KEYS)
RARE_EVENT_METHODS = ("subset", "importance")
WORST_CASE_KEYS = ("maximize", "minimize", "budget")


def suggest(key: str, allowed: list[str]) -> str:
    """' (did you mean X?)' for a near spelling, or the list of what is allowed."""
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else f"; allowed: {', '.join(sorted(allowed))}"


def read_toml(path: Path) -> dict[str, Any]:
    """The parsed TOML document (a UTF-8 byte-order mark, as some editors write, is skipped),
    or a SpecError that says why it cannot be read."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise SpecError(path, None, "no such file") from None
    except IsADirectoryError:
        raise SpecError(path, None, "is a folder, not a spec file") from None
    except OSError as err:
        raise SpecError(path, None, f"cannot be read: {err.strerror}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise SpecError(path, None, f"is not UTF-8 text (byte {err.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SpecError(path, None, f"not valid TOML: {err}") from None


def whole(path: Path, key: str, v: Any, low: int = 1) -> int:
    """A whole number >= low, or a SpecError naming the key."""
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        raise SpecError(path, key, f"must be a whole number >= {low}, got {v!r}")
    return v


def fraction(path: Path, key: str, v: Any, high: float = 1.0) -> float:
    """A number in (0, high), or a SpecError naming the key."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < high:
        raise SpecError(path, key, f"must be a number in (0, {high:g}), got {v!r}")
    return float(v)


def table_of(path: Path, doc: dict[str, Any], name: str, allowed: tuple[str, ...]) -> dict[str, Any] | None:
    """The table ``name`` of the spec (None when absent), its keys checked."""
    t = doc.get(name)
    if t is None:
        return None
    if not isinstance(t, dict):
        raise SpecError(path, name, "must be a table")
    for k in t:
        if k not in allowed:
            raise SpecError(path, f"{name}.{k}", "unknown key" + suggest(k, list(allowed)))
    return t
