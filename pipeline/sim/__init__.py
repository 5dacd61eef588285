"""The simulator: the paper's lander, its three cascade controllers and noise (MODEL.md)."""

from pipeline.version import guard_compiled_cache

guard_compiled_cache()  # before any kernel is decorated: no stale compiled code (pipeline/version.py)

from pipeline.sim.params import ParamError, RunParams  # noqa: E402
from pipeline.sim.simulate import RunResult, simulate  # noqa: E402

__all__ = ["ParamError", "RunParams", "RunResult", "simulate"]
