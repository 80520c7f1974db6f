"""ISO/TS 15066 separation distance and the distance-triggered brake in closed loop."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from modalbrake import BrakePlanner, InvalidInputError
from modalbrake.safety import ssm_demo
from modalbrake.cli import main
from modalbrake.safety.ssm import protective_separation_distance


def fake_prediction(T_s=0.3, S_s=0.2, v=(0.3, 0.4, 0.0)):
    return SimpleNamespace(stopping_time=T_s, path_length=S_s, ee_velocity=np.array([v, (0.0, 0.0, 0.0)]))


def test_terms_against_hand_computed_values():
    """T_s = 0.3 s, S_s = 0.2 m, TCP speed 0.5 m/s (3-4-5), T_r = 0.1 s, C = 0.208 m, Z_d = 0.1 m,
    Z_r = 0.02 m: S_h = 1.6 * 0.4 = 0.64, S_r = 0.5 * 0.1 = 0.05, S_p = 0.64 + 0.05 + 0.2 + 0.328 = 1.218 m."""
    sep = protective_separation_distance(fake_prediction(), T_r=0.1, C=0.208, Z_d=0.1, Z_r=0.02)
    assert sep.S_h == pytest.approx(0.64, abs=1e-15) and sep.S_r == pytest.approx(0.05, abs=1e-15)
    assert sep.S_s == 0.2 and sep.T_s == 0.3 and sep.v_r == pytest.approx(0.5, abs=1e-15) and sep.v_h == 1.6
    assert sep.S_p == pytest.approx(1.218, abs=1e-14)
    # ISO 13855's 2.0 m/s, a given robot speed bound and an overridden stopping distance:
    sep = protective_separation_distance(fake_prediction(), 2.0, T_r=0.05, C=0.0, Z_d=0.0, Z_r=0.0, v_r=1.0,
                                         S_s=0.25)
    assert (sep.S_h, sep.S_r, sep.S_s) == (pytest.approx(0.7), pytest.approx(0.05), 0.25)
    assert sep.S_p == pytest.approx(1.0, abs=1e-14)
    assert set(sep.as_dict()) == {"S_p", "S_h", "S_r", "S_s", "C", "Z_d", "Z_r", "v_h", "v_r", "T_r", "T_s"}


def test_terms_from_a_real_prediction(panda3):
    """T_s and S_s are the plan's duration and the predicted TCP path length; v_r its speed at t = 0."""
    q, dq = panda3.neutral(), 0.7 * panda3.limits.dq_max
    plan = BrakePlanner(panda3.limits, "optimized").plan(panda3.state(q, dq))
    prediction = panda3.predict(plan)
    sep = protective_separation_distance(prediction, T_r=0.1, C=0.2, Z_d=0.1, Z_r=0.01)
    assert sep.T_s == plan.duration and sep.S_s == prediction.path_length
    assert sep.v_r == pytest.approx(np.linalg.norm(panda3.ee_velocity(q, dq)), rel=1e-12)
    assert sep.S_p == pytest.approx(1.6 * (0.1 + plan.duration) + sep.v_r * 0.1 + prediction.path_length + 0.31,
                                    rel=1e-12)


@pytest.mark.parametrize("kwargs, field", [
    (dict(T_r=-0.1), "T_r"), (dict(C=float("nan")), "C"), (dict(Z_d=-1.0), "Z_d"), (dict(Z_r=np.inf), "Z_r"),
    (dict(v_r=-0.5), "v_r"), (dict(v_h=-1.6), "v_h"), (dict(S_s=-0.1), "S_s"),
])
def test_bad_terms_raise_naming_the_field(kwargs, field):
    args = dict(T_r=0.1, C=0.2, Z_d=0.1, Z_r=0.01)
    args.update(kwargs)
    with pytest.raises(InvalidInputError, match=f"^{field} = .* must be finite and >= 0") as info:
        protective_separation_distance(fake_prediction(), **args)
    assert info.value.field == field


def test_coarse_upper_path_length_bounds_the_fine_one(panda3, count, seed):
    """The trigger's 5 ms speed-max sum is >= the 1 ms chord sum of robot.predict and >= a 0.1 ms one
    (a near-exact arc length), from seeded states that include braking while accelerating."""
    rng = np.random.default_rng(seed)
    planner = BrakePlanner(panda3.limits, "optimized")
    lim = panda3.limits
    for _ in range(min(count, 25)):
        q = rng.uniform(lim.q_min + 0.5, lim.q_max - 0.5)
        dq = rng.uniform(-lim.dq_max, lim.dq_max)
        ddq = rng.uniform(-0.3, 0.3) * lim.ddq_max
        plan = planner.plan(panda3.state(q, dq, ddq))
        coarse = ssm_demo.upper_path_length(panda3.predict(plan, 5e-3))
        assert coarse >= panda3.predict(plan, 1e-3).path_length
        assert coarse >= panda3.predict(plan, 1e-4).path_length


@pytest.fixture(scope="module")
def nominal():
    return ssm_demo.run()


def test_demo_brakes_on_the_separation_and_rests_in_time(nominal):
    """The documented scenario: detection when d first falls to S_p, brake T_r later, rest before d = C."""
    s = nominal.scenario
    assert nominal.verify() is nominal and nominal.margin > 0.05
    assert nominal.detection_time is not None and nominal.rest_time < nominal.intrusion_time
    assert nominal.trigger_time - nominal.detection_time == pytest.approx(s.T_r, abs=0.5 * s.dt)
    k = int(np.flatnonzero(nominal.t_monitor == nominal.detection_time)[0])
    S_p = np.array([x.S_p for x in nominal.separation])
    assert nominal.d_monitor[k] <= S_p[k] and np.all(nominal.d_monitor[:k] > S_p[:k])  # the first crossing
    # The robot was moving at the trigger (it brakes during the cruise) and the run's stop was a real one.
    cruise = (s.t_start + s.t_acc, s.t_start + s.t_acc + s.t_cruise)
    assert cruise[0] < nominal.trigger_time < cruise[1]
    assert nominal.sim.metrics.rest_reached and nominal.sim.metrics.ee_path_length > 0.03
    # The coarse trigger grid was conservative for the stop actually made.
    g = nominal.grid_check
    assert g["upper_path_length"] >= g["chord_path_length_1ms"] >= g["chord_path_length_coarse"]


def test_demo_fails_loudly_if_the_trigger_is_late(nominal):
    """The same scenario with the brake 0.2 s later than T_r allows: rest comes after d = C, verify raises."""
    late = ssm_demo.run(ssm_demo.late(nominal.scenario, 0.2))
    assert late.detection_time == nominal.detection_time  # same person, same robot until then
    assert late.trigger_time == pytest.approx(nominal.trigger_time + 0.2, abs=1e-9)
    assert late.rest_time > late.intrusion_time and late.margin < 0
    with pytest.raises(ssm_demo.SeparationViolationError, match="intrusion distance C = 0.200 m"):
        late.verify()


def test_cli_writes_the_figure_and_numbers(tmp_path, capsys):
    assert main(["ssm-demo", "--out", str(tmp_path)]) == 0
    assert "ok: the robot was at rest before the separation reached the intrusion distance" in capsys.readouterr().out
    assert (tmp_path / "ssm_demo.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    numbers = json.loads((tmp_path / "ssm_demo.json").read_text())
    sep = numbers["separation_at_detection"]
    assert sep["S_p"] == pytest.approx(sep["S_h"] + sep["S_r"] + sep["S_s"] + sep["C"] + sep["Z_d"] + sep["Z_r"],
                                       rel=1e-12)
    assert numbers["margin"] > 0 and numbers["rest_time"] < numbers["intrusion_time"]
