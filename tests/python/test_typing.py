"""Typing: the installed package ships the compiled module's stubs and py.typed, and mypy
passes on the examples and on the modules of the public API."""

from pathlib import Path

import pytest

import modalbrake

mypy_api = pytest.importorskip("mypy.api", reason="mypy is not installed; it is in the test extra "
                                                   "(pip install '.[test]')")

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = Path(modalbrake.__file__).resolve().parent

#: The modules of the public API (planning, limits, robot, prediction, their input files).
PUBLIC_MODULES = ["errors", "limits", "joint_limits_file", "modal_limits", "payload", "planner", "prediction",
                  "robot", "text_number", "urdf_values", "validation"]


def run_mypy(cache: Path, *arguments: str) -> str:
    """mypy's report; fails the test with it unless mypy passes."""
    report, errors, status = mypy_api.run(["--cache-dir", str(cache), "--no-error-summary", *arguments])
    assert status == 0, report + errors
    return report


def test_the_installed_package_ships_its_stubs_and_marker():
    assert (PACKAGE / "py.typed").is_file()
    stub = (PACKAGE / "_core.pyi").read_text()
    for name in ("class JointLimits", "class CoreModalPlanner", "class CoreDirectPlanner", "class CoreCriticalPlanner",
                 "class CoreKnotPlan", "def modal_decomposition"):
        assert name in stub, name


def test_examples_type_check(tmp_path):
    examples = sorted(str(p) for p in (ROOT / "examples").glob("*.py"))
    assert examples
    run_mypy(tmp_path, "--strict", *examples)


def test_examples_misusing_the_api_fail_the_check(tmp_path):
    # The check has teeth: the annotations refuse what the package refuses at run time.
    wrong = tmp_path / "wrong.py"
    wrong.write_text("import modalbrake as mb\n"
                     "robot = mb.Robot.panda(moving_joints=[1, 2, 4])\n"
                     "plan = robot.plan(mb.BrakePlanner(robot.limits, 'direct'), robot.neutral())\n"
                     "seconds: str = plan.duration\n")
    report, _, status = mypy_api.run(["--cache-dir", str(tmp_path / "cache"), str(wrong)])
    assert status == 1
    assert 'Argument 2 to "plan" of "Robot" has incompatible type "ndarray' in report
    assert 'Incompatible types in assignment (expression has type "float", variable has type "str")' in report


def test_public_modules_type_check(tmp_path):
    # Pinocchio ships no stubs: its calls are unchecked (Any).
    modules = [f"modalbrake.{name}" for name in PUBLIC_MODULES]
    run_mypy(tmp_path, "--ignore-missing-imports", "--follow-imports=silent",
             *[arg for module in modules for arg in ("-m", module)])
