"""The one policy for states beyond the limits (modalbrake/start_state.py), in the API and
every command that takes a state: a state that is not one is refused (one line, exit 2,
before any work); a state beyond a limit is planned, flagged and warned about."""

import dataclasses
import json
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import modalbrake as mb
from modalbrake.commands.optimal import UNSOLVABLE
from modalbrake.start_state import START_FLAGS, admit, excesses, torque_inside, warnings

ROBOT = mb.Robot.panda(moving_joints=[1, 2, 4])
LIMITS = ROBOT.limits


def test_excesses_name_the_users_joint_the_value_and_the_bound():
    q = ROBOT.neutral().copy()
    q[2] = 0.0  # joint 4 of the Panda: q_max = -0.0698 rad
    dq = np.array([0.0, -3.0, 0.0])  # joint 2: 3 > 2.175 rad/s
    ddq = np.array([100.0, 0.0, 0.0])  # joint 1: 100 > 15 rad/s^2
    found = excesses(LIMITS, q, dq, ddq, joints=ROBOT.moving_joints)
    assert [(e.quantity, e.joint, e.value, e.bound) for e in found] == [
        ("q", 4, 0.0, LIMITS.q_max[2]), ("dq", 2, 3.0, LIMITS.dq_max[1]), ("ddq", 1, 100.0, LIMITS.ddq_max[0])]
    lines = warnings(found)
    assert len(lines) == 3
    assert lines[2] == ("start above the acceleration limit (joint 1: ddq = 100 > 15 rad/s^2): "
                        "the stop is the safest the planner has")
    assert "joint 4: q = 0 > -0.0698 rad" in lines[0] and "joint 2: dq = 3 > 2.175 rad/s" in lines[1]


def test_a_state_within_the_limits_has_no_excess():
    assert excesses(LIMITS, ROBOT.neutral(), 0.99 * LIMITS.dq_max, 0.99 * LIMITS.ddq_max) == []


@pytest.mark.parametrize("name, joint, value, bound", [("q", 2, 1e3 + 1, 1e3), ("dq", 0, -2e3, 1e3),
                                                       ("ddq", 1, 1e6, 1e5)])
def test_beyond_the_cores_range_is_refused_naming_joint_value_and_bound(name, joint, value, bound):
    state = dict(q=np.zeros(3), dq=np.zeros(3), ddq=np.zeros(3))
    state[name][joint] = value
    with pytest.raises(mb.InvalidInputError) as info:
        admit(state["q"], state["dq"], state["ddq"], 3, joints=(1, 2, 4))
    e = info.value
    assert (e.field, e.index, e.value, e.bound, e.code) == (name, joint, value, bound, mb.Result.ErrorOutOfRange.value)
    assert f"{name} of joint {(1, 2, 4)[joint]} = {value:g}" in str(e) and f"<= {bound:g}" in str(e)


@pytest.mark.parametrize("n, code", [([0.0, 2e6, 0.0], mb.Result.ErrorOutOfRange), ([0.0, np.nan, 0.0],
                                     mb.Result.ErrorNotFinite), ([0.0, 0.0], mb.Result.ErrorWrongSize)],
                         ids=["huge", "nan", "size"])
def test_an_n_that_is_not_a_torque_is_refused_not_taken_inside(n, code):
    state = ROBOT.state(ROBOT.neutral(), 0.5 * LIMITS.dq_max)
    bad = mb.BrakeState(q=state.q, dq=state.dq, ddq=state.ddq, M=state.M, Mdot=state.Mdot, n=n)
    for method in ("optimized", "critical"):
        with pytest.raises(mb.InvalidInputError) as info:
            mb.BrakePlanner(LIMITS, method).plan(bad)
        assert (info.value.field, info.value.code) == ("n", code.value)


def trigger_torque_beyond_joint_2(torque_interface: str):
    """(limits, state): joint 2's torque M ddq + n at the trigger (M ddq for "compensated")
    beyond a torque limit set between it and n, every other quantity within its limits."""
    q, dq = ROBOT.neutral(), 0.3 * LIMITS.dq_max
    ddq = np.array([0.0, -0.8 * LIMITS.ddq_max[1], 0.0])  # with gravity on joint 2, which is negative here
    state = ROBOT.state(q, dq, ddq)
    limits = LIMITS.with_torque_interface(torque_interface)
    n = state.n if torque_interface != "compensated" else np.zeros(3)
    tau = state.M @ ddq + n
    assert abs(tau[1]) > abs(n[1]) + 1.0
    bound = LIMITS.tau_max.copy()
    bound[1] = 0.5 * (abs(tau[1]) + abs(n[1]))
    return dataclasses.replace(limits, tau_max=bound, tau_min=-bound), state, tau[1], bound[1]


@pytest.mark.parametrize("torque_interface", ["actuator", "without_gravity", "compensated"])
def test_a_trigger_torque_beyond_its_limit_is_flagged_where_n_is_inside(torque_interface):
    limits, state, tau, bound = trigger_torque_beyond_joint_2(torque_interface)
    found = excesses(limits, state.q, state.dq, state.ddq, state.n, joints=ROBOT.moving_joints, M=state.M)
    assert [(e.quantity, e.joint) for e in found] == [("tau", 2)]
    assert found[0].value == pytest.approx(tau) and found[0].bound == pytest.approx(np.copysign(bound, tau))
    assert "joint 2: tau = " in warnings(found)[0]
    assert excesses(limits, state.q, state.dq, state.ddq, state.n) == []  # without M it is not seen
    for method in ("critical", "optimized"):
        planner = mb.BrakePlanner(limits, method)
        for plan in (ROBOT.plan(planner, state), planner.plan(state)):
            assert "start_above_torque_limit" in plan.flags
            assert np.allclose(plan.sample(plan.duration).dq, 0.0, atol=1e-9)


def test_a_trigger_torque_beyond_its_limit_keeps_the_model_pass():
    """Only an n the actuators cannot hold sends robot.plan to the frozen model: a trigger
    torque beyond the limit with n inside is still planned with the model along the stop."""
    limits, state, _, _ = trigger_torque_beyond_joint_2("without_gravity")
    planner = mb.BrakePlanner(limits, "critical")
    with_model, frozen = ROBOT.plan(planner, state), planner.plan(state)
    assert with_model.duration != pytest.approx(frozen.duration, rel=1e-9, abs=0.0)


def test_torque_inside_keeps_n_within_and_moves_n_beyond_inside():
    span = LIMITS.tau_max - LIMITS.tau_min
    n = np.array([10.0, -200.0, 87.0])  # within, below tau_min, on tau_max
    inside = torque_inside(LIMITS, n)
    assert inside[0] == 10.0
    assert inside[1] == pytest.approx(LIMITS.tau_min[1] + 0.1 * span[1])
    assert inside[2] == pytest.approx(LIMITS.tau_max[2] - 0.1 * span[2])


@pytest.mark.parametrize("method", mb.METHODS)
@pytest.mark.parametrize("case", ["acceleration", "position", "velocity_and_torque"])
def test_every_method_plans_a_start_beyond_a_limit_and_flags_it(method, case):
    q, dq, ddq = ROBOT.neutral().copy(), 0.5 * LIMITS.dq_max, np.zeros(3)
    expected = {"acceleration": {"start_above_acceleration_limit"}, "position": {"start_outside_position_limits"},
                "velocity_and_torque": {"start_above_velocity_limit", "start_above_torque_limit"}}[case]
    if case == "acceleration":
        ddq[0] = 100.0
    elif case == "position":
        q[2] = 0.0
    else:
        dq = np.array([30.0, 1.0, 1.0])  # n_2 = -179 Nm, beyond tau_min = -87 Nm: no torque box contains 0
        assert ROBOT.nonlinear_effects(q, dq)[1] < LIMITS.tau_min[1]
        with pytest.raises(mb.TorqueBoundsError):  # what the planners are spared
            mb.modal_limits(ROBOT.mass_matrix(q), LIMITS, "optimized", n=ROBOT.nonlinear_effects(q, dq))
    state = ROBOT.state(q, dq, ddq)
    planner = mb.BrakePlanner(LIMITS, method)
    for plan in (ROBOT.plan(planner, state), planner.plan(state)):
        assert expected <= plan.flags
        assert np.isfinite(plan.duration) and plan.duration > 0
        assert np.allclose(plan.sample(plan.duration).dq, 0.0, atol=1e-9)  # at rest: a stop, not a refusal
        assert np.allclose(plan.sample(0.0).dq, dq)


def test_a_start_within_the_limits_carries_no_start_flag():
    plan = ROBOT.plan(mb.BrakePlanner(LIMITS, "critical"), ROBOT.state(ROBOT.neutral(), 0.5 * LIMITS.dq_max))
    assert not plan.flags & {flag for flag, _ in START_FLAGS.values()}


# --- the commands -------------------------------------------------------------------------

def run(argv: list) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "modalbrake.cli", *argv], capture_output=True, text=True,
                          timeout=300)


#: (case id, argv, the warning's words, the start flag)
BEYOND = [
    ("plan-ddq", ["plan", "--ddq", "100,0,0"],
     "start above the acceleration limit (joint 1: ddq = 100 > 15 rad/s^2)", "start_above_acceleration_limit"),
    ("plan-q", ["plan", "--q", "0,0,0", "--method", "direct"],
     "start outside the position limits (joint 4: q = 0 > -0.0698 rad)", "start_outside_position_limits"),
    ("plan-torque", ["plan", "--dq", "30,1,1", "--method", "critical"],
     "beyond the torque limit (joint 2: n = -179.3 < -87 Nm)", "start_above_torque_limit"),
    ("limits-dq", ["limits", "--dq", "3,0,0"], "start above the velocity limit (joint 1: dq = 3 > 2.175 rad/s)",
     "start_above_velocity_limit"),
    ("optimal-q", ["optimal", "--q", "0,0,0"], "start outside the position limits (joint 4",
     "start_outside_position_limits"),
    ("optimal-ddq", ["optimal", "--ddq", "0,20,0", "--method", "direct", "--intervals", "10"],
     "start above the acceleration limit (joint 2: ddq = 20 > 7.5 rad/s^2)", "start_above_acceleration_limit"),
]

#: (case id, argv, words of the one line)
REFUSED = [
    ("plan-dq-range", ["plan", "--dq", "2000,0,0"], ["dq of joint 1 = 2000", "|dq| <= 1000"]),
    ("plan-size", ["plan", "--dq", "1,1"], ["dq has size 2, expected 3"]),
    ("limits-q-nan", ["limits", "--q", "0,nan,0"], ["q[1] = nan must be finite"]),
    ("optimal-ddq-range", ["optimal", "--ddq", "0,0,1e6"], ["ddq of joint 4 = 1e+06", "|ddq| <= 100000"]),
    ("optimal-q-inf", ["optimal", "--q", "inf,0,0"], ["must be finite"]),
]


@pytest.fixture(scope="module")
def results() -> dict:
    """Every command case, human and JSON output, run in parallel (each a fresh interpreter)."""
    argvs = {}
    for name, argv, _, _ in BEYOND:
        argvs[name], argvs[name + "-json"] = argv, argv + ["--json"]
    argvs.update({name: argv for name, argv, _ in REFUSED})
    with ThreadPoolExecutor(max_workers=4) as pool:
        return dict(zip(argvs, pool.map(run, argvs.values())))


@pytest.mark.parametrize("name, argv, words, flag", BEYOND, ids=[c[0] for c in BEYOND])
def test_a_start_beyond_a_limit_is_planned_flagged_and_warned(results, name, argv, words, flag):
    human, machine = results[name], results[name + "-json"]
    assert human.returncode == 0 and machine.returncode == 0, human.stderr + machine.stderr
    warned = [line for line in human.stdout.splitlines() if line.startswith("warning: ")]
    assert any(words in line and line.endswith("the stop is the safest the planner has") for line in warned), \
        human.stdout
    if argv[0] != "limits":  # the commands that plan have a flags column
        assert flag in human.stdout
    data = json.loads(machine.stdout)
    if isinstance(data, list):  # plan: one row per method, each with its flags and the warnings
        assert data and all(flag in row["flags"] and any(words in w for w in row["warnings"]) for row in data)
    else:
        assert flag in data["start_flags"] and any(words in w for w in data["warnings"])
    if argv[0] == "optimal":
        assert all(flag in m["flags"] for m in data["methods"])
        if flag in UNSOLVABLE:  # no reference exists for this start, so the NLP is never built
            assert "building the NLP" not in human.stderr + machine.stderr and data["success"] is False
        else:  # the NLP widens the bound the start breaks and flags it
            assert flag in data["flags"]


@pytest.mark.parametrize("name, argv, words", REFUSED, ids=[c[0] for c in REFUSED])
def test_a_state_that_is_not_one_is_refused_in_one_line_before_any_work(results, name, argv, words):
    result = results[name]
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert lines[0].startswith(f"modalbrake {argv[0]}: error: ")
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert "building the NLP" not in result.stderr  # refused before the NLP build


def test_plan_plot_writes_a_png_of_the_stops(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "stop.png"
    result = run(["plan", "--ddq", "100,0,0", "--plot", str(out)])
    assert result.returncode == 0, result.stderr
    assert f"wrote {out}" in result.stdout
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    from matplotlib.image import imread

    height, width = imread(str(out)).shape[:2]
    assert height > width > 800  # five rows of panels over three joints: speeds, accelerations, torques, rates, EE


def limits_shown(ax) -> set:
    """The limits an axis of the plan figure shows: its limit lines' values and those it
    names off scale (fit_to_limit)."""
    drawn = {float(line.get_ydata()[0]) for line in ax.lines if line.get_gid() == "limit"}
    named = {float(v) for text in ax.texts for v in re.findall(r"[+-]\d[\d.e+-]*", text.get_text())}
    return drawn | named


def method_line(ax, method: str):
    (line,) = [line for line in ax.lines if line.get_label() == method]
    return np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)


def test_plan_plot_draws_torques_and_rates_on_the_model_against_their_limits_and_the_ee_path(tmp_path, monkeypatch,
                                                                                              capsys):
    """The figure of plan --plot, through the command: per joint the speed, acceleration,
    bounded torque and rate of the rate-limited torque (the Panda's: tau_J and d/dt (tau_J -
    g)) with the model along the stop against their limits, and the EE path from the
    forward kinematics of q0 to that of the rest."""
    pytest.importorskip("matplotlib")
    from modalbrake import cli, plan_figure

    drawn = []
    real = plan_figure.plan_figure
    monkeypatch.setattr(plan_figure, "plan_figure", lambda *a: drawn.append(real(*a)) or drawn[-1])
    out = tmp_path / "stop.png"
    assert cli.main(["plan", "--ddq", "100,0,0", "--plot", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out and out.stat().st_size > 10_000
    (fig, axes), = drawn
    q0, dq0, ddq0 = ROBOT.neutral(), 0.5 * LIMITS.dq_max, np.array([100.0, 0.0, 0.0])  # the command's state
    for key, (upper, lower) in dict(dq=(LIMITS.dq_max, -LIMITS.dq_max), ddq=(LIMITS.ddq_max, -LIMITS.ddq_max),
                                    tau=(LIMITS.tau_max, LIMITS.tau_min),
                                    dtau=(LIMITS.dtau_max, -LIMITS.dtau_max)).items():
        assert len(axes[key]) == ROBOT.dofs
        for j, ax in enumerate(axes[key]):
            assert limits_shown(ax) == {upper[j], lower[j]}, (key, j)
            assert [line.get_label() for line in ax.lines][:len(mb.METHODS)] == list(mb.METHODS)
    # The conservative stop swings joint 2 to -700 Nm: both torque limits are drawn, as lines.
    assert {float(l.get_ydata()[0]) for l in axes["tau"][1].lines if l.get_gid() == "limit"} == {87.0, -87.0}

    plan = ROBOT.plan(mb.BrakePlanner(LIMITS, "critical"), ROBOT.state(q0, dq0, ddq0))
    t, _ = method_line(axes["tau"][0], "critical")
    assert t[0] == 0.0 and t[-1] == pytest.approx(plan.duration) and np.diff(t).max() <= 1e-3
    s = plan.sample_many(t)
    tau_J = np.array([ROBOT.inverse_dynamics(*x) for x in zip(s.q, s.dq, s.ddq)])
    n = np.array([ROBOT.nonlinear_effects(q, dq) for q, dq in zip(s.q, s.dq)])
    g = np.array([ROBOT.gravity(q) for q in s.q])
    command_rate = np.gradient(LIMITS.rate_limited_torque(tau_J, n, g), t, axis=0)  # the FCI's: tau_J - g
    for j in range(ROBOT.dofs):
        np.testing.assert_allclose(method_line(axes["tau"][j], "critical")[1], tau_J[:, j], atol=1e-9)
        rate = method_line(axes["dtau"][j], "critical")[1]
        # A finite difference on the figure's grid: exact but at the plan's knots (a jump in jerk).
        assert np.percentile(np.abs(rate - command_rate[:, j]), 90) < 1e-4 * LIMITS.dtau_max[j]
    legend = [text.get_text() for text in fig.legends[0].get_texts()]
    assert len(legend) == len(mb.METHODS) and legend[-1].startswith("critical: stop ")
    peak = max(np.abs(method_line(ax, "critical")[1]).max() / LIMITS.dtau_max[j] for j, ax in enumerate(axes["dtau"]))
    assert f"dtau {peak:.2f}" in legend[-1]

    start, rest = ROBOT.ee_position(q0), ROBOT.ee_position(plan.stop_positions)
    for key, (a, b) in (("ee_xy", (0, 1)), ("ee_xz", (0, 2))):
        x, y = method_line(axes[key], "critical")
        assert (x[0], y[0]) == pytest.approx((start[a], start[b]), abs=1e-12)
        assert (x[-1], y[-1]) == pytest.approx((rest[a], rest[b]), abs=1e-9)
        marker = [line for line in axes[key].lines if line.get_label() == "start (trigger)"][0]
        assert (marker.get_xdata()[0], marker.get_ydata()[0]) == pytest.approx((start[a], start[b]), abs=1e-12)


def test_plan_plot_needs_the_study_extra_and_says_so(monkeypatch, capsys, tmp_path):
    import importlib.util

    from modalbrake import cli

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "matplotlib" else real(name, *a))
    assert cli.main(["plan", "--plot", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "matplotlib" in err[0] and "modalbrake[study]" in err[0]
    assert not (tmp_path / "x.png").exists()
