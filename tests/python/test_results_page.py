"""bench/results_page.py: the tables it takes from a benchmark's output and writes into
docs/results.md between their markers, the prose kept, and the README row it derives."""

from pathlib import Path

import pytest

results_page = pytest.importorskip("bench.results_page")

OUTPUT = """== modalbrake planner benchmark ==
CPU: Example CPU @ 2 GHz; 2 logical cores (2 usable); load average 1.50 1.20 0.90
settings line
-- C++ (bench_planner) --
 7 conservative     9.99    9.99    9.99
-- Side by side (C++ fixed-size instantiation; times in us, stop durations in ms) --
 n method         median     p99   worst
 7 conservative     4.32    5.34    4.81
 7 optimized       14.98   18.50   18.54
 7 orthant         18.07   26.29   22.92
 7 direct           0.74    7.49   23.25
 7 critical        19.23   51.42   58.53
 3 critical         4.40   20.05   26.37
worst = slowest state (its median over the repeats)
-- Details --
 7 critical        99.00   99.00   99.00
"""


def test_the_table_runs_from_its_first_line_to_its_last_and_no_further():
    table = results_page.table(results_page.BENCHMARKS["planner"], OUTPUT)
    lines = table.splitlines()
    assert lines[0].startswith("-- Side by side") and lines[-1].startswith("worst = slowest state")
    assert "9.99" not in table and "99.00" not in table  # the C++ table before it and the details after it


def test_the_page_gets_the_table_the_machine_and_keeps_its_prose():
    page = ("# Results\n\nprose before\n\n<!-- results_page: planner -->\nold header\n\n```text\nold table\n```\n"
            "<!-- /results_page -->\n\nprose after\n")
    bench = results_page.BENCHMARKS["planner"]
    new = results_page.fill(page, {"planner": results_page.region("planner", "the command", OUTPUT, bench, False)})
    assert new.startswith("# Results\n\nprose before\n\n") and new.endswith("\n\nprose after\n")
    assert "old table" not in new and "old header" not in new
    assert "CPU: Example CPU @ 2 GHz; 2 logical cores (2 usable); load average 1.50 1.20 0.90" in new
    assert "`the command`" in new and " 7 critical        19.23" in new and "--quick" not in new


def test_a_page_without_the_marker_is_refused():
    with pytest.raises(SystemExit, match="no marker for planner"):
        results_page.fill("# Results\n", {"planner": "x"})


def test_the_results_page_marks_every_benchmark_it_reports():
    page = (Path(__file__).resolve().parents[2] / "docs" / "results.md").read_text()
    assert set(results_page.MARKER.findall(page)) == set(results_page.BENCHMARKS)


def test_the_readme_row_takes_the_seven_joint_medians():
    planner = results_page.table(results_page.BENCHMARKS["planner"], OUTPUT)
    row = results_page.readme_row(planner, " n  C++ med    worst\n 7    199.9   1521.9\n 3     62.9    268.2")
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1:] == ["4.3 us", "15 us", "18 us", "0.74 us", "19 us; 200 us with the model"]
