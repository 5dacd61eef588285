"""The OpenTURNS this project admits (pyproject.toml: >=1.27,<1.28) finds the design points of the
importance designs as a reliability text defines them: on the limit state, one per region.

OpenTURNS 1.28 changed MultiFORM's bulges; on the one-region limit state below it also returns a
"design point" near the origin whose limit-state value is nowhere near the threshold, and the
importance designs then spend their search budget on a region that does not exist."""

import openturns as ot
import pytest


def design_points(limit: str, threshold: float) -> list[tuple[list[float], float]]:
    """MultiFORM's design points (standard space) of limit(x1, x2) > threshold, x ~ N(0, I), and
    the limit state's value at each."""
    f = ot.SymbolicFunction(["x1", "x2"], [limit])
    event = ot.ThresholdEvent(ot.CompositeRandomVector(f, ot.RandomVector(ot.Normal(2))), ot.Greater(), threshold)
    solver = ot.Cobyla()
    solver.setStartingPoint([0.0, 0.0])
    solver.setMaximumCallsNumber(2000)
    solver.setCheckStatus(False)
    multi = ot.MultiFORM(solver, event)
    multi.run()
    return [(list(r.getStandardSpaceDesignPoint()), f(r.getPhysicalSpaceDesignPoint())[0])
            for r in multi.getResult().getFORMResultCollection()]


def test_a_half_plane_has_one_design_point_at_its_distance_from_the_origin():
    """x1 > 4: one region, whose design point is (4, 0), beta = 4."""
    (point, value), *others = design_points("x1", 4.0)
    assert others == [], f"OpenTURNS {ot.__version__}: design points off the limit state: {others}"
    assert point == pytest.approx([4.0, 0.0], abs=1e-3) and value == pytest.approx(4.0, abs=1e-3)

