"""The dispersions' joint distribution is one law in its two forms: the numpy maps of uniforms
that the sampled designs use and the OpenTURNS distribution that the rare-event designs sample.

Both must give the same point for the same standard-normal point: numpy maps z through
Phi(z L^T) and each marginal's inverse CDF; OpenTURNS' inverse iso-probabilistic (Nataf)
transformation of a normal copula maps z to F^-1(Phi(L z)). A mismatch in a marginal, in the
correlation matrix or in its factor shows here.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import examples
from scipy import special

from pipeline.spec.dispersions import Dispersion
from pipeline.spec.joint import column_names, copula, marginals, openturns_distribution
from pipeline.spec.study import Correlation

MASS = Dispersion("mass_scale", "uniform", (("low", 0.8), ("high", 1.2)))
INERTIA = Dispersion("inertia_scale", "normal", (("mean", 1.0), ("std", 0.1)), per_axis=True)
GAIN = Dispersion("kp_xy", "truncnorm", (("mean", 0.16), ("std", 0.02), ("low", 0.12), ("high", 0.2)))
WEIGHT = Dispersion("weight", "normal", (("mean", 7.0), ("std", 0.5)))


def numpy_form(z: np.ndarray, dispersions: tuple, correlations: tuple) -> np.ndarray:
    """The sampled designs' map of standard-normal points (rows) to parameter values."""
    return marginals(copula(special.ndtr(z), dispersions, correlations), dispersions)


def openturns_form(z: np.ndarray, dispersions: tuple, correlations: tuple) -> np.ndarray:
    """The rare-event designs' map: OpenTURNS' inverse iso-probabilistic transformation."""
    transform = openturns_distribution(dispersions, correlations).getInverseIsoProbabilisticTransformation()
    return np.array(transform(z.tolist()))


@pytest.mark.parametrize("dispersions, correlations", [
    ((MASS, GAIN), ()),
    ((MASS, INERTIA, GAIN), ()),
    ((MASS, WEIGHT), (Correlation("mass_scale", "weight", 0.6),)),
    ((MASS, INERTIA), (Correlation("mass_scale", "inertia_scale", -0.5),)),
    ((INERTIA, GAIN, MASS), (Correlation("inertia_scale", "kp_xy", 0.3), Correlation("kp_xy", "mass_scale", 0.4))),
], ids=["independent", "independent-per-axis", "two-scalars", "scalar-and-per-axis", "three"])
def test_the_numpy_and_the_openturns_forms_map_a_point_alike(dispersions, correlations):
    z = np.random.default_rng(3).standard_normal((200, len(column_names(dispersions))))
    np.testing.assert_allclose(numpy_form(z, dispersions, correlations),
                               openturns_form(z, dispersions, correlations), rtol=1e-9, atol=1e-12)


@settings(max_examples=examples(30), deadline=None)
@given(rho=st.floats(-0.9, 0.9), z=st.lists(st.floats(-4.0, 4.0), min_size=2, max_size=2))
def test_the_two_forms_agree_over_correlations_and_points(rho, z):
    dispersions, correlations = (MASS, GAIN), (Correlation("mass_scale", "kp_xy", rho),)
    point = np.array([z])
    np.testing.assert_allclose(numpy_form(point, dispersions, correlations),
                               openturns_form(point, dispersions, correlations), rtol=1e-9, atol=1e-12)


def test_the_openturns_form_keeps_the_correlation_and_the_marginals():
    """Its sample's normal-score correlation is the spec's rho, its marginals the spec's laws."""
    import openturns as ot

    ot.RandomGenerator.SetSeed(1)
    joint = openturns_distribution((MASS, WEIGHT), (Correlation("mass_scale", "weight", 0.6),))
    x = np.array(joint.getSample(20000))
    assert 0.8 <= x[:, 0].min() and x[:, 0].max() <= 1.2
    assert abs(x[:, 1].mean() - 7.0) < 0.02 and abs(x[:, 1].std() - 0.5) < 0.01
    scores = special.ndtri(np.column_stack([(x[:, 0] - 0.8) / 0.4, special.ndtr((x[:, 1] - 7.0) / 0.5)]))
    assert abs(np.corrcoef(scores.T)[0, 1] - 0.6) < 0.02
