"""Stage 1: read and validate a study spec (TOML)."""

from pipeline.spec.load import Spec, SpecError, load_spec

__all__ = ["Spec", "SpecError", "load_spec"]
