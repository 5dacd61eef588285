"""The msl engine geometry and the pseudo-inverse allocation (docs/model.md, "Engines" and "Control allocation")."""

import numpy as np
import pytest

import reference_model

from pipeline.sim.engines import EngineSet, msl_engines


def test_allocation_pinv_is_the_moore_penrose_inverse_of_model_md_b():
    e = msl_engines()
    B = reference_model.msl_allocation()  # transcribed from docs/model.md apart from the project's code
    np.testing.assert_allclose(e.allocation_matrix(), B, atol=1e-12)
    P = e.allocation_pinv()
    assert P.shape == (8, 4)
    # B has full row rank, so B+ = B^T (B B^T)^-1; and the four Penrose conditions hold
    np.testing.assert_allclose(P, B.T @ np.linalg.inv(B @ B.T), atol=1e-12)
    np.testing.assert_allclose(B @ P, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(P @ B @ P, P, atol=1e-12)
    np.testing.assert_allclose((P @ B).T, P @ B, atol=1e-12)
    # the least-norm thrusts: adding any null-space direction of B makes them longer
    w = np.array([7422.0, 150.0, -80.0, 40.0])
    null = np.linalg.svd(B)[2][4:]
    for v in null:
        assert np.linalg.norm(P @ w + 0.1 * v) > np.linalg.norm(P @ w)


def test_hover_thrust_is_98729_n_on_every_engine():
    pinv = msl_engines().allocation_pinv()
    thrusts = pinv @ np.array([2000.0 * 3.711, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(thrusts, 987.29, atol=0.005)


def test_msl_engine_positions_and_canted_directions():
    e = msl_engines()
    np.testing.assert_allclose(np.linalg.norm(e.positions[:, :2], axis=1), 1.6)
    np.testing.assert_allclose(e.positions[:, 2], 0.4)
    np.testing.assert_allclose(e.directions[:, 2], np.cos(np.deg2rad(20.0)))
    # each force points inward: towards the vehicle axis in the horizontal plane
    assert np.all(np.sum(e.directions[:, :2] * e.positions[:, :2], axis=1) < 0)
    # engine 0 sits at 45 + 10 deg, engine 1 at 45 - 10 deg
    az = np.degrees(np.arctan2(e.positions[:, 1], e.positions[:, 0]))
    assert az[0] == pytest.approx(55.0) and az[1] == pytest.approx(35.0)


def test_equal_thrusts_give_pure_axial_force_and_no_torque():
    e = msl_engines()
    thrusts = np.full(8, 1000.0)
    np.testing.assert_allclose(thrusts @ e.directions, [0, 0, 8000 * np.cos(np.deg2rad(20))], atol=1e-9)
    np.testing.assert_allclose(thrusts @ e.torque_arms, 0.0, atol=1e-9)


def test_engine_set_rejects_a_wrong_shape():
    with pytest.raises(ValueError, match="8 rows of 3"):
        EngineSet(np.zeros((7, 3)), np.ones((7, 3)))
