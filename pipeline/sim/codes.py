"""The names and codes the compiled kernel shares with the rest of the pipeline.

Plain constants, with no compiled code behind them, so that reading a spec or
a store never has to load the simulator.
"""

from __future__ import annotations


CONTROLLER_KINDS = {"linear": 0, "geometric": 1, "weighted_geometric": 2}
LINEAR, GEOMETRIC, WEIGHTED_GEOMETRIC = (CONTROLLER_KINDS[k] for k in ("linear", "geometric", "weighted_geometric"))
TRAJECTORY_KINDS = {"circle": 0, "hover": 1, "descent": 2}
CIRCLE, HOVER, DESCENT = TRAJECTORY_KINDS["circle"], TRAJECTORY_KINDS["hover"], TRAJECTORY_KINDS["descent"]

STATUS_OK, NOT_FINITE, TILTED, GROUNDED, LOST = 0, 1, 2, 3, 4
TOUCHED, NO_TOUCHDOWN = 5, 6  # a descent that landed (status ok), or had not by duration_s (docs/model.md)
DIVERGENCE_CAUSES = {
    NOT_FINITE: "state not finite",
    TILTED: "tilt limit exceeded",
    GROUNDED: "altitude below 0",
    LOST: "position error limit exceeded",
}
NO_TOUCHDOWN_CAUSE = "no touchdown by duration_s"
OSCILLATION_WINDOW_S = 20.0  # osc_tilt_deg: the tilt's spread over the last seconds flown
OSCILLATION_MIN_FLOWN_S = 40.0  # and none (NaN) below this much flight: no steady part (docs/model.md, "Oscillation")
TRACE_COLUMNS = ("t", "x", "y", "z", "x_d", "y_d", "z_d", "phi", "theta", "psi",
                 "phi_d", "theta_d", "psi_d") + tuple(f"thrust_{i}" for i in range(8))
