"""The kernel's named layouts (pipeline/sim/layouts.py) index what they name: every slot constant
points at its name in the tuple it follows, the readers of a row use them, and a flown run's
outputs and trace, read by name, are the slots the kernel wrote."""

import numpy as np
import pytest

from pipeline.sim import lanes as ln
from pipeline.sim import layouts as lay
from pipeline.sim.codes import CIRCLE, DESCENT, HOVER, TRACE_COLUMNS, TRAJECTORY_KINDS
from pipeline.sim.estimator import COV, EST, INPUT, N_AXES, N_POSITION_AXES, SIZE, axis_states
from pipeline.sim.params import RunParams
from pipeline.vocabulary import ATTITUDE_AXES, ESTIMATED_AXES, KERNEL_OUTPUTS, POSITION_AXES, TOUCHDOWN_METRICS


@pytest.mark.parametrize("fields", [lay.Body._fields, lay.Gains._fields, lay.Limits._fields],
                         ids=["body", "gains", "limits"])
def test_each_row_slot_is_its_fields_place(fields):
    assert [getattr(lay, f.upper()) for f in fields] == list(range(len(fields)))


def test_the_row_sizes_are_their_tuples_lengths():
    assert lay.BODY_SIZE == len(lay.Body._fields) == 5
    assert lay.GAINS_SIZE == len(lay.Gains._fields) == 12  # what the controllers unpack
    assert lay.LIMITS_SIZE == len(lay.Limits._fields) == 5


@pytest.mark.parametrize("reader,cls,size", [(lay.as_body, lay.Body, lay.BODY_SIZE),
                                             (lay.as_gains, lay.Gains, lay.GAINS_SIZE),
                                             (lay.as_limits, lay.Limits, lay.LIMITS_SIZE)],
                         ids=["body", "gains", "limits"])
def test_the_compiled_readers_give_each_field_its_slot(reader, cls, size):
    row = np.arange(size, dtype=float) + 0.5
    read = reader(row)
    assert tuple(read) == tuple(row)
    assert cls(*read)._asdict() == {f: i + 0.5 for i, f in enumerate(cls._fields)}


def test_a_prepared_run_fills_every_batch_field_in_its_layout():
    from pipeline.sim.flight import prepare, timing

    p = RunParams(duration_s=1.0, controller="linear", kp_att=3.0, ki_z=0.02, thrust_min_n=10.0,
                  mass_scale=1.1, estimator="kalman", kalman_accel_m_s2=0.3, noise_model="process",
                  sensor_snr_db=70.0, rate_sigma_rad_s=0.01, thrust_sigma_n=5.0)
    row = prepare(p, timing(p, 0.0))
    assert set(row) - {"rng"} == set(lay.Batch._fields)
    assert row["gains"].shape == (lay.GAINS_SIZE,)
    gains = lay.as_gains(row["gains"])
    assert (gains.kp_att, gains.ki_z, gains.i_limit) == (3.0, 0.02, p.i_limit_m_s2)
    limits = lay.as_limits(row["limits"])
    assert (limits.thrust_min, limits.thrust_max, limits.error_limit) == (10.0, p.thrust_max_n, p.error_limit_m)
    assert limits.exhaust_velocity == p.isp_s * 9.80665
    plant, model = lay.as_body(row["plant"]), lay.as_body(row["model"])
    assert plant.mass == p.mass_kg * 1.1 and model.mass == p.mass_kg and plant.gravity == p.gravity_m_s2
    assert row["trajectory_params"][[lay.RADIUS, lay.PERIOD, lay.ALTITUDE]].tolist() == [
        p.radius_m, p.period_s, p.altitude_m]
    assert row["estimator"][lay.ESTIMATOR_ON] == 1.0 and row["estimator"][lay.Q_ACCEL] == 0.3
    assert row["estimator"].shape == (lay.ESTIMATOR_SIZE,)
    process = row["process"]
    assert process.shape == (lay.PROCESS_SIZE,) and process[lay.PROCESS_ON] == 1.0
    rate = lay.PROCESS_GROUPS.index(lay.RATE_NOISE)
    assert process[lay.PROCESS_ABSOLUTE + rate] == 0.01  # the rate group's absolute sigma
    assert process[lay.PROCESS_RELATIVE + rate] == 10 ** (-70 / 20)
    # process noise leaves the sensors exact and the thrusters as they were
    assert row["noise_relative"][:lay.N_SENSOR_GROUPS].tolist() == [0.0] * lay.N_SENSOR_GROUPS
    assert row["noise_absolute"][lay.THRUST_NOISE] == 5.0
    assert row["sensor_z"].shape[1] == lay.MEASUREMENT_SIZE


def test_the_noise_and_measurement_groups():
    assert lay.NOISE_GROUPS[:lay.N_SENSOR_GROUPS] == lay.SENSOR_GROUPS
    assert lay.NOISE_GROUPS[lay.THRUST_NOISE] == "thrusters"
    named = {lay.POSITION_NOISE: "position", lay.VELOCITY_NOISE: "velocity", lay.ANGLE_NOISE: "angles",
             lay.RATE_NOISE: "rates"}
    assert all(lay.NOISE_GROUPS[i] == name for i, name in named.items())
    assert [lay.NOISE_GROUPS[g] for g in lay.PROCESS_GROUPS] == ["position", "velocity", "rates"]
    starts = [lay.MEASURED_POSITION, lay.MEASURED_VELOCITY, lay.MEASURED_ANGLES, lay.MEASURED_RATES]
    assert starts == [lay.GROUP_SIZE * lay.SENSOR_GROUPS.index(g) for g in lay.SENSOR_GROUPS]
    assert lay.MEASUREMENT_SIZE == 12


def test_the_process_row_is_copied_onto_the_lane_rows_in_its_order():
    """The kernel copies Batch.process onto rows PROCESS ... of the batch table, which the process
    noise reads as PROCESS, REL_POS ..., ABS_POS ...: the two orders agree."""
    assert ln.REL_POS - ln.PROCESS == lay.PROCESS_RELATIVE
    assert ln.ABS_POS - ln.PROCESS == lay.PROCESS_ABSOLUTE
    assert ln.ABS_RATE - ln.PROCESS + 1 == lay.PROCESS_SIZE
    assert [ln.REL_POS, ln.REL_VEL, ln.REL_RATE] == list(range(ln.REL_POS, ln.REL_POS + len(lay.PROCESS_GROUPS)))


def test_the_metric_slots_index_the_kernel_outputs_in_order():
    assert [getattr(lay, name.upper()) for name in KERNEL_OUTPUTS] == list(range(len(KERNEL_OUTPUTS)))
    assert lay.N_OUTPUTS == len(KERNEL_OUTPUTS)


def test_the_trace_slots_match_the_trace_columns():
    blocks = {lay.TRACE_TIME: ("t",), lay.TRACE_POSITION: ("x", "y", "z"),
              lay.TRACE_DESIRED: ("x_d", "y_d", "z_d"), lay.TRACE_ANGLES: ("phi", "theta", "psi"),
              lay.TRACE_DESIRED_ANGLES: ("phi_d", "theta_d", "psi_d"),
              lay.TRACE_THRUSTS: tuple(f"thrust_{i}" for i in range(8))}
    covered = []
    for start, names in blocks.items():
        assert TRACE_COLUMNS[start:start + len(names)] == names
        covered += range(start, start + len(names))
    assert sorted(covered) == list(range(lay.TRACE_SIZE)) and lay.TRACE_SIZE == len(TRACE_COLUMNS)


def test_the_estimator_axes_are_the_vocabularys():
    assert N_AXES == len(ESTIMATED_AXES) == 6 and N_POSITION_AXES == len(POSITION_AXES)
    for a, axis in enumerate(ESTIMATED_AXES):
        value, rate = axis_states(a)
        if axis in POSITION_AXES:
            assert (value, rate) == (lay.MEASURED_POSITION + a, lay.MEASURED_VELOCITY + a)
        else:
            i = ATTITUDE_AXES.index(axis)
            assert (value, rate) == (lay.MEASURED_ANGLES + i, lay.MEASURED_RATES + i)
    assert (EST, COV, INPUT, SIZE) == (0, 12, 30, 36)  # the filter state's parts, unchanged


def test_the_trajectory_codes_are_named():
    assert (CIRCLE, HOVER, DESCENT) == (TRAJECTORY_KINDS["circle"], TRAJECTORY_KINDS["hover"],
                                        TRAJECTORY_KINDS["descent"])


def test_a_prepared_descent_fills_its_trajectory_slots_and_its_rows_follow_the_air():
    from pipeline.sim.flight import prepare, timing

    p = RunParams(trajectory="descent", start_m=(5.0, -3.0, 25.0), approach_s=30.0, terminal_altitude_m=4.0,
                  touchdown_speed_m_s=0.5, leg_height_m=1.0)
    row = prepare(p, timing(p, 0.0))["trajectory_params"]
    assert row.shape == (len(lay.TRAJECTORY_PARAMS),)
    assert row[lay.START:lay.START + 3].tolist() == [5.0, -3.0, 25.0]
    assert [row[lay.APPROACH], row[lay.TERMINAL_ALTITUDE], row[lay.TOUCHDOWN_SPEED], row[lay.LEG_HEIGHT]] == [
        30.0, 4.0, 0.5, 1.0]
    blocks = [ln.DESCENT, ln.APPROACH, ln.TERMINAL, ln.SINK, ln.LEG, ln.TD_X, ln.TD_R]
    assert blocks == sorted(blocks) and ln.DESCENT == ln.DRAG + 1 and ln.APPROACH == ln.DESCENT + 12
    assert ln.ROWS == ln.TD_R + 1


def test_a_runs_result_by_name_is_the_kernels_slots():
    from pipeline.sim.flight import fly_prepared, prepare, result, timing
    from pipeline.sim.kernel import fly

    runs = [RunParams(duration_s=2.0, seed=3, sensor_snr_db=60.0),
            RunParams(duration_s=2.0, seed=4, tilt_limit_deg=1.0)]  # the second diverges
    t = timing(runs[0], 20.0)
    lanes = [prepare(p, t) for p in runs]
    batch = lay.Batch(**{f: np.ascontiguousarray(np.array([g[f] for g in lanes])) for f in lay.Batch._fields})
    trace = np.empty((2, -(-t.n_steps // t.steps_per_trace), lay.TRACE_SIZE))
    rngs = tuple(np.random.default_rng(0) for _ in range(ln.W))
    outputs, n_trace = fly(t, batch, trace, rngs)
    assert outputs.shape == (2, lay.N_OUTPUTS)
    flown = fly_prepared(t, [prepare(p, t) for p in runs])
    for i, r in enumerate(flown):
        np.testing.assert_equal(r.metrics, result(outputs[i], None).metrics)  # NaN equal to NaN
        for name, value in r.metrics.items():
            np.testing.assert_equal(value, outputs[i, KERNEL_OUTPUTS.index(name)])
        assert r.metrics["t_end_s"] == outputs[i, lay.T_END_S]
        assert "status_code" not in r.metrics
        np.testing.assert_array_equal(r.trace["t"], trace[i, :n_trace[i], lay.TRACE_TIME])
        np.testing.assert_array_equal(r.trace["thrust_7"], trace[i, :n_trace[i], lay.TRACE_THRUSTS + 7])
    assert flown[0].status == "ok" and outputs[0, lay.STATUS_CODE] == 0.0
    assert flown[1].status == "diverged" and flown[1].cause == "tilt limit exceeded"
    assert outputs[1, lay.T_END_S] < 2.0


def test_lane_metrics_writes_each_metric_into_its_named_slot():
    """Distinct running sums in a batch table give each output its own value, in its slot."""
    import math

    from pipeline.sim.metrics import lane_metrics

    A = np.zeros(ln.ROWS * ln.W)
    l = 3
    for row, value in ((ln.SQ_X, 4.0), (ln.SQ_Y, 8.0), (ln.SQ_Z, 12.0), (ln.MIN_COS_TILT, 0.5),
                       (ln.FUEL, 60.0), (ln.MAX_ERROR2, 9.0), (ln.LAST_ERROR2, 16.0), (ln.STATUS, 2.0),
                       (ln.STEPS, 4.0)):
        A[row * ln.W + l] = value
    out = lane_metrics(A, l, 0.5, 10, 3, 20.0, 0.25)
    expected = {"mse_x": 1.0, "mse_y": 2.0, "mse_z": 3.0, "max_tilt_deg": 60.0, "sat_frac": 0.3, "fuel_kg": 3.0,
                "max_err_m": 3.0, "final_err_m": 4.0, "osc_tilt_deg": 0.25, "status_code": 2.0, "t_end_s": 2.0}
    assert set(expected) | set(TOUCHDOWN_METRICS) == set(KERNEL_OUTPUTS)
    for name, value in expected.items():
        assert math.isclose(out[KERNEL_OUTPUTS.index(name)], value, rel_tol=1e-12), name
    assert all(math.isnan(out[KERNEL_OUTPUTS.index(m)]) for m in TOUCHDOWN_METRICS)  # it did not touch down


def test_lane_metrics_writes_each_touchdown_metric_into_its_named_slot():
    """A lane that touched down: its kept state at contact gives each touchdown metric its slot."""
    import math

    from pipeline.sim.codes import TOUCHED
    from pipeline.sim.metrics import lane_metrics

    A = np.zeros(ln.ROWS * ln.W)
    l = 5
    for row, value in ((ln.STATUS, float(TOUCHED)), (ln.STEPS, 6.0), (ln.MIN_COS_TILT, 1.0), (ln.TD_X, 3.0),
                       (ln.TD_Y, -4.0), (ln.TD_VX, 0.6), (ln.TD_VY, 0.8), (ln.TD_VZ, -0.7), (ln.TD_COS_TILT, 0.5),
                       (ln.TD_P, math.radians(2.0)), (ln.TD_Q, math.radians(3.0)), (ln.TD_R, math.radians(6.0))):
        A[row * ln.W + l] = value
    out = lane_metrics(A, l, 0.5, 10, 3, 20.0, 0.25)
    expected = {"td_time_s": 3.0, "td_vz_m_s": 0.7, "td_vh_m_s": 1.0, "td_tilt_deg": 60.0, "td_rate_deg_s": 7.0,
                "td_x_m": 3.0, "td_y_m": -4.0, "td_miss_m": 5.0}
    assert set(expected) == set(TOUCHDOWN_METRICS)
    for name, value in expected.items():
        assert math.isclose(out[KERNEL_OUTPUTS.index(name)], value, rel_tol=1e-12), name


def test_the_reference_slots_are_three_vectors_then_yaw():
    slots = [lay.DESIRED_POSITION, lay.DESIRED_VELOCITY, lay.DESIRED_ACCELERATION]
    covered = sorted(s + k for s in slots for k in range(3)) + [lay.DESIRED_YAW]
    assert covered == list(range(lay.REFERENCE_SIZE))
