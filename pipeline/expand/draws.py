"""The joint dispersion draw of every replicate: uniforms from the sampler, the copula, the marginals.

Try 0 of replicate r takes its uniforms from the spec's design:

- ``random``: each dispersion's own stream of the replicate's seed;
- ``lhs`` / ``sobol``: point r of one scrambled ``scipy.stats.qmc`` design over
  all the draw's columns, seeded by the study seed;
- ``[sensitivity]``: row r of SALib's Saltelli design over the unit hypercube.

Later tries (a draw that gives an impossible vehicle is redrawn) come from the
replicate's own streams. A ``[[correlation]]`` maps the uniforms through a
Gaussian copula (normal scores correlated by the Cholesky factor of their
correlation matrix); each dispersion's inverse CDF then gives its values: both
maps are the joint distribution's (``pipeline/spec/joint.py``). Replicate r of
every case takes the same draw: common random numbers.
"""

from __future__ import annotations

import warnings
import zlib

import numpy as np

from pipeline.spec.joint import columns, copula, marginals
from pipeline.spec.study import Spec

DESIGN_KEY = zlib.crc32(b"design") + 2**32  # the design's seed stream, apart from every replicate's


def design_seed(spec: Spec) -> np.random.Generator:
    """The generator that scrambles the study's design (from the study seed)."""
    return np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(DESIGN_KEY,)))


def saltelli_points(spec: Spec) -> np.ndarray:
    """SALib's Saltelli design (first order and total) over the unit hypercube of the draw's columns."""
    from SALib.sample import sobol

    d = len(columns(spec.dispersions))
    problem = {"num_vars": d, "names": [f"u{i}" for i in range(d)], "bounds": [[0.0, 1.0]] * d}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a non-power-of-two n: `design_warnings` says it once
        return sobol.sample(problem, spec.sensitivity.n, calc_second_order=False, scramble=True,
                            seed=design_seed(spec))


def qmc_points(spec: Spec) -> np.ndarray:
    """The study's scrambled LHS or Sobol design, one point per replicate."""
    from scipy.stats import qmc  # only for these designs: scipy.stats takes half a second to load

    d = len(columns(spec.dispersions))
    engine = (qmc.LatinHypercube(d, seed=design_seed(spec)) if spec.sampler == "lhs"
              else qmc.Sobol(d, scramble=True, seed=design_seed(spec)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a non-power-of-two Sobol n: `design_warnings` says it once
        return engine.random(spec.replicates)


def stream_uniforms(spec: Spec, seed: int, t: int) -> np.ndarray:
    """Try t's uniforms of one replicate from its dispersions' own streams (the draw's columns)."""
    return np.concatenate([d.uniforms(seed, t + 1)[t] for d in spec.dispersions])


def joint_values(u: np.ndarray, spec: Spec) -> np.ndarray:
    """Uniforms (rows x columns) to the dispersions' values: the copula, then the marginals."""
    return marginals(copula(u, spec.dispersions, spec.correlations), spec.dispersions)


def first_draws(spec: Spec, seeds: list[int]) -> np.ndarray:
    """Try 0 of every replicate's joint draw (replicates x columns)."""
    if not spec.dispersions:
        return np.empty((len(seeds), 0))
    if spec.sensitivity:
        u = saltelli_points(spec)
    elif spec.sampler in ("lhs", "sobol"):
        u = qmc_points(spec)
    else:
        u = np.array([stream_uniforms(spec, seed, 0) for seed in seeds])
    return joint_values(u, spec)


def later_draw(spec: Spec, seed: int, t: int) -> np.ndarray:
    """Try t >= 1 of one replicate's joint draw, from its own streams."""
    return joint_values(stream_uniforms(spec, seed, t)[None, :], spec)[0]


def design_warnings(spec: Spec) -> list[str]:
    """What a user should know about the design before running it."""
    n = spec.sensitivity.n if spec.sensitivity else spec.replicates
    if (spec.sampler == "sobol" or spec.sensitivity) and n & (n - 1):
        what = "sensitivity.n" if spec.sensitivity else "study.replicates"
        return [f"warning: {what} = {n} is not a power of two: Sobol' points keep their balance "
                f"properties only at powers of two (say {1 << n.bit_length()})"]
    if spec.stopping and spec.stopping.claim:
        from pipeline.inference.sequential import claim_design  # scipy.stats: only for a claim

        st = spec.stopping
        if max(claim_design(st.batch, st.max_replicates, *st.claim).lower) < 0:
            return [f"warning: stopping.claim: {st.claim[0]:g} at {st.claim[1]:g} cannot be shown within "
                    f"max_replicates = {st.max_replicates}, even with no failure; only refuting it is possible"]
    return []
