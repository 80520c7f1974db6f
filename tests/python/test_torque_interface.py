"""The torque interface: which torque the limits bound and whose rate. Robot.plan's
joint-space stops keep the bounded torque within [tau_min, tau_max] with n along the
stop, and the rate of the rate-limited torque within dtau_max, on a 5 kHz grid with the
model: the actuator torque M ddq + n, Franka's command without gravity M ddq + C dq, or
the compensated M ddq."""

import pickle

import numpy as np
import pytest

import modalbrake as mb

GRID = 2e-4  # 5 kHz [s]
#: What the plan promises on the fine grid beyond its knots: the rate is held at model
#: instants with kRateMargin (1e-3 of dtau_max) kept free for M and n between them.
TOLERANCE = 1e-3


def test_the_panda_takes_the_command_without_gravity_and_other_limits_the_actuator_torque():
    assert mb.Limits.panda().torque_interface == "without_gravity"
    assert mb.Limits.panda().core.torque_interface == 1
    ur5 = mb.catalogue.load("ur5")
    assert ur5.limits.torque_interface == "actuator"
    L = mb.Limits.panda("compensated")
    assert L.subset([0, 1, 3]).torque_interface == "compensated"
    assert L.scaled(dq_max=0.5).torque_interface == "compensated"
    assert pickle.loads(pickle.dumps(L)).torque_interface == "compensated"
    assert L.with_torque_interface("actuator").core.torque_interface == 0


def test_an_unknown_torque_interface_is_refused_by_name():
    with pytest.raises(mb.InvalidInputError, match="torque_interface = 'gravity' must be one of") as e:
        mb.Limits.panda("gravity")
    assert e.value.field == "torque_interface"


def _torques(robot, plan):
    """(actuator torque, n, g) of ``plan`` on the 5 kHz grid, rest included."""
    t = np.arange(0.0, plan.duration + GRID, GRID)
    q, dq, ddq = (np.array(x) for x in zip(*(plan.sample(x)[:3] for x in t)))
    tau = np.array([robot.inverse_dynamics(*s) for s in zip(q, dq, ddq)])
    n = np.array([robot.nonlinear_effects(a, b) for a, b in zip(q, dq)])
    g = np.array([robot.gravity(a) for a in q])
    return tau, n, g


def _ratios(robot, plan):
    """Largest ratio of the bounded torque and of the rate-limited torque's rate to their limits."""
    L = robot.limits
    tau, n, g = _torques(robot, plan)
    bounded = L.bounded_torque(tau, n)
    tau_ratio = np.maximum(bounded / L.tau_max, bounded / L.tau_min).max()
    rate = np.diff(L.rate_limited_torque(tau, n, g), axis=0) / GRID
    return float(tau_ratio), float((np.abs(rate) / L.dtau_max).max())


def _states(robot, rng, count):
    """Near the ready pose, 30-95 % of the speed limits along a random direction."""
    L = robot.limits
    for _ in range(count):
        q = np.clip(robot.neutral() + rng.uniform(-0.6, 0.6, robot.dofs), L.q_min + 0.2, L.q_max - 0.2)
        direction = rng.uniform(-1, 1, robot.dofs)
        dq = rng.uniform(0.3, 0.95) * direction / np.abs(direction / L.dq_max).max()
        yield robot.state(q, dq, np.zeros(robot.dofs))


@pytest.mark.parametrize("interface", ["without_gravity", "actuator", "compensated"])
@pytest.mark.parametrize("method", ["critical", "direct"])
def test_the_loaded_panda_keeps_its_interfaces_torque_and_rate_on_a_fine_grid(interface, method, rng):
    """Joints 1, 2, 4 with the rated 3 kg: gravity on joint 2 takes most of its 87 Nm and
    grows along the stop, so n frozen at the trigger would break the torque bound."""
    robot = mb.Robot.panda(moving_joints=[1, 2, 4], payload=mb.Payload(3.0))
    robot = robot.with_limits(robot.limits.with_torque_interface(interface))
    planner = mb.BrakePlanner(robot.limits, method)
    worst = (0.0, 0.0)
    for state in _states(robot, rng, 12):
        plan = robot.plan(planner, state)
        if plan.flags:
            continue
        tau_ratio, rate_ratio = _ratios(robot, plan)
        worst = (max(worst[0], tau_ratio), max(worst[1], rate_ratio))
    assert worst[0] <= 1 + TOLERANCE, f"{method}, {interface}: torque {worst[0]:.5f} of its bound"
    if method == "critical":  # the direct stop rates the trigger's n everywhere (model_pass.hpp)
        assert worst[1] <= 1 + TOLERANCE, f"{method}, {interface}: torque rate {worst[1]:.5f} of dtau_max"
    if interface != "compensated":  # gravity is in the bounded torque: near the bound
        assert worst[0] > 0.5, "the states must load the torque bound for the test to see it"


def test_rating_the_command_without_gravity_changes_the_stop(rng):
    """The rate of gravity is not the Panda's to keep: the stops differ where it matters."""
    robot = mb.Robot.panda(moving_joints=[1, 2, 4], payload=mb.Payload(3.0))
    actuator = robot.with_limits(robot.limits.with_torque_interface("actuator"))
    planners = {r: mb.BrakePlanner(r.limits, "critical") for r in (robot, actuator)}
    durations = [[r.plan(planners[r], s).duration for r in (robot, actuator)] for s in _states(robot, rng, 8)]
    assert any(abs(a - b) > 1e-6 * b for a, b in durations)


def test_a_stop_beyond_the_rate_limit_with_the_model_says_so():
    """7 joints at their velocity limit, accelerating along it: the hardest states for the
    model passes (the rate of n peaks between the instants they hold it at). A stop whose
    rated torque rate, with the model, goes more than 0.1 % beyond dtau_max carries
    model_limit_exceeded, and one that carries it does go beyond dtau_max. The seed is
    fixed: its 150 states hold a few such stops."""
    rng = np.random.default_rng(3)
    robot = mb.Robot.panda().with_limits(mb.Limits.panda("actuator"))
    L = robot.limits
    planner = mb.BrakePlanner(L, "critical")
    flagged = 0
    for _ in range(150):
        q = np.clip(robot.neutral() + rng.uniform(-0.5, 0.5, robot.dofs), L.q_min + 0.2, L.q_max - 0.2)
        sign = rng.choice([-1.0, 1.0], robot.dofs)
        state = robot.state(q, sign * L.dq_max, sign * rng.uniform(0.5, 1.0, robot.dofs) * L.ddq_max)
        plan = robot.plan(planner, state)
        knots = np.asarray(plan.core.knot_times)
        t = np.clip(np.concatenate([np.linspace(0.0, plan.duration, 401), knots + 1e-9, knots - 1e-9]), 0.0,
                    plan.duration)
        s = plan.sample_many(t)
        rate = max(np.max(np.abs(robot.torque_rate(*x)) / L.dtau_max) for x in zip(s.q, s.dq, s.ddq, s.dddq))
        assert "velocity_limit_exceeded" in plan.flags
        if "model_limit_exceeded" in plan.flags:
            flagged += 1
            assert rate > 1.0, f"flagged, but the rate is {rate:.5f} of dtau_max"
        else:
            assert rate <= 1.001, f"rate {rate:.5f} of dtau_max, not flagged"
    assert 0 < flagged < 15  # the family has such stops; the flag marks those few, not the family


@pytest.mark.parametrize("robot_name, joints, index, method", [
    ("panda", (1, 2, 4), 40, "critical"), ("panda", (1, 2, 4), 40, "direct"), ("xarm7", None, 25, "direct"),
    ("xarm7", None, 25, "critical")])
def test_a_stop_whose_torque_peaks_between_the_model_instants_says_so(robot_name, joints, index, method):
    """With 3 kg, states of the attainment benchmark's seeded sequence (bench/attainment.py)
    whose stop brakes along a long plateau: gravity peaks between the instants where the
    model pass holds the torque bound (the xArm 7 ends where gravity alone is beyond it).
    The check inside long segments flags them; `critical` on the xArm 7 gives way to a
    direct stop whose 2.6 s plateau swings joint 2 through 2.8 rad, past its peak of gravity
    at 0.43 s, between the plateau's first two points of five (more where a segment
    travels far)."""
    from bench.attainment_settings import admitted_states, setting

    robot = setting(robot_name, joints, 3.0, index + 1).build()
    states, indices = admitted_states(robot, index + 1, seed=0, ddq_mode="along")
    plan = robot.plan(mb.BrakePlanner(robot.limits, method), states[indices.index(index)])
    tau_ratio, _ = _ratios(robot, plan)
    assert tau_ratio > 1 + TOLERANCE, "the state must take the torque beyond its bound for the test to see it"
    assert "model_limit_exceeded" in plan.flags


@pytest.mark.parametrize("robot_name, joints, index, method", [
    ("panda", (1, 2, 4), 22, "direct"), ("panda", (1, 2, 4), 22, "critical"), ("panda", None, 13, "critical"),
    ("xarm7", None, 61, "critical"), ("xarm7", None, 33, "critical")])
def test_a_direct_stop_holds_the_torque_peak_its_check_finds(robot_name, joints, index, method):
    """With 3 kg, states of the attainment benchmark's seeded sequence whose direct stop
    with the model passes a torque bound between its instants (gravity peaks along its
    plateau; through `critical`, the stop it gives way to): planned again with the model at
    the peak the check found as one more instant, it keeps the torque and its rate within
    their limits on the fine grid, unflagged. The xArm 7's #33 is a pair of critical
    stops that take turns, each beyond its limits at its knots."""
    from bench.attainment_settings import admitted_states, setting

    robot = setting(robot_name, joints, 3.0, index + 1).build()
    states, indices = admitted_states(robot, index + 1, seed=0, ddq_mode="along")
    plan = robot.plan(mb.BrakePlanner(robot.limits, method), states[indices.index(index)])
    if method == "critical":
        assert not plan.core.critical  # the direct stop it gave way to
    assert "model_limit_exceeded" not in plan.flags
    tau_ratio, rate_ratio = _ratios(robot, plan)
    assert max(tau_ratio, rate_ratio) <= 1 + TOLERANCE, (tau_ratio, rate_ratio)


def test_an_unsettled_pair_that_gives_way_to_the_direct_stop_checks_it_once():
    """The loaded xArm 7's #33: its critical passes alternate between two plans, neither
    within its limits at its knots, and the direct stop with the model (its torque peaks
    held) is kept, unflagged. That stop's own check is its last: the critical stop's model
    evaluations are those of the direct stop planned alone plus the trigger, the four
    passes' instants and the pair's knots, no second check of it (at least its knots and
    the points inside its plateau)."""
    from bench.attainment_settings import admitted_states, setting

    robot = setting("xarm7", None, 3.0, 34).build()
    states, indices = admitted_states(robot, 34, seed=0, ddq_mode="along")
    state = states[indices.index(33)]
    critical = robot.plan(mb.BrakePlanner(robot.limits, "critical"), state)
    assert not critical.core.critical and not critical.flags
    critical_evaluations = robot._model_pass.model_evaluations
    direct = robot.plan(mb.BrakePlanner(robot.limits, "direct"), state)
    assert direct.duration == critical.duration  # the same stop
    passes, most_knots = 4, 8  # ModelPass: the first and kMaxSettlingPasses; KnotPlan::kMaxKnots
    pair = critical_evaluations - robot._model_pass.model_evaluations - 1 - 4 * passes
    assert 0 < pair <= 2 * most_knots


def test_a_critical_stop_a_little_beyond_its_rate_limit_is_backed_off():
    """The UR10 (actuator torque) in a state of the attainment benchmark's seeded sequence
    (#38, no payload) whose critical stop with the model goes 0.27 % beyond its limits
    between its instants: planned once more with that excess kept free of the torque
    rate, it stays critical, within 5 % of the stop with M frozen and within its limits
    on the fine grid (the direct stop it gave way to takes 24 % longer)."""
    from bench.attainment_settings import admitted_states, setting

    robot = setting("ur10", None, 0.0, 39).build()
    states, indices = admitted_states(robot, 39, seed=0, ddq_mode="along")
    state = states[indices.index(38)]
    planner = mb.BrakePlanner(robot.limits, "critical")
    plan = robot.plan(planner, state)
    assert plan.core.critical and not plan.flags
    assert plan.duration <= 1.05 * planner.plan(state).duration
    tau_ratio, rate_ratio = _ratios(robot, plan)
    assert max(tau_ratio, rate_ratio) <= 1 + TOLERANCE, (tau_ratio, rate_ratio)


@pytest.mark.parametrize("interface", ["without_gravity", "actuator", "compensated"])
def test_the_rated_torque_rate_is_the_time_derivative_of_the_rated_torque(interface, rng):
    """torque_rate and rate_of_n against a central difference of rate_limited_torque along a
    cubic motion of the loaded 7-joint Panda: gravity's share is what the interfaces differ by."""
    robot = mb.Robot.panda(payload=mb.Payload(3.0))
    robot = robot.with_limits(robot.limits.with_torque_interface(interface))
    q0, dq, ddq, dddq = (robot.neutral() + rng.uniform(-0.5, 0.5, 7), rng.uniform(-1.5, 1.5, 7),
                         rng.uniform(-5, 5, 7), rng.uniform(-100, 100, 7))

    def rated(t):
        q, v, a = q0 + dq * t + ddq * t**2 / 2 + dddq * t**3 / 6, dq + ddq * t + dddq * t**2 / 2, ddq + dddq * t
        return robot.limits.rate_limited_torque(robot.inverse_dynamics(q, v, a), robot.nonlinear_effects(q, v),
                                                robot.gravity(q))

    h = 1e-6
    expected = (rated(h) - rated(-h)) / (2 * h)
    np.testing.assert_allclose(robot.torque_rate(q0, dq, ddq, dddq), expected, rtol=1e-5, atol=1e-4)
    shift, slope = robot.rate_of_n(q0, dq)
    M_rate = robot.mass_matrix(q0) @ dddq + robot.mass_matrix_dot(q0, dq) @ ddq
    np.testing.assert_allclose(M_rate + shift + slope @ ddq, expected, rtol=1e-5, atol=1e-4)
    if interface == "compensated":
        assert not shift.any() and not slope.any()
    else:  # n moves with the speed: its rate is there
        assert np.abs(shift).max() > 1.0
