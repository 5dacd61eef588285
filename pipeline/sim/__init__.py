"""The simulator: the paper's lander, its three cascade controllers and noise (MODEL.md)."""

from pipeline.sim.params import ParamError, RunParams
from pipeline.sim.simulate import RunResult, simulate

__all__ = ["ParamError", "RunParams", "RunResult", "simulate"]
