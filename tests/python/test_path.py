"""mb.Path and the stop on it: the spline passes through its waypoints with continuous
q'', a state on the path is located back, the stop samples as the other plans do and
stays on the path, comes to rest, keeps the Panda's torque and torque rate (Pinocchio's
inverse dynamics on a 5 kHz grid), and bad input raises naming the field."""

import numpy as np
import pytest

import modalbrake as mb
from modalbrake.sim import path_demo


@pytest.fixture(scope="module")
def arc(panda7):
    path, curve, points = path_demo.build(path_demo.Scenario(), panda7)
    return path


def test_the_spline_passes_through_the_waypoints_with_continuous_curvature(panda7, rng):
    waypoints = panda7.neutral() + rng.uniform(-0.3, 0.3, (6, 7))
    path = mb.Path.from_waypoints(panda7, waypoints, samples=64)
    knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1))])
    for s, q in zip(knots, waypoints):
        np.testing.assert_allclose(path.evaluate(s)[0], q, atol=1e-12)
    eps = 1e-7
    for s in knots[1:-1]:  # q' and q'' agree on both sides of an inner waypoint
        before, after = path.evaluate(s - eps), path.evaluate(s + eps)
        np.testing.assert_allclose(before[1], after[1], atol=1e-5)
        np.testing.assert_allclose(before[2], after[2], atol=1e-4)
    np.testing.assert_allclose(path.evaluate(knots[-1])[2], 0.0, atol=1e-9)  # natural end


def test_a_sampled_trajectory_is_a_path_in_its_own_time(panda7):
    t = np.linspace(0.0, 1.0, 300)
    q = panda7.neutral() + 0.2 * np.sin(np.outer(t, np.arange(1, 8)))
    path = mb.Path.from_trajectory(panda7, t, q)
    assert path.s.size == mb.path.MAX_SAMPLES and path.begin == 0.0 and path.end == 1.0
    for k in (10, 150, 290):  # between the kept samples too
        np.testing.assert_allclose(path.evaluate(t[k])[0], q[k], atol=2e-5)
    np.testing.assert_allclose(path.evaluate(0.5)[1], 0.2 * np.arange(1, 8) * np.cos(0.5 * np.arange(1, 8)), atol=2e-3)


def test_a_state_on_the_path_is_located(arc):
    for s, ds, dds in ((0.2, 0.7, -3.0), (0.6, 1.1, 0.5)):
        s_found, ds_found, dds_found = arc.locate(*arc.state(s, ds, dds))
        assert s_found == pytest.approx(s, abs=1e-9)
        assert ds_found == pytest.approx(ds, abs=1e-9)
        assert dds_found == pytest.approx(dds, abs=1e-7)


def test_the_stop_stays_on_the_path_comes_to_rest_and_keeps_the_torque_limits(panda7, arc):
    L = panda7.limits
    v = path_demo.largest_path_speed(arc, panda7)
    state = panda7.state(*arc.state(0.45 * arc.end, 0.9 * v))
    plan = mb.plan_on_path(state, arc)
    assert plan.method == "path"
    assert not plan.flags
    assert 0.0 < plan.duration < 1.0
    np.testing.assert_allclose(plan.q0, state.q, atol=1e-9)
    ts = np.arange(0.0, plan.duration + 2e-4, 2e-4)
    x = plan.sample_many(ts)
    s = np.array([plan.core.profile(t)[0] for t in ts])
    assert np.all(np.diff(s) >= -1e-12)  # monotone along the path
    on_path = np.array([arc.evaluate(si)[0] for si in s])
    np.testing.assert_allclose(x.q, on_path, atol=1e-12)
    np.testing.assert_allclose(plan.sample(plan.duration).dq, 0.0, atol=0)
    np.testing.assert_allclose(plan.stop_positions, x.q[-1], atol=1e-12)
    tau = np.array([panda7.inverse_dynamics(q, dq, ddq) for q, dq, ddq in zip(x.q, x.dq, x.ddq)])
    tau_ratio = np.where(tau >= 0, tau / L.tau_max, tau / L.tau_min).max()
    rate = np.array([panda7.torque_rate(q, dq, a, j) for q, dq, a, j in zip(x.q, x.dq, x.ddq, x.dddq)])
    assert tau_ratio <= 1.001
    assert (np.abs(rate) / L.dtau_max).max() <= 1.001
    assert (np.abs(x.ddq) / L.ddq_max).max() <= 1.001
    assert (np.abs(x.dddq) / L.dddq_max).max() <= 1.001
    # Near time-optimal: the stop rides some limit.
    assert max(tau_ratio, (np.abs(rate) / L.dtau_max).max(), (np.abs(x.ddq) / L.ddq_max).max()) > 0.99
    pred = panda7.predict(plan)  # the same prediction as every plan
    assert pred.stopping_time == plan.duration


def test_the_path_end_gives_the_stop_ending_on_it_flagged(panda7, arc):
    v = path_demo.largest_path_speed(arc, panda7)
    state = panda7.state(*arc.state(arc.end - 0.01, v))
    plan = mb.plan_on_path(state, arc)
    assert "path_ends_before_rest" in plan.flags
    assert plan.core.s_stop <= arc.end + 1e-12
    fallback = mb.path_stop.direct_fallback(panda7, state)
    assert fallback.method == "direct" and fallback.duration > 0


def test_bad_input_names_the_field(panda7, arc):
    with pytest.raises(mb.InvalidInputError, match="waypoints"):
        mb.Path.from_waypoints(panda7, np.zeros((3, 6)))
    with pytest.raises(mb.InvalidInputError, match="equal"):
        mb.Path.from_waypoints(panda7, np.zeros((3, 7)))
    planner = mb.PathStopPlanner(panda7.limits)
    with pytest.raises(mb.ModalbrakeError, match=r"^s = 5"):
        planner.plan_from(arc, 5.0, 1.0)
    with pytest.raises(mb.ModalbrakeError, match="ds = -1"):
        planner.plan_from(arc, 0.5, -1.0)
    with pytest.raises(ValueError, match="torque_interface"):
        mb.PathStopPlanner(panda7.limits, torque_interface="motor")
    bad = arc.ddq_ds2.copy()
    bad[3, 2] = np.nan
    with pytest.raises(mb.InvalidInputError, match="joint 3"):
        mb.Path(panda7, arc.s, arc.q, arc.dq_ds, bad)


def test_path_demo_quick_writes_its_table_and_the_path_stop_stays_on_the_path(tmp_path):
    from modalbrake.cli import main

    assert main(["path-demo", "--quick", "--out", str(tmp_path)]) == 0
    for name in ("path_demo.md", "path_demo.json", "path_demo.png"):
        assert (tmp_path / name).stat().st_size > 0
    import json

    summary = json.loads((tmp_path / "path_demo.json").read_text())["summary"]["long"]
    assert summary["path"]["max_deviation_mm"] <= 1.0
    assert summary["critical"]["max_deviation_mm"] > 5 * summary["path"]["max_deviation_mm"]


def test_every_trigger_of_the_path_demo_falls_in_the_cruise_at_the_speed_it_is_labelled_with(panda7):
    scenario = path_demo.Scenario()
    for arc in scenario.arcs:
        path, _, _ = path_demo.build(scenario, panda7, arc)
        v = path_demo.largest_path_speed(path, panda7)
        for share in scenario.speed_shares:
            reference = path_demo.PathReference(path, share * v, scenario.ramp_time)
            for where in scenario.trigger_shares:
                t = reference.time_at(path.begin + where * (path.end - path.begin))
                assert reference.s_profile(t)[1] == share * v
    reference = path_demo.PathReference(path, v, scenario.ramp_time)
    with pytest.raises(ValueError, match="ramp"):  # the ramp ends 0.5 * v * ramp_time along the path
        reference.time_at(path.begin + 0.49 * v * scenario.ramp_time)


def test_the_path_stop_is_within_three_percent_of_the_time_optimal_stop_on_the_path(panda7, arc):
    from modalbrake.optimal import solve_optimal_path_stop

    v = path_demo.largest_path_speed(arc, panda7)
    s0 = 0.4 * arc.end
    plan = mb.PathStopPlanner(panda7.limits).plan_from(arc, s0, 0.9 * v)
    best = solve_optimal_path_stop(arc, panda7, s0, 0.9 * v, warm=plan)
    assert best.success
    assert max(best.verification.values()) <= 1.001  # the reference keeps the same limits
    assert 0.97 <= best.duration / plan.duration <= 1.0 + 1e-6
