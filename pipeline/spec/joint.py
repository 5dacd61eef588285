"""The dispersions' joint distribution, defined once: the columns of a draw, each column's
marginal (its dispersion's inverse CDF), and the Gaussian copula of the ``[[correlation]]``
entries (docs/spec.md, "Beyond crude Monte Carlo").

Two forms are given of the same definition, because the designs use it two ways:

- as numpy maps of uniforms (``copula``, then ``marginals``): the sampled designs
  (random streams, LHS, Sobol', Saltelli; ``pipeline/expand/draws.py``) draw their own
  uniforms and map them, the normal scores correlated by the Cholesky factor;
- as OpenTURNS' ``JointDistribution`` (``openturns_distribution``): the rare-event
  estimators (``pipeline/expand/subset.py``, ``importance.py``) let OpenTURNS sample and
  transform the space itself (its ``NormalCopula``, its iso-probabilistic transformation).

Both read the same marginals (``Dispersion``) and the same correlation matrix
(``correlation_matrix``). They are not folded into one: OpenTURNS samples through its own
generator and its own factorisation, so drawing the sampled designs through it would move
every draw of every study, and the rare-event estimators need OpenTURNS' object to run.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy import special

from pipeline.sim.params import stored_columns
from pipeline.spec.dispersions import EDGE, Dispersion
from pipeline.spec.study import Correlation


def columns(dispersions: tuple[Dispersion, ...]) -> list[tuple[str, int]]:
    """(dispersion name, axis) of every column of a joint draw: per-axis vectors take three."""
    return [(d.name, i) for d in dispersions for i in range(d.width)]


def column_names(dispersions: tuple[Dispersion, ...]) -> list[str]:
    """The store column of each column of a joint draw: a vector drawn per element as its
    elements' columns, one drawn as one number (its elements equal) as its first element's."""
    return [n for d in dispersions for n in stored_columns(d.name)[:d.width]]


def correlation_matrix(dispersions: tuple[Dispersion, ...], correlations: tuple[Correlation, ...]) -> np.ndarray:
    """The normal scores' correlation over the draw's columns. Two scalars: rho. Two vectors drawn
    per element (of the same elements, ``designs.parse_correlations``): rho between matching
    elements. Such a vector and a scalar: rho between each element and the scalar, and rho^2
    between the elements (one common factor, as one physical cause would give)."""
    cols = columns(dispersions)
    width = {d.name: d.width for d in dispersions}
    C = np.eye(len(cols))
    for c in correlations:
        vector = [n for n in (c.a, c.b) if width[n] > 1]
        for i, (na, ia) in enumerate(cols):
            for j, (nb, ib) in enumerate(cols):
                if (na, nb) in ((c.a, c.b), (c.b, c.a)) and (len(vector) != 2 or ia == ib):
                    C[i, j] = c.rho
                elif len(vector) == 1 and na == nb == vector[0] and ia != ib:
                    C[i, j] = c.rho ** 2
    return C


def cholesky_factor(dispersions: tuple[Dispersion, ...], correlations: tuple[Correlation, ...]) -> np.ndarray:
    """The lower Cholesky factor of ``correlation_matrix``; numpy's LinAlgError when it is not
    positive definite (no joint distribution has those correlations)."""
    return np.linalg.cholesky(correlation_matrix(dispersions, correlations))


def copula(u: np.ndarray, dispersions: tuple[Dispersion, ...], correlations: tuple[Correlation, ...]) -> np.ndarray:
    """Uniforms (rows x columns) made dependent by the Gaussian copula of ``correlations``."""
    if not correlations:
        return u
    L = cholesky_factor(dispersions, correlations)
    return special.ndtr(special.ndtri(u) @ L.T)  # scipy.stats.norm's cdf and ppf


def marginals(u: np.ndarray, dispersions: tuple[Dispersion, ...]) -> np.ndarray:
    """Uniforms (rows x columns) to parameter values by each dispersion's inverse CDF (the
    uniforms kept in [EDGE, 1 - EDGE], where the spec loader checked the vehicle valid)."""
    u = np.clip(u, EDGE, 1.0 - EDGE)
    out = np.empty_like(u)
    i = 0
    for d in dispersions:
        out[:, i:i + d.width] = d.ppf(u[:, i:i + d.width])
        i += d.width
    return out


def openturns_marginal(d: Dispersion):
    """One column's marginal as an OpenTURNS distribution: the same law as ``Dispersion.ppf``'s."""
    import openturns as ot

    a = dict(d.args)
    if d.dist == "uniform":
        return ot.Uniform(a["low"], a["high"])
    if d.dist == "normal":
        return ot.Normal(a["mean"], a["std"])
    return ot.TruncatedNormal(a["mean"], a["std"], a["low"], a["high"])


def openturns_distribution(dispersions: tuple[Dispersion, ...], correlations: tuple[Correlation, ...]):
    """The joint distribution in OpenTURNS: the same marginals and the same Gaussian copula."""
    import openturns as ot

    marginal = []
    for d in dispersions:
        marginal += [openturns_marginal(d)] * d.width
    joint = ot.JointDistribution(marginal)
    if correlations:
        C = correlation_matrix(dispersions, correlations)
        R = ot.CorrelationMatrix(len(C))
        for i, j in itertools.product(range(len(C)), repeat=2):
            R[i, j] = float(C[i, j])
        joint.setCopula(ot.NormalCopula(R))
    return joint
