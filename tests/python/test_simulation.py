"""Reference motions, the plant and the closed-loop brake (modalbrake.sim.reference, modalbrake.sim.simulation).

Stated bounds checked here (measured values in docs/reproduce.md): RK4 with 4 sub-steps
per 1 ms agrees with 16 sub-steps to 1e-9; in closed loop the simulated rest time is
within 0.5 ms of the predicted one, the end-effector path within 0.1 mm of the
prediction and the rest positions within 1e-5 rad.
"""

import numpy as np
import pinocchio as pin
import pytest

import modalbrake as mb
from modalbrake.errors import InvalidInputError
from modalbrake.sim.reference import TrapezoidalMotion, paper_motions
from modalbrake.sim.simulation import Plant, simulate

REST_TIME_BOUND = 5e-4      # [s]
EE_PATH_BOUND = 1e-4        # [m]
FINAL_Q_BOUND = 1e-5        # [rad]
CLOSED_LOOP_SLACK = 5e-3    # relative excess of a limit the feedback may add to a plan at that limit


def planner_brake(method):
    return lambda robot, state: mb.BrakePlanner(robot.limits, method).plan(state)


def cruise_trigger(motion):
    t0, t1 = motion.phase_interval("cruise")
    return 0.5 * (t0 + t1)


# -- reference motions ---------------------------------------------------------------------------


@pytest.mark.parametrize("ramp", [0.0, 0.05])
def test_trapezoid_is_consistent_and_ends_at_q_end(ramp):
    m = TrapezoidalMotion(q_start=[0.1, -0.2], dq_cruise=[1.0, -0.5], t_acc=0.3, t_cruise=0.2, t_dec=0.4,
                          t_ramp=ramp, t_start=0.1)
    h = 1e-6
    for t in np.linspace(0.0, m.t_end + 0.2, 97):
        q, dq, ddq = m.sample(t)
        q_p, dq_p, _ = m.sample(t + h)
        q_m, dq_m, _ = m.sample(t - h)
        np.testing.assert_allclose((q_p - q_m) / (2 * h), dq, atol=1e-6)
        if ramp > 0:  # the acceleration is continuous only with ramps
            np.testing.assert_allclose((dq_p - dq_m) / (2 * h), ddq, atol=1e-4)
    for phase, expected in (("acc", m.ddq_plateau[0]), ("cruise", 0.0), ("dec", m.ddq_plateau[1])):
        t0, t1 = m.phase_interval(phase)
        np.testing.assert_allclose(m.sample(0.5 * (t0 + t1))[2], expected, atol=1e-12)
        assert m.phase_at(0.5 * (t0 + t1)) == phase
    np.testing.assert_allclose(m.sample(m.phase_interval("cruise")[0] + 1e-9)[1], m.dq_cruise, atol=1e-6)
    end = m.sample(m.t_end + 1.0)
    np.testing.assert_allclose(end[0], m.q_end, atol=1e-12)
    np.testing.assert_array_equal(end[1], 0.0)
    np.testing.assert_allclose(m.sample(m.t_end - 1e-9)[0], m.q_end, atol=1e-9)


def test_trapezoid_refuses_bad_parameters_naming_them():
    with pytest.raises(InvalidInputError, match="t_ramp = 0.3 must be <= 0.15"):
        TrapezoidalMotion(q_start=[0.0], dq_cruise=[1.0], t_acc=0.3, t_cruise=0.1, t_dec=0.5, t_ramp=0.3)
    with pytest.raises(InvalidInputError, match="t_acc = 0 must be finite and > 0"):
        TrapezoidalMotion(q_start=[0.0], dq_cruise=[1.0], t_acc=0.0, t_cruise=0.1, t_dec=0.5)
    with pytest.raises(InvalidInputError, match="dq_cruise has size 2, expected 1"):
        TrapezoidalMotion(q_start=[0.0], dq_cruise=[1.0, 2.0], t_acc=0.3, t_cruise=0.1, t_dec=0.5)
    with pytest.raises(InvalidInputError, match=r"q_start\[1\] = nan must be finite"):
        TrapezoidalMotion(q_start=[0.0, np.nan], dq_cruise=[1.0, 2.0], t_acc=0.3, t_cruise=0.1, t_dec=0.5)


def test_paper_motions_stay_inside_the_limits(panda3):
    lim = panda3.limits
    speeds = []
    for m in paper_motions(panda3):
        q, dq, ddq = m.sample_many(np.linspace(0.0, m.t_end, 600))
        assert np.all(q > lim.q_min) and np.all(q < lim.q_max)
        assert np.all(np.abs(dq) <= lim.dq_max) and np.all(np.abs(ddq) <= lim.ddq_max)
        assert np.all(m.jerk_peak <= lim.dddq_max)
        speeds.append(np.max(np.abs(dq) / lim.dq_max))
    assert speeds[0] == pytest.approx(0.5) and speeds[1] >= 0.99  # intermediate, and at the limit


# -- plant ---------------------------------------------------------------------------------------


def test_plant_conserves_energy_and_converges_with_substeps(panda3):
    """Unactuated (tau = 0) the arm swings under gravity: mechanical energy is constant."""
    q0, dq0 = panda3.neutral() + np.array([0.2, 0.3, 0.1]), np.array([0.5, -1.0, 1.5])
    tau = np.zeros(3)

    def energy(q, dq):
        model, data = panda3.model, panda3.model.createData()
        return pin.computeKineticEnergy(model, data, q, dq) + pin.computePotentialEnergy(model, data, q)

    runs = {}
    for substeps in (4, 16):
        plant, q, dq = Plant(panda3, substeps), q0.copy(), dq0.copy()
        for _ in range(300):  # 0.3 s at 1 ms
            q, dq = plant.step(q, dq, tau, 1e-3)
        runs[substeps] = (q, dq)
    assert abs(energy(*runs[4]) - energy(q0, dq0)) < 1e-7 * abs(energy(q0, dq0))
    np.testing.assert_allclose(runs[4][0], runs[16][0], atol=1e-9)
    np.testing.assert_allclose(runs[4][1], runs[16][1], atol=1e-9)
    assert np.abs(runs[4][0] - q0).max() > 0.1  # it did move
    np.testing.assert_allclose(Plant(panda3).acceleration(q0, dq0, tau),
                               np.linalg.solve(panda3.mass_matrix(q0), -panda3.nonlinear_effects(q0, dq0)),
                               atol=1e-10)


# -- closed loop ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cruise_runs(panda3):
    motion = paper_motions(panda3)[0]
    return {m: simulate(panda3, motion, planner_brake(m), cruise_trigger(motion)) for m in mb.METHODS}


@pytest.mark.parametrize("method", mb.METHODS)
def test_closed_loop_brake_reaches_rest_as_predicted(cruise_runs, panda3, method):
    run = cruise_runs[method]
    m = run.metrics
    assert run.triggered and m.rest_reached
    assert np.abs(run.dq[-1]).max() < m.rest_threshold
    assert abs(m.rest_time_error) < REST_TIME_BOUND
    assert abs(m.braking_time - run.stop.duration) < 5e-3  # the threshold rests a few ms early at most
    assert m.final_q_error < FINAL_Q_BOUND
    assert m.ee_path_deviation < EE_PATH_BOUND and m.ee_final_error < EE_PATH_BOUND
    assert abs(m.path_length_error) < EE_PATH_BOUND
    assert m.ee_path_length >= m.ee_displacement > 0.03
    assert m.tracking_error < 1e-3
    # The state measured at the trigger is the plant's: the plan starts where the robot is.
    k = run.trigger_index
    np.testing.assert_array_equal(run.state.q, run.q[k])
    np.testing.assert_allclose(run.state.ddq, np.linalg.solve(run.state.M, run.tau_trigger - run.state.n),
                               atol=1e-9)
    np.testing.assert_allclose(run.t[k], run.trigger_time)


@pytest.mark.parametrize("method", mb.METHODS)
def test_unflagged_plans_keep_torque_velocity_and_acceleration_limits(cruise_runs, method):
    run = cruise_runs[method]
    m = run.metrics
    assert not run.stop.flags
    assert m.tau_ratio <= 1.0 and m.saturated_cycles == 0 and m.task_saturated_cycles == 0
    # The plan holds ddq_max and dddq_max exactly; in closed loop the PD feedback adds its correction of the
    # ~1e-5 rad discretisation error (Kp = 400: ~0.01 rad/s^2), so a plan at the limit shows up to CLOSED_LOOP_SLACK.
    assert m.dq_ratio <= 1.0 + 1e-6 and m.q_excess == 0.0
    assert m.ddq_ratio <= 1.0 + CLOSED_LOOP_SLACK and m.jerk_ratio <= 1.0 + CLOSED_LOOP_SLACK
    # The torque-rate ratio is measured, not assumed: it includes the step at the trigger.
    assert m.dtau_ratio > 0.5
    k = run.trigger_index
    assert np.abs(run.tau_J[k] - run.tau_J[k - 1]).max() / run.dt <= m.dtau_ratio * 1000.0 + 1e-9


def test_saturation_is_counted_not_hidden():
    """Weak motors (a third of the torque) under a plan made for the nominal limits: clipped, counted."""
    from modalbrake.robot import PANDA_READY
    from modalbrake.urdf_source import example_robot_data_file

    q_locked = np.zeros(9)
    q_locked[:7] = PANDA_READY
    weak = mb.Robot.from_urdf(example_robot_data_file("panda_description/urdf/panda.urdf"),
                              limits=mb.Limits.panda().scaled(tau_max=0.35, tau_min=0.35), moving_joints=[1, 2, 4],
                              locked_configuration=q_locked, ee_frame="panda_hand_tcp")
    nominal = mb.BrakePlanner(mb.Limits.panda().subset([0, 1, 3]), "optimized")
    motion = paper_motions(weak)[1]
    run = simulate(weak, motion, lambda r, s: nominal.plan(s), cruise_trigger(motion))
    m = run.metrics
    assert m.saturated_cycles > 0 and m.saturated_samples >= m.saturated_cycles
    assert m.tau_ratio > 1.0
    lim = weak.limits
    assert np.all(run.tau_J <= lim.tau_max + 1e-12) and np.all(run.tau_J >= lim.tau_min - 1e-12)
    assert np.any(run.tau_command > lim.tau_max) or np.any(run.tau_command < lim.tau_min)


def test_callable_trigger_and_a_trigger_that_never_fires(panda3):
    motion = paper_motions(panda3)[0]
    threshold = motion.q_start[0] + 0.3
    run = simulate(panda3, motion, planner_brake("conservative"), lambda t, q, dq, ddq: q[0] >= threshold)
    assert run.triggered
    assert run.q[run.trigger_index, 0] >= threshold > run.q[run.trigger_index - 1, 0]
    never = simulate(panda3, motion, planner_brake("conservative"), lambda t, q, dq, ddq: False, t_max=0.2)
    assert not never.triggered and never.metrics is None and never.stop is None
    assert never.t[-1] == pytest.approx(0.2)


def test_mean_hold_follows_the_plan_closer_than_sampling(panda3):
    motion = paper_motions(panda3)[1]
    t = cruise_trigger(motion)
    mean = simulate(panda3, motion, planner_brake("optimized"), t, hold="mean").metrics
    sample = simulate(panda3, motion, planner_brake("optimized"), t, hold="sample").metrics
    assert abs(mean.rest_time_error) < abs(sample.rest_time_error)
    assert mean.ee_path_deviation < sample.ee_path_deviation


def test_simulate_refuses_bad_options(panda3):
    motion = paper_motions(panda3)[0]
    with pytest.raises(InvalidInputError, match=r"dt = 0 must be finite and > 0 \[s\]"):
        simulate(panda3, motion, planner_brake("conservative"), 0.5, dt=0.0)
    with pytest.raises(ValueError, match="hold must be 'mean' or 'sample'"):
        simulate(panda3, motion, planner_brake("conservative"), 0.5, hold="linear")
    with pytest.raises(InvalidInputError, match="substeps = 0 must be >= 1"):
        simulate(panda3, motion, planner_brake("conservative"), 0.5, substeps=0)
    with pytest.raises(InvalidInputError, match="rest_threshold = -1 must be finite and > 0"):
        simulate(panda3, motion, planner_brake("conservative"), 0.5, rest_threshold=-1.0)


def test_direct_with_the_model_keeps_the_torque_rate_in_closed_loop(panda3):
    """robot.plan(planner, state) for "direct" (mass matrices along the stop, the rate of n reserved):
    the applied torque's rate stays within dtau_max on the real, changing M(q), at every setting
    of motion 2 (the fast one); with M frozen it does not (the paper's Assumption 1)."""
    motion = paper_motions(panda3)[1]
    planner = mb.BrakePlanner(panda3.limits, "direct")
    frozen_worst = 0.0
    for phase in ("acc", "cruise", "dec"):
        t0, t1 = motion.phase_interval(phase)
        run = simulate(panda3, motion, lambda r, s: r.plan(planner, s), 0.5 * (t0 + t1))
        assert run.metrics.rest_reached and not run.stop.flags
        assert run.metrics.dtau_ratio <= 1.0, f"{phase}: {run.metrics.dtau_ratio}"
        assert run.metrics.tau_ratio <= 1.0 and run.metrics.jerk_ratio <= 1.0
        assert run.metrics.ddq_ratio <= 1.0 + CLOSED_LOOP_SLACK
        frozen = simulate(panda3, motion, lambda r, s: planner.plan(s), 0.5 * (t0 + t1))
        frozen_worst = max(frozen_worst, frozen.metrics.dtau_ratio)
    assert frozen_worst > 1.0  # what the model fixes is real


def test_position_limit_split_stops_inside_in_closed_loop(cruise_runs, panda3):
    """Motion 1 braked at cruise with joint 1's upper limit at 90 % of its travel in the unsplit
    direct stop: the split stop (direct_stop.hpp) keeps it inside on the real, changing dynamics
    within the feedback's ~1e-5 rad, and every other limit as the unsplit stop does."""
    import dataclasses

    from modalbrake.robot import PANDA_READY
    from modalbrake.urdf_source import example_robot_data_file

    unsplit = cruise_runs["direct"]
    q0, rest = unsplit.state.q[0], unsplit.stop.stop_positions[0]
    assert rest > q0  # joint 1 moves up at cruise
    limits = dataclasses.replace(panda3.limits, q_max=np.where(np.arange(3) == 0, q0 + 0.9 * (rest - q0),
                                                                panda3.limits.q_max))
    q_locked = np.zeros(9)
    q_locked[:7] = PANDA_READY
    tight = mb.Robot.from_urdf(example_robot_data_file("panda_description/urdf/panda.urdf"), limits=limits,
                               moving_joints=[1, 2, 4], locked_configuration=q_locked, ee_frame="panda_hand_tcp")
    motion = paper_motions(panda3)[0]
    run = simulate(tight, motion, planner_brake("direct"), cruise_trigger(motion))
    m = run.metrics
    assert run.stop.core.groups == 2 and not run.stop.flags
    assert run.stop.stop_positions[0] <= limits.q_max[0]
    assert m.rest_reached and m.q_excess < FINAL_Q_BOUND
    assert m.tau_ratio <= 1.0 and m.saturated_cycles == 0
    assert m.dtau_ratio <= 1.0 + CLOSED_LOOP_SLACK, m.dtau_ratio
    assert m.ddq_ratio <= 1.0 + CLOSED_LOOP_SLACK and m.dq_ratio <= 1.0 + 1e-6
    print(f"split: share {run.stop.core.share:.3f}, T {run.stop.duration:.4f} s (unsplit {unsplit.stop.duration:.4f}), "
          f"q_excess {m.q_excess:.2e} rad, dtau ratio {m.dtau_ratio:.3f}")
