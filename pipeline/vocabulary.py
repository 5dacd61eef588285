"""The names the whole pipeline shares: the metrics of a run and the axes they and the parameters
are given on. Defined once here, below every stage, so that a stage, the store and the analysis
spell them alike; plain constants, so reading them loads nothing.
"""

from __future__ import annotations

METRICS = ("mse_x", "mse_y", "mse_z", "max_tilt_deg", "sat_frac", "fuel_kg", "max_err_m",
           "final_err_m", "osc_tilt_deg")
"""Every metric of a run, in the order the kernel writes them (MODEL.md, "Outputs of one run")."""
KERNEL_OUTPUTS = METRICS + ("status_code", "t_end_s")
"""The kernel's output slots: the metrics, then how and when the flight ended."""
MSE_METRICS = ("mse_x", "mse_y", "mse_z")
"""The tracking errors, one per position axis."""

POSITION_AXES = ("x", "y", "z")
"""The inertial axes of position, velocity and the tracking errors."""
INERTIA_AXES = ("xx", "yy", "zz")
"""The principal axes of the inertia; a per-axis parameter's columns end in these."""
ATTITUDE_AXES = ("roll", "pitch", "yaw")
"""The body axes of attitude and rate."""
ESTIMATED_AXES = POSITION_AXES + ATTITUDE_AXES
"""The six axes the Kalman filter estimates, each a (value, rate) pair."""
ENGINES = tuple(str(i) for i in range(8))
"""The eight engines by index; a per-engine parameter's columns end in these."""
MISALIGNMENT_AXES = ("x", "y")
"""An engine's misalignment: a small turn about body x, then about body y."""
