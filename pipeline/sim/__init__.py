"""The simulator: the paper's lander, its three cascade controllers and noise (docs/model.md).

``RunParams`` and ``ParamError`` are plain Python. ``simulate``,
``simulate_batch`` and ``RunResult`` (pipeline/sim/flight.py) load the compiled
kernel when first asked for, so that reading specs and stores never pays for it.
"""

from pipeline.version import guard_compiled_cache

guard_compiled_cache()  # before any kernel is decorated: no stale compiled code (pipeline/version.py)

from pipeline.sim.params import ParamError, RunParams  # noqa: E402

FLIGHT = ("simulate", "simulate_batch", "RunResult")
__all__ = ["ParamError", "RunParams", *FLIGHT]


def __getattr__(name: str):
    """The entry points of pipeline/sim/flight.py, imported on first use."""
    if name in FLIGHT:
        from pipeline.sim import flight

        return getattr(flight, name)
    raise AttributeError(f"module 'pipeline.sim' has no attribute {name!r}")
