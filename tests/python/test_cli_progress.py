"""Phases that take seconds say so on stderr first, and only there: stdout stays the result
(JSON stays parseable), and ``--no-progress`` silences them."""

import json

from modalbrake.cli import main


def test_optimal_announces_the_nlp_build(capsys):
    assert main(["optimal", "--intervals", "8", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["intervals"] == 8
    assert captured.err.splitlines() == ["modalbrake optimal: building the NLP (8 intervals, 3 joints; "
                                         "CasADi takes seconds)"]


def test_optimal_without_progress_is_silent(capsys):
    assert main(["optimal", "--intervals", "8", "--json", "--no-progress"]) == 0
    assert capsys.readouterr().err == ""


def test_reproduce_announces_simulation_and_writing(tmp_path, capsys):
    out = tmp_path / "study"
    assert main(["reproduce", "--out", str(out), "--quick", "--methods", "direct", "--settings", "s_1^cruise",
                 "--workers", "1"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("modalbrake reproduce:")]
    assert lines == ["modalbrake reproduce: simulating the study",
                     f"modalbrake reproduce: writing the report and figures to {out}"]
    assert (out / "report.md").is_file()
