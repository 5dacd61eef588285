"""The names the whole pipeline shares: the metrics of a run and the axes they and the parameters
are given on. Defined once here, below every stage, so that a stage, the store and the analysis
spell them alike; plain constants, so reading them loads nothing.
"""

from __future__ import annotations

TOUCHDOWN_METRICS = ("td_time_s", "td_vz_m_s", "td_vh_m_s", "td_tilt_deg", "td_rate_deg_s", "td_x_m", "td_y_m",
                     "td_miss_m")
"""A descent's state at touchdown (docs/model.md, "Descent and touchdown"); empty on the other kinds."""
METRICS = ("mse_x", "mse_y", "mse_z", "max_tilt_deg", "sat_frac", "fuel_kg", "max_err_m",
           "final_err_m", "osc_tilt_deg") + TOUCHDOWN_METRICS
"""Every metric of a run, in the order the kernel writes them (docs/model.md, "Outputs of one run")."""
KERNEL_OUTPUTS = METRICS + ("status_code", "t_end_s")
"""The kernel's output slots: the metrics, then how and when the flight ended."""
RUN_STATUSES = ("ok", "diverged", "no_touchdown", "error")
"""How a stored run ended: ok, diverged, a descent that did not touch down by duration_s, or an error."""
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
