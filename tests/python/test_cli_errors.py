"""Bad input to any subcommand ends in one line on stderr and exit code 2, never a traceback.

Each case runs ``modalbrake`` as a subprocess, as a user would, and names the words the
line must contain: the option or file at fault and what is wrong with it. Output paths are
checked while the arguments are parsed, before any work ("argument --out").
"""

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

from modalbrake import Limits
from modalbrake.urdf_source import example_robot_data_file

PANDA_URDF = str(example_robot_data_file("panda_description/urdf/panda.urdf"))


def limit_fields(limits: Limits) -> dict:
    names = ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max", "tau_max", "dtau_max")
    return {name: [float(x) for x in getattr(limits, name)] for name in names}


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict:
    """Input files a user might get wrong, each with one fault."""
    root = tmp_path_factory.mktemp("cli_errors")
    panda = limit_fields(Limits.panda())
    spec = dict(name="arm", urdf="missing.urdf", limits=panda, ready=[0.0] * 7, rated_payload=1.0,
                annexb_joints=[1, 2, 4])
    contents = {
        "good_limits.json": json.dumps(panda),
        "incomplete_limits.json": json.dumps({"q_min": panda["q_min"]}),
        "unknown_field_limits.json": json.dumps({**panda, "speed": 1.0}),
        "broken.json": "{not json",
        "spec_missing_urdf.json": json.dumps(spec),
        "spec_incomplete.json": json.dumps({"name": "arm"}),
        "not_xml.urdf": "no markup here",
        "a_file": "",
    }
    for name, text in contents.items():
        (root / name).write_text(text)
    return {name: str(root / name) for name in contents} | {"root": str(root)}


#: (case id, argv with {file} placeholders, words the one line must contain)
CASES = [
    ("plan-joint-9", ["plan", "--moving-joints", "9"], ["--moving-joints", "1-7", "[9]"]),
    ("plan-joints-repeated", ["plan", "--moving-joints", "1,1,2"], ["--moving-joints", "strictly increasing"]),
    ("plan-joints-not-numbers", ["plan", "--moving-joints", "x"], ["--moving-joints", "'x'"]),
    ("plan-dt-zero", ["plan", "--dt", "0"], ["--dt", "> 0"]),
    ("limits-joint-0", ["limits", "--moving-joints", "0"], ["--moving-joints", "[0]"]),
    ("optimal-joint-9", ["optimal", "--moving-joints", "9"], ["--moving-joints", "[9]"]),
    ("optimal-intervals", ["optimal", "--intervals", "1"], ["--intervals", ">= 2"]),
    ("annexb-missing-json", ["annexb", "--robot", "/nonexistent.json", "--out", "{root}/annexb"],
     ["--robot /nonexistent.json", "No such file"]),
    ("annexb-unknown-robot", ["annexb", "--robot", "foo", "--out", "{root}/annexb"],
     ["--robot foo", "unknown robot 'foo'", "panda"]),
    ("annexb-broken-json", ["annexb", "--robot", "{broken.json}", "--out", "{root}/annexb"],
     ["--robot", "not valid JSON"]),
    ("annexb-spec-incomplete", ["annexb", "--robot", "{spec_incomplete.json}", "--out", "{root}/annexb"],
     ["--robot", "missing field(s)", "urdf"]),
    ("annexb-spec-missing-urdf", ["annexb", "--robot", "{spec_missing_urdf.json}", "--out", "{root}/annexb"],
     ["--robot", "missing.urdf", "no such file"]),
    ("annexb-out-under-a-file", ["annexb", "--out", "{a_file}/annexb"], ["--out", "is a file"]),
    ("annexb-workers-0", ["annexb", "--out", "{root}/annexb", "--workers", "0"], ["--workers", ">= 1"]),
    ("map-missing-urdf", ["map", "--urdf", "/nonexistent.urdf", "--limits", "{good_limits.json}",
                          "--out", "{root}/map.parquet"], ["--urdf", "/nonexistent.urdf", "no such file"]),
    ("map-not-a-urdf", ["map", "--urdf", "{not_xml.urdf}", "--limits", "{good_limits.json}",
                        "--out", "{root}/map.parquet"], ["--urdf", "not a URDF"]),
    ("map-incomplete-limits", ["map", "--urdf", PANDA_URDF, "--limits", "{incomplete_limits.json}",
                               "--out", "{root}/map.parquet"], ["--limits", "missing field(s)", "q_max", "dtau_max"]),
    ("map-unknown-limit-field", ["map", "--urdf", PANDA_URDF, "--limits", "{unknown_field_limits.json}",
                                 "--out", "{root}/map.parquet"], ["--limits", "unknown field(s) speed"]),
    ("map-broken-limits", ["map", "--urdf", PANDA_URDF, "--limits", "{broken.json}", "--out", "{root}/map.parquet"],
     ["--limits", "JSON"]),
    ("map-missing-limits", ["map", "--urdf", PANDA_URDF, "--out", "{root}/map.parquet"], ["--urdf needs --limits"]),
    ("map-out-missing-dir", ["map", "--out", "{root}/missing_dir/x.parquet"],
     ["argument --out", "missing_dir", "does not exist"]),
    ("map-out-is-a-dir", ["map", "--out", "{root}"], ["argument --out", "is a directory"]),
    ("map-figure-missing-dir", ["map", "--out", "{root}/map.parquet", "--figure", "{root}/missing_dir/f.png"],
     ["argument --figure", "does not exist"]),
    ("map-figure-joints", ["map", "--out", "{root}/map.parquet", "--figure-joints", "2"],
     ["--figure-joints", "two different joints"]),
    ("map-samples-0", ["map", "--out", "{root}/map.parquet", "--samples", "0"], ["--samples", ">= 1"]),
    ("map-scheduler-malformed", ["map", "--out", "{root}/map.parquet", "--scheduler", "foo"],
     ["--scheduler", "foo", "port"]),
    ("map-joint-9", ["map", "--out", "{root}/map.parquet", "--moving-joints", "9"], ["--moving-joints", "[9]"]),
    ("reproduce-unknown-method", ["reproduce", "--out", "{root}/study", "--methods", "fastest"],
     ["--methods", "fastest", "conservative"]),
    ("reproduce-unknown-setting", ["reproduce", "--out", "{root}/study", "--settings", "s_9^acc"],
     ["--settings", "s_9^acc", "s_1^cruise"]),
    ("reproduce-one-gain", ["reproduce", "--out", "{root}/study", "--gains", "400"], ["--gains", "Kp,Kd"]),
    ("reproduce-out-under-a-file", ["reproduce", "--out", "{a_file}/study"], ["--out", "is a file"]),
    ("ssm-demo-delay-nan", ["ssm-demo", "--out", "{root}/ssm", "--trigger-delay", "nan"],
     ["--trigger-delay", "finite"]),
    ("no-subcommand", [], ["required"]),
]


def run(argv: list) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "modalbrake.cli", *argv], capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope="module")
def results(files) -> dict:
    """Every case, run in parallel (each is a fresh interpreter)."""
    def fill(arg: str) -> str:
        for key, path in files.items():
            arg = arg.replace("{" + key + "}", path)
        return arg

    argvs = {name: [fill(arg) for arg in argv] for name, argv, _ in CASES}
    with ThreadPoolExecutor(max_workers=4) as pool:
        return dict(zip(argvs, pool.map(run, argvs.values())))


@pytest.mark.parametrize("name, argv, words", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_and_exit_code_2(results, name, argv, words):
    result = results[name]
    assert "Traceback" not in result.stderr, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert result.returncode == 2, result.stderr
    assert lines[0].startswith("modalbrake"), lines[0]
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert result.stdout == ""


def test_nothing_is_written_when_input_is_refused(results, files):
    """The refused runs leave no output behind (the paths were checked, not created)."""
    import pathlib

    root = pathlib.Path(files["root"])
    assert not (root / "map.parquet").exists()
    assert not (root / "annexb").exists()
    assert not (root / "study").exists()
