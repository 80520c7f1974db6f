"""The braking map: same file wherever it runs, queries return stored values and safe limits."""

import json

import numpy as np
import pytest

import modalbrake as mb
from modalbrake import map as bm
from modalbrake.map.figures import slice_figure, slice_values
from modalbrake.cli import main
from modalbrake.robot import PANDA_READY
from modalbrake.urdf_source import example_robot_data_file

SPEC = bm.RobotRecipe.panda([1, 2, 4])
SETTINGS = dict(samples=20, speed=1.0, dt=0.05)  # a coarse path grid keeps the test fast
MODES = ("nearest", "interpolate", "cautious")


@pytest.fixture(scope="module")
def local_map():
    return bm.build_map(SPEC, workers=1, progress=False, **SETTINGS)


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        yield client


def _read(path):
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    return table.replace_schema_metadata(None), json.loads(table.schema.metadata[b"modalbrake"])


def test_dask_and_processes_write_the_same_file_as_the_local_run(local_map, client, tmp_path):
    on_dask = bm.build_map(SPEC, scheduler=client, chunk_size=3, progress=False, **SETTINGS)
    on_processes = bm.build_map(SPEC, workers=2, chunk_size=7, progress=False, **SETTINGS)
    paths = {}
    for name, m in dict(local=local_map, dask=on_dask, processes=on_processes).items():
        paths[name] = tmp_path / f"{name}.parquet"
        m.save(paths[name])
    local_table, local_info = _read(paths["local"])
    assert local_table.num_rows == 20 and np.all(local_table.column("error").to_numpy(zero_copy_only=False) == "")
    for name in ("dask", "processes"):
        table, info = _read(paths[name])
        assert table.equals(local_table), name
        assert info == local_info, name
        assert paths[name].read_bytes() == paths["local"].read_bytes(), name


def test_query_at_a_sample_returns_the_stored_values(local_map):
    n = local_map.robot.dofs
    for row, q in enumerate(local_map.configurations):
        for mode in MODES:
            r = local_map.query(q, mode=mode, k=1 if mode == "cautious" else None)
            assert r.neighbours[0] == row and r.distance == 0.0
            for name, value in r.values.items():
                assert value == local_map.column(name)[row], (row, mode, name)
            for method in bm.SYMMETRIC_METHODS:
                stored = local_map.stored_limits(row, method)
                got = r.limits[method]
                for s, g in zip(stored, (got.dq_max, got.ddq_max, got.dddq_max)):
                    np.testing.assert_allclose(g, s, rtol=1e-12, atol=0)
                assert min(r.scale[method]) >= 1 - 1e-12
                np.testing.assert_array_equal(got.ddq_min, -got.ddq_max)
                np.testing.assert_allclose(got.m, [local_map.column(f"m_{i}")[row] for i in range(1, n + 1)],
                                           rtol=1e-14)


def _violation(robot, q, limits: mb.ModalLimits, dqs) -> float:
    """Largest relative excess of any joint-limit row of the modal boxes at the states (q, dqs);
    <= 0 when feasible. Rows as docs/modal_limits.md, from the robot model directly."""
    L = robot.limits
    M = robot.mass_matrix(q)
    Q, m = limits.Q, limits.m
    np.testing.assert_allclose(Q @ np.diag(m) @ Q.T, M, rtol=0, atol=1e-12 * np.abs(M).max())
    A = np.abs(Q)
    worst = max(np.max(A @ limits.dq_max / L.dq_max), np.max(A @ limits.ddq_max / L.ddq_max),
                np.max(A @ limits.dddq_max / L.dddq_max))
    for dq in dqs:
        nle = robot.nonlinear_effects(q, dq)
        tau = np.abs(Q) @ (m * limits.ddq_max)
        worst = max(worst, np.max(tau / (L.tau_max - nle)), np.max(tau / (nle - L.tau_min)))
        rate = np.abs(Q) @ (m * limits.dddq_max) + np.abs(robot.mass_matrix_dot(q, dq) @ Q) @ limits.ddq_max
        worst = max(worst, np.max(rate / L.dtau_max))
    return worst - 1.0


def test_query_between_samples_never_returns_an_infeasible_limit(local_map, rng, count):
    robot = local_map.robot
    L = robot.limits
    dqs = np.vstack([np.zeros(robot.dofs), bm.velocity_vertices(L.dq_max, local_map.info["speed"])])
    scaled = 0
    queries = min(count, 150)
    for _ in range(queries):
        q = rng.uniform(L.q_min, L.q_max)
        for mode in MODES:
            r = local_map.query(q, mode=mode)
            assert r.distance > 0
            for method, limits in r.limits.items():
                assert _violation(robot, q, limits, dqs) <= 1e-9, (q, mode, method)
                assert 0 < min(r.scale[method]) <= max(r.scale[method]) <= 1
                scaled += min(r.scale[method]) < 1
        # At an explicit state the limits hold at that state.
        dq = rng.uniform(-1, 1, robot.dofs) * L.dq_max
        for method, limits in local_map.query(q, dq=dq, mode="interpolate").limits.items():
            assert _violation(robot, q, limits, [dq]) <= 1e-9
    # The check is needed: taken as stored, the neighbours' limits would often be unsafe here.
    assert scaled > 0.2 * queries * len(MODES) * len(bm.SYMMETRIC_METHODS)


def test_stored_limits_hold_at_every_design_state_and_match_the_core(local_map):
    robot = local_map.robot
    L = robot.limits
    dqs = np.vstack([np.zeros(robot.dofs), bm.velocity_vertices(L.dq_max, 1.0)])
    for row in (0, 7, 13):
        q = local_map.configurations[row]
        M = robot.mass_matrix(q)
        per_state = {method: [mb.modal_limits(M, L, method, Mdot=robot.mass_matrix_dot(q, dq),
                                              n=robot.nonlinear_effects(q, dq)) for dq in dqs]
                     for method in bm.SYMMETRIC_METHODS}
        stored = {method: local_map.stored_limits(row, method) for method in bm.SYMMETRIC_METHODS}
        for method, (b_v, b_a, b_j) in stored.items():
            box = mb.ModalLimits(method, per_state[method][0].Q, per_state[method][0].m, b_v, -b_a, b_a, b_j,
                                 None, None, 0)
            assert _violation(robot, q, box, dqs) <= 1e-12
            # No state allows less: each state's own box is at least as large in volume.
            assert np.sum(np.log(b_a)) <= min(np.sum(np.log(s.ddq_max)) for s in per_state[method]) + 1e-9
        # Conservative scaling is uniform, so the worst state's box is the smallest state's box.
        np.testing.assert_allclose(stored["conservative"][1],
                                   np.min([s.ddq_max for s in per_state["conservative"]], axis=0), rtol=1e-12)
        # The volume-maximal box over all states is at least as large as the uniform one.
        assert np.sum(np.log(stored["optimized"][1])) >= np.sum(np.log(stored["conservative"][1])) - 1e-9


def test_stopping_values_are_the_worst_case_over_the_velocity_vertices(local_map):
    robot = local_map.robot
    row = 5
    q = local_map.configurations[row]
    for method in local_map.methods:
        planner = mb.BrakePlanner(robot.limits, method)
        plans = [robot.plan(planner, robot.state(q, dq)) for dq in bm.velocity_vertices(robot.limits.dq_max, 1.0)]
        preds = [robot.predict(p, SETTINGS["dt"]) for p in plans]
        paths = [p.path_length for p in preds]
        assert local_map.column(f"{method}_stopping_time")[row] == max(p.duration for p in plans)
        assert local_map.column(f"{method}_path_length")[row] == max(paths)
        assert local_map.column(f"{method}_displacement")[row] == max(p.displacement for p in preds)
        assert local_map.column(f"{method}_worst_vertex")[row] == int(np.argmax(paths))
        angles = np.max([np.abs(p.stopping_angles) for p in preds], axis=0)
        for j, a in zip(robot.moving_joints, angles):
            assert local_map.column(f"{method}_stopping_angle_j{j}")[row] == a
        flags = 0
        for p in plans:
            for name in p.flags:
                flags |= mb.FLAGS[name]
        assert local_map.column(f"{method}_flags")[row] == flags


def test_metadata_is_recorded_and_checked_on_load(local_map, tmp_path):
    path = tmp_path / "map.parquet"
    local_map.save(path)
    loaded = mb.BrakingMap.load(path)
    info = loaded.info
    robot = mb.Robot.panda(moving_joints=[1, 2, 4])
    assert info["robot_name"] == "panda" and info["moving_joints"] == [1, 2, 4]
    assert info["joint_names"] == list(robot.joint_names)
    np.testing.assert_array_equal(info["locked_configuration"], robot.q_locked)
    for field in ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max", "tau_min", "tau_max", "dtau_max"):
        np.testing.assert_array_equal(info["limits"][field], getattr(robot.limits, field))
    assert info["speed"] == 1.0 and info["dt"] == 0.05 and info["samples"] == 20 and info["sampling"] == "halton"
    assert info["methods"] == list(mb.METHODS) and info["limit_methods"] == list(bm.SYMMETRIC_METHODS)
    assert info["modalbrake_version"] == mb.__version__
    assert loaded.table.equals(local_map.table)
    assert list(loaded.robot.moving_joints) == [1, 2, 4]
    # A robot that is not the map's is refused, naming what differs.
    with pytest.raises(mb.InvalidInputError, match="moving joints"):
        mb.BrakingMap.load(path, robot=mb.Robot.panda(moving_joints=[1, 2, 3]))
    other = mb.Robot.panda(moving_joints=[1, 2, 4], locked_configuration=PANDA_READY + 0.1)
    with pytest.raises(mb.InvalidInputError, match="locked configuration"):
        mb.BrakingMap.load(path, robot=other)
    with pytest.raises(mb.InvalidInputError, match="payload"):
        mb.BrakingMap.load(path, robot=mb.Robot.panda(moving_joints=[1, 2, 4], payload=mb.Payload.point(2.0)))
    # A payload is part of the recorded robot and comes back on load.
    heavy = bm.build_map(bm.RobotRecipe.panda([1, 2, 4], payload=mb.Payload.point(3.0, com=(0, 0, 0.05))),
                         configurations=local_map.configurations[:2], dt=0.05, workers=1, progress=False)
    heavy.save(tmp_path / "heavy.parquet")
    reloaded = mb.BrakingMap.load(tmp_path / "heavy.parquet")
    assert reloaded.robot.payload.mass == 3.0 and reloaded.info["robot"]["payload"][1] == [0, 0, 0.05]
    assert reloaded.column("m_3")[0] > local_map.column("m_3")[0]  # the payload adds inertia
    import pyarrow as pa
    import pyarrow.parquet as pq
    pq.write_table(pa.table({"x": [1.0]}), tmp_path / "plain.parquet")
    with pytest.raises(mb.InvalidInputError, match="not a braking map"):
        mb.BrakingMap.load(tmp_path / "plain.parquet")


@pytest.mark.parametrize("kwargs, field", [
    (dict(samples=0), "samples"), (dict(samples=2.5), "samples"), (dict(speed=0.0), "speed"),
    (dict(speed=1.5), "speed"), (dict(speed=float("nan")), "speed"), (dict(dt=0.0), "dt"),
    (dict(sampling="sobol"), "sampling"), (dict(methods=["fastest"]), "methods"), (dict(methods=[]), "methods"),
    (dict(chunk_size=0), "chunk_size"), (dict(sampling="grid", samples=7), "samples"),
    (dict(configurations=[[0.0, 0.0]]), "configurations"),
    (dict(configurations=[[0.0, 0.0, 0.0]]), "q"),  # joint 4 at 0 rad is beyond q_max = -0.0698 rad
])
def test_bad_build_input_raises_naming_the_field(kwargs, field):
    with pytest.raises(mb.InvalidInputError) as info:
        bm.build_map(SPEC, workers=1, progress=False, **kwargs)
    assert info.value.field == field


def test_bad_query_input_raises_naming_the_field(local_map):
    q = local_map.configurations[0]
    with pytest.raises(mb.InvalidInputError, match=r"q has shape \(2,\)"):
        local_map.query(q[:2])
    with pytest.raises(mb.InvalidInputError, match=r"q\[1\] = nan must be finite"):
        local_map.query([0.0, np.nan, -1.0])
    with pytest.raises(mb.InvalidInputError, match=r"q\[2\] \(joint 4\) = 0.5 rad is outside") as info:
        local_map.query([0.0, 0.0, 0.5])
    assert (info.value.index, info.value.bound) == (2, -0.0698)
    with pytest.raises(mb.InvalidInputError, match="dq has shape"):
        local_map.query(q, dq=[1.0])
    with pytest.raises(mb.InvalidInputError, match="mode"):
        local_map.query(q, mode="linear")
    with pytest.raises(mb.InvalidInputError, match="k = 0"):
        local_map.query(q, mode="interpolate", k=0)


def test_refused_configurations_are_recorded_and_skipped_by_queries():
    # A URDF robot whose joint 2 has 20 Nm: gravity alone exceeds it in much of the workspace.
    L = mb.Limits.panda()
    weak = mb.Limits(q_min=L.q_min, q_max=L.q_max, dq_max=L.dq_max, ddq_max=L.ddq_max, dddq_max=L.dddq_max,
                     dtau_max=L.dtau_max, tau_max=np.array([87, 20, 87, 87, 12, 12, 12.0]))
    spec = bm.RobotRecipe.from_urdf(example_robot_data_file("panda_description/urdf/panda.urdf"), weak,
                                  moving_joints=[2, 4], locked_configuration=np.r_[PANDA_READY, 0.0, 0.0])
    m = bm.build_map(spec, samples=16, speed=0.2, dt=0.05, workers=1, progress=False)
    errors = m.column("error")
    refused = np.flatnonzero(errors != "")
    valid = np.flatnonzero(errors == "")
    assert refused.size and valid.size
    assert all(e.startswith("TorqueBoundsError") for e in errors[refused])
    assert np.all(np.isnan(m.column("orthant_stopping_time")[refused]))
    assert not np.any(np.isnan(m.column("orthant_stopping_time")[valid]))
    assert m.info["robot"]["kind"] == "urdf"
    # A query never uses a refused row; at a refused configuration no modal box exists.
    with pytest.raises(mb.TorqueBoundsError):
        m.query(m.configurations[refused[0]])
    r = m.query(m.configurations[valid[0]])
    assert r.neighbours[0] == valid[0]


def test_halton_matches_scipy():
    qmc = pytest.importorskip("scipy.stats.qmc")
    np.testing.assert_allclose(bm.halton(60, 7), qmc.Halton(7, scramble=False).random(61)[1:], rtol=0,
                               atol=1e-15)


def test_grid_and_random_sampling():
    L = mb.Robot.panda(moving_joints=[1, 2, 4]).limits
    grid = bm.sample_configurations(L, 30, "grid")
    assert grid.shape == (27, 3)
    for j in range(3):
        np.testing.assert_allclose(np.unique(grid[:, j]), [L.q_min[j], (L.q_min[j] + L.q_max[j]) / 2, L.q_max[j]])
    random = bm.sample_configurations(L, 50, "random", seed=3)
    np.testing.assert_array_equal(random, bm.sample_configurations(L, 50, "random", seed=3))
    assert np.all((random >= L.q_min) & (random <= L.q_max))


def test_figure_of_a_grid_map_draws_the_stored_values(tmp_path):
    m = bm.build_map(bm.RobotRecipe.panda([2, 4]), samples=16, sampling="grid", dt=0.05, workers=1, progress=False)
    png = tmp_path / "slice.png"
    drawn = slice_figure(m, png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20000
    q = m.configurations
    assert drawn["values"]["orthant_stopping_time"].shape == (4, 4)
    for i, x in enumerate(drawn["x"]):
        for j, y in enumerate(drawn["y"]):
            row = int(np.flatnonzero((q[:, 0] == x) & (q[:, 1] == y))[0])
            for qty in ("stopping_time", "path_length"):
                assert drawn["values"][f"optimized_{qty}"][i, j] == m.column(f"optimized_{qty}")[row]
    with pytest.raises(mb.InvalidInputError, match="joint 1 is not a moving joint"):
        slice_values(m, joints=(1, 2))


def test_figure_of_a_scattered_map_stays_within_the_stored_values(local_map, tmp_path):
    drawn = slice_figure(local_map, tmp_path / "slice3.png", resolution=12)
    v = drawn["values"]["conservative_path_length"]
    stored = local_map.column("conservative_path_length")
    assert v.shape == (12, 12) and stored.min() <= v.min() and v.max() <= stored.max()  # a weighted mean


def test_cli_writes_a_map(tmp_path, capsys):
    out = tmp_path / "cli.parquet"
    assert main(["map", "--samples", "6", "--out", str(out), "--workers", "1", "--dt", "0.05", "--speed", "0.5",
                 "--methods", "orthant", "--no-progress", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["configurations"] == 6 and summary["refused"] == 0
    m = mb.BrakingMap.load(out)
    assert len(m) == 6 and m.info["speed"] == 0.5 and m.methods == ("orthant",)
    assert summary["methods"]["orthant"]["stopping_time"]["max"] == m.column("orthant_stopping_time").max()
    urdf = str(example_robot_data_file("panda_description/urdf/panda.urdf"))
    assert main(["map", "--samples", "6", "--out", str(out), "--urdf", urdf]) == 2
    assert "--urdf needs --limits" in capsys.readouterr().err
