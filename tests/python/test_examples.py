"""Every Python example runs and prints what it promises; so does the CLI."""

import pathlib
import subprocess
import sys

import pytest

EXAMPLES = sorted((pathlib.Path(__file__).parents[2] / "examples").glob("*.py"))
#: What each example must print (a line that only a working run produces).
EXPECTED = {
    "01_modal_limits.py": "refused: ddq_max[0] = 0 must be > 0 [rad/s^2]",
    "02_brake_plan.py": "BrakePlan(method='conservative', duration=0.3",
    "04_own_model.py": "your three instants: stops in",
}


def test_every_example_has_an_expectation():
    assert sorted(EXPECTED) == [p.name for p in EXAMPLES]


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(path):
    result = subprocess.run([sys.executable, str(path)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert EXPECTED[path.name] in result.stdout


def test_cli_limits_prints_every_method_and_the_bounds():
    result = subprocess.run([sys.executable, "-m", "modalbrake.cli", "limits"], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    for method in ("conservative", "optimized", "orthant"):
        assert f"{method} modal limits" in result.stdout
    assert "kinematic max|dq|/ddq_max = 0.1450 s" in result.stdout  # state S1, docs/reference_states.md


def test_cli_reports_bad_input_without_traceback():
    result = subprocess.run([sys.executable, "-m", "modalbrake.cli", "limits", "--dq", "1,nan,2"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert "dq[1] = nan must be finite [rad/s]" in result.stderr
    assert "Traceback" not in result.stderr


def test_cli_plan_prints_every_method():
    result = subprocess.run([sys.executable, "-m", "modalbrake.cli", "plan", "--json"], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    import json
    rows = json.loads(result.stdout)
    import modalbrake as mb
    assert [r["requested"] for r in rows] == list(mb.METHODS)
    for r in rows:
        assert r["stopping_time"] >= 0.1450 - 1e-9  # the kinematic bound of state S1 (docs/reference_states.md)
        assert r["path_length"] >= r["displacement"] > 0


def test_cli_plan_takes_any_robot_one_method_and_a_payload():
    import json

    def plan(*options):
        result = subprocess.run([sys.executable, "-m", "modalbrake.cli", "plan", "--json", *options],
                                capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stderr
        return json.loads(result.stdout)

    bare = plan("--robot", "ur5", "--method", "critical")
    loaded = plan("--robot", "ur5", "--method", "critical", "--payload", "5")
    assert [r["requested"] for r in bare] == ["critical"] and len(bare[0]["stopping_angles"]) == 6  # every UR5 joint
    assert loaded[0]["stopping_time"] != bare[0]["stopping_time"]  # the payload changes M and n, so the stop
