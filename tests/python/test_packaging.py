"""The default install stands alone, a missing extra is named in one line, and the
version is written once."""

import pathlib
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import modalbrake as mb

ROOT = pathlib.Path(__file__).parents[2]
#: What only the extras bring (modalbrake/extras.py) and the benchmark peers.
OPTIONAL = ["casadi", "matplotlib", "tqdm", "dask", "distributed", "pyarrow", "scipy", "ruckig", "toppra", "daqp"]
#: Makes every optional package unimportable, as on a default install.
BLOCK = "import sys\nfor name in %r: sys.modules[name] = None\n" % (OPTIONAL,)


def run_without_extras(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCK + code], capture_output=True, text=True, timeout=300)


def test_default_install_plans_predicts_and_runs_plan_and_limits():
    result = run_without_extras(
        "import modalbrake as mb\n"
        "robot = mb.Robot.panda(moving_joints=[1, 2, 4])\n"
        "state = robot.state(robot.neutral(), 0.5 * robot.limits.dq_max)\n"
        "plan = robot.plan(mb.BrakePlanner(robot.limits, method='critical'), state)\n"
        "pred = robot.predict(plan)\n"
        "assert plan.duration > 0 and pred.path_length > 0\n"
        "from modalbrake.cli import main\n"
        "assert main(['plan', '--json']) == 0\n"
        "assert main(['limits']) == 0\n"
        "loaded = [m for m in %r if sys.modules.get(m) is not None]\n"
        "assert not loaded, loaded\n"
        "print('lean ok')\n" % (OPTIONAL,))
    assert result.returncode == 0, result.stderr
    assert "lean ok" in result.stdout


def test_a_missing_extra_is_one_line_naming_it():
    for argv, extra in ((["optimal"], "study"), (["reproduce", "--quick", "--out", "unused"], "study"), (["map", "--out", "unused.parquet"], "map")):
        result = run_without_extras(f"from modalbrake.cli import main\nsys.exit(main({argv!r}))\n")
        assert result.returncode == 2, (argv, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and f"pip install 'modalbrake[{extra}]'" in lines[0], (argv, result.stderr)


def test_the_python_api_names_the_extra_too():
    result = run_without_extras("import modalbrake.optimal\n")
    assert result.returncode != 0
    assert "MissingExtraError" in result.stderr and "modalbrake[study]" in result.stderr


def test_every_version_is_the_cmake_one():
    cmake = re.search(r"project\(modalbrake VERSION ([0-9.]+)", (ROOT / "CMakeLists.txt").read_text()).group(1)
    ros = ET.parse(ROOT / "package.xml").getroot().findtext("version")
    assert mb.__version__ == cmake == ros
