"""The braking study and ``modalbrake reproduce`` (modalbrake.study: its run, report and figures).

One small ``--quick`` CLI run (two of the six settings, every method including the NLP,
one process) feeds the tests of the output files; the full ``--quick`` run of all six
settings takes about 15 s on two cores and is what docs/reproduce.md reports.
"""

import copy
import dataclasses
import json

import numpy as np
import pytest

import modalbrake as mb
from modalbrake.cli import main
from modalbrake.sim.simulation import BrakeMetrics
from modalbrake.study import OPTIMAL, StudyConfig, run_study, study_methods
from modalbrake.study.run import _add_attainment
from modalbrake.study.figures import FIGURES
from modalbrake.study.report import render_report

SETTINGS = ("s_1^cruise", "s_2^acc")

#: Fields every successful record carries besides the BrakeMetrics ones.
RECORD_FIELDS = {
    "setting", "motion", "phase", "method", "realtime", "trigger_time", "success", "status", "iterations",
    "computation_time", "computation_time_p90", "simulation_wall_time", "trigger_q", "trigger_dq", "trigger_ddq",
    "kinematic_bound", "planned_dtau_ratio", "stop_positions", "final_q", "tau_ratio_per_joint", "attainment",
    "planned_attainment",
}


def optimal_available() -> bool:
    try:
        from modalbrake.optimal import OptimalBraking  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    code = main(["reproduce", "--out", str(out), "--quick", "--settings", ",".join(SETTINGS), "--workers", "1",
                 "--no-progress"])
    return code, out, json.loads((out / "results.json").read_text())


def test_the_study_picks_up_every_planner_method():
    assert study_methods() == list(mb.METHODS) + [OPTIMAL]


def test_quick_cli_run_writes_every_file(quick_run):
    code, out, doc = quick_run
    assert code == 0
    for name in FIGURES.values():
        path = out / name
        assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
    report = (out / "report.md").read_text()
    assert "## Table 1, measured" in report and "## Comparison with the paper's Table 1" in report
    for name in FIGURES.values():
        assert f"]({name})" in report
    assert doc["config"]["intervals"] == 40 and doc["config"]["settings"] == list(SETTINGS)
    machine = doc["machine"]  # the docs state every study number with its machine and date
    assert machine["logical_cores"] >= 1 and len(machine["load_average"]) == 3
    assert machine["date"].endswith(" UTC") and f"on {machine['date']}, CPU: {machine['cpu']};" in report


def test_json_has_one_complete_record_per_method_and_setting(quick_run):
    _, _, doc = quick_run
    methods = [m["name"] for m in doc["methods"]]
    expected = list(mb.METHODS) + ([OPTIMAL] if optimal_available() else [])
    assert methods == expected
    assert {m["name"]: m["realtime"] for m in doc["methods"]} == {m: m != OPTIMAL for m in expected}
    records = doc["records"]
    assert sorted((r["method"], r["setting"]) for r in records) == sorted((m, s) for m in methods for s in SETTINGS)
    fields = RECORD_FIELDS | {f.name for f in dataclasses.fields(BrakeMetrics)}
    for r in records:
        assert r["success"], r
        assert set(r) == fields, set(r) ^ fields
        assert r["realtime"] == (r["method"] != OPTIMAL)


def test_closed_loop_records_rest_within_limits_and_as_predicted(quick_run):
    """Rest reached; torques within limits where the plan raised no flag; prediction error bounded."""
    _, _, doc = quick_run
    for r in doc["records"]:
        assert r["rest_reached"] and r["braking_time"] > 0
        assert abs(r["rest_time_error"]) < 5e-4 and r["ee_path_deviation"] < 1e-4 and r["final_q_error"] < 1e-5
        assert r["braking_time"] >= r["kinematic_bound"] * (1 - 1e-3)
        if not r["flags"]:
            assert r["tau_ratio"] <= 1.0 and r["saturated_cycles"] == 0
            assert r["planned_dtau_ratio"] <= 1.0 + 2e-3  # what the stop itself promised
            assert r["q_excess"] == 0.0


@pytest.mark.skipif(not optimal_available(), reason="modalbrake.optimal is not installed")
def test_optimal_is_the_fastest_stop_and_attainment_is_its_ratio(quick_run):
    _, _, doc = quick_run
    for setting in SETTINGS:
        rs = {r["method"]: r for r in doc["records"] if r["setting"] == setting}
        opt = rs[OPTIMAL]
        assert opt["attainment"] == pytest.approx(1.0)
        for m in mb.METHODS:
            # A real-time plan is never faster than the optimum beyond its discretisation (N = 40).
            assert rs[m]["braking_time"] >= opt["braking_time"] * (1 - 1e-2)
            assert rs[m]["attainment"] == pytest.approx(opt["braking_time"] / rs[m]["braking_time"])
            assert rs[m]["computation_time"] < 1e-3 < opt["computation_time"]


def test_attainment_is_none_without_a_successful_optimum():
    records = [dict(setting="s", method=OPTIMAL, success=False, status="Infeasible_Problem_Detected"),
               dict(setting="s", method="conservative", success=True, rest_reached=True, braking_time=0.3,
                    planned_duration=0.31)]
    _add_attainment(records)
    assert records[1]["attainment"] is None and records[1]["planned_attainment"] is None


def test_report_conclusions_follow_the_numbers(quick_run):
    """The comparison with the paper is computed: other numbers, other sentences."""
    _, out, doc = quick_run
    result = run_study(StudyConfig(settings=("s_1^cruise",), methods=("conservative",), timing_repeats=3),
                       workers=1, progress=False)
    fake = copy.deepcopy(result)
    for r in fake.records:
        r["attainment"] = 0.2
    assert "above the paper's 26 %-31 %" not in render_report(fake, {})
    assert "minimum-time attainment 20 %-20 %, below the paper's 26 %-31 %" in render_report(fake, {})
    for r in fake.records:
        r["attainment"] = 0.5
    assert "above the paper's 26 %-31 %" in render_report(fake, {})
    # Without an optimal run the report says so rather than inventing an attainment.
    assert "no attainment measured" in render_report(result, {})
    assert np.isfinite(result.records[0]["braking_time"])


def test_unknown_names_are_refused_with_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown methods \['fastest'\]"):
        run_study(StudyConfig(methods=("fastest",)), workers=1, progress=False)
    with pytest.raises(ValueError, match=r"unknown settings .*settings are \['s_1\^acc'"):
        run_study(StudyConfig(settings=("s_3^acc",)), workers=1, progress=False)


def test_figure_axes_fit_the_data_and_mark_the_limit_where_it_is_near():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from modalbrake.study.figures import fit_to_limit

    fig, (near, far) = plt.subplots(1, 2)
    fit_to_limit(near, np.array([-950.0, 400.0]), 1000.0, "Nm/s")  # the torque rate: both limits on the axis
    assert near.get_ylim()[0] < -1000.0 and near.get_ylim()[1] > 1000.0
    assert len(near.lines) == 2 and not near.texts
    fit_to_limit(far, np.array([20.0, 25.0]), 87.0, "Nm")  # a torque of 20-25 Nm is not squashed by +-87 Nm
    lo, hi = far.get_ylim()
    assert 19.0 < lo < 20.0 and 25.0 < hi < 26.0
    assert not far.lines and "+87 / -87 Nm off scale" in far.texts[0].get_text()
    plt.close(fig)
    fig, uneven = plt.subplots()
    fit_to_limit(uneven, np.array([-30.0, 40.0]), 50.0, "Nm", lower=-200.0)  # an asymmetric torque bound
    assert [line.get_ydata()[0] for line in uneven.lines] == [50.0] and uneven.get_ylim()[1] > 50.0
    assert "-200 Nm off scale" in uneven.texts[0].get_text()
    plt.close(fig)
