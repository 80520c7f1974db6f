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


MODEL_TABLE = """-- Model-checked critical stop (times in us) --
 n  C++ med    worst  x med x worst calls  dynamic    worst robot.plan    worst Python ref    worst Py/C++  Ruckig   worst
 7    200.5    736.1   84.8   311.9  3.12    218.6    831.3      455.1   1604.6       1232     3712      6    2.36    3.00
 3     86.3    246.0  124.9   174.2  3.11    111.8    325.9      174.9    599.9        677     2894      8    0.69    1.41
Target, n = 7: ..."""


def test_the_readme_timing_table_takes_each_time_and_its_ratio_to_its_own_runs_ruckig():
    # The ratios are the benchmark's own (the median of its rounds'), not the medians' quotient.
    planner = results_page.table(results_page.BENCHMARKS["planner"], OUTPUT.replace(
        " 7 direct           0.74    7.49   23.25",
        " 7 direct           0.74    7.49   23.25   159.6    1.28   143.5  0.916    1.000   13.33   0.61  17.90").replace(
        " 7 critical        19.23   51.42   58.53",
        " 7 critical        19.23   51.42   58.53   149.4    1.28   143.5  0.997    1.000   13.33  12.40  40.00"))
    timing = results_page.readme_timing(planner, MODEL_TABLE, "the machine")
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.strip("|").split("|")[1:]]
            for line in timing.splitlines() if line.startswith("| `") or line.startswith("| the")}
    assert rows["`critical`, frozen M (C++)"] == ["19 us", "59 us", "12, 40 (5, 20)"]  # not 19.23 / 1.28
    assert rows["`direct`, frozen M (C++)"] == ["0.74 us", "23 us", "0.61, 18"]
    assert rows["`critical` with the Pinocchio model (C++ `ModelPass<7>`)"] == ["200 us", "736 us", "85, 312 (25, 75)"]
    assert rows["the same from Python (`robot.plan`)"] == ["455 us", "1605 us", ""]
    assert rows["the model pass written in Python (the reference)"][2] == "6 times the C++ median (20)"
    assert timing.startswith("<!-- results_page: readme_timing -->") and "the machine" in timing
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert "<!-- results_page: readme_timing -->" in readme


# -- the study's table and numbers (bench/study_page.py, bench/study_numbers.py) -----------

study_page = pytest.importorskip("bench.study_page")
study_numbers = pytest.importorskip("bench.study_numbers")

METHODS = ("conservative", "optimized", "orthant", "direct", "critical", "optimal")


def study_record(method, setting, **values):
    motion, phase = int(setting[2]), setting.split("^")[1]
    record = dict(method=method, setting=setting, motion=motion, phase=phase, success=True, attainment=1.0,
                  braking_time=0.1, planned_duration=0.101, kinematic_bound=0.09, ee_path_length=0.02,
                  computation_time=1e-4, rest_time_error=1e-5, ee_path_deviation=2e-5, tau_ratio=0.5,
                  dtau_ratio=0.9, dtau_compensated_ratio=0.9, planned_dtau_ratio=0.9, dtau_peak_time=0.05,
                  ddq_ratio=0.6)
    record.update(values)
    return record


def fake_study() -> dict:
    """Two settings; each method's two records differ where a row takes a range or a maximum."""
    acc = {m: study_record(m, "s_1^acc") for m in METHODS}
    dec = {m: study_record(m, "s_1^dec") for m in METHODS}
    acc["conservative"].update(attainment=0.46, braking_time=0.185, ee_path_length=0.5643, rest_time_error=-124e-6,
                               dtau_ratio=1.2095, ddq_ratio=0.635)
    dec["conservative"].update(attainment=0.3618, braking_time=0.707, ee_path_length=0.036, rest_time_error=50e-6,
                               dtau_ratio=0.95, ddq_ratio=0.6)
    acc["critical"].update(attainment=0.99955, dtau_ratio=0.9992, ddq_ratio=1.0021, rest_time_error=21.9e-6)
    dec["critical"].update(attainment=0.98718, dtau_ratio=0.998, ddq_ratio=0.99, rest_time_error=-3e-6,
                           ee_path_deviation=2.8e-5)
    acc["optimal"].update(computation_time=0.391)
    dec["optimal"].update(computation_time=0.674)
    return dict(methods=[dict(name=m, realtime=m != "optimal") for m in METHODS], records=[*acc.values(), *dec.values()],
                config=dict(settings=None, methods=None, intervals=100), wall_time=14.6,
                machine=dict(cpu="Example CPU", logical_cores=2, usable_cores=2, load_average=[1.5, 1.2, 0.9],
                             date="2026-12-22 08:36 UTC"))


README_TEXT = ("# x\n\n<!-- results_page: readme_study -->\nstale table\n"
               "| computation (bench) | 4.3 us | 15 us | 18 us | 0.74 us | 19 us | 0.2-0.7 s (IPOPT) |\n"
               "<!-- /results_page -->\n\nprose\n")


def table_cells(region: str) -> dict:
    """{row label: [cells]} of the table in a README region."""
    rows = [line.strip("|").split("|") for line in region.splitlines() if line.startswith("| ")]
    return {cells[0].strip(): [c.strip() for c in cells[1:]] for cells in rows}


def test_the_readme_table_takes_each_row_from_the_records():
    rows = table_cells(study_page.readme_table(fake_study(), README_TEXT))
    assert rows[""] == ["conservative", "optimized", "orthant", "direct", "critical", "optimal (NLP)"]
    assert rows["attainment T_optimal / T_method (simulated)"] == ["36-46 %", "100 %", "100 %", "100 %",
                                                                   "98.7-99.9 %", "100 %"]
    assert rows["the paper's Table 1"] == ["26-31 %", "43-51 %", "-", "-", "-", "100 %"]
    assert rows["braking time [s]"][0] == "0.185-0.707" and rows["braking time [s]"][1] == "0.100"
    assert rows["EE stopping distance (path) [m]"][0] == "0.036-0.564"
    assert rows["prediction: rest-time error / EE path deviation"][0] == "124 us / 0.02 mm"  # the largest |error|
    assert rows["prediction: rest-time error / EE path deviation"][4] == "22 us / 0.03 mm"
    assert rows["closed-loop torque rate / dtau_max"][0] == "1.21" and rows["closed-loop torque rate / dtau_max"][4] == "0.999"
    assert rows["closed-loop ddq / ddq_max"][0] == "0.64" and rows["closed-loop ddq / ddq_max"][4] == "1.002"
    # The benchmarks' cells of the computation row stay; its NLP cell is the study's solve time.
    assert rows["computation (bench)"] == ["4.3 us", "15 us", "18 us", "0.74 us", "19 us", "390-670 ms (IPOPT)"]
    assert list(rows)[:5] == ["", "attainment T_optimal / T_method (simulated)", "the paper's Table 1",
                              "braking time [s]", "EE stopping distance (path) [m]"]


def test_the_readme_region_names_the_run_and_replaces_the_old_one():
    doc = fake_study()
    new = results_page.fill(README_TEXT, {"readme_study": study_page.readme_table(doc, README_TEXT)})
    assert "stale table" not in new and new.count("| computation (bench)") == 1 and new.endswith("\n\nprose\n")
    assert "2026-12-22 08:36 UTC, CPU: Example CPU; 2 logical cores (2 usable); load average 1.50 1.20 0.90" in new
    assert "--quick" not in new
    doc["config"]["intervals"] = 40
    assert "`--quick` run" in study_page.readme_table(doc, README_TEXT)


def test_a_value_below_the_optimum_never_prints_as_the_optimum():
    assert study_numbers.percent_range(0.9871, 0.99955) == "98.7-99.9 %"
    assert study_numbers.percent_range(0.9018, 0.9721) == "90-97 %"
    assert study_numbers.percent_range(1.0, 1.0) == "100 %"
    assert study_numbers.ratio(0.9992) == "0.999" and study_numbers.ratio(1.0391) == "1.04"


def test_inline_numbers_are_rewritten_and_the_prose_kept():
    text = ("reaches <!-- study: attainment critical -->98-100 %<!-- /study --> of it; acc/dec "
            "<!-- study: acc_dec_ratio conservative motion=1 -->1.00<!-- /study -->.")
    records = fake_study()["records"]
    new = study_numbers.fill_numbers(text, records)
    assert new == ("reaches <!-- study: attainment critical -->98.7-99.9 %<!-- /study --> of it; acc/dec "
                   f"<!-- study: acc_dec_ratio conservative motion=1 -->{0.185 / 0.707:.2f}<!-- /study -->.")
    with pytest.raises(ValueError, match="no records of nosuch"):
        study_numbers.fill_numbers("<!-- study: attainment nosuch -->x<!-- /study -->", records)


def test_every_study_number_of_the_readme_and_the_docs_names_a_quantity():
    names = [name for page in study_page.NUMBER_PAGES for name in
             (m.group(2) for m in study_numbers.INLINE.finditer(page.read_text()))]
    assert len(names) > 20
    records = fake_study()["records"] + [study_record(m, s) for m in METHODS for s in ("s_2^acc", "s_2^dec")]
    for name in names:
        assert study_numbers.number(records, name) != "-", name


def test_the_docs_copy_the_reports_tables(tmp_path):
    doc = fake_study()
    report = ("# Braking study\n\nWall time.\n\n## Table 1, measured\n\n| feature | a |\n|---|---|\n| row | 1 % |\n\n"
              "## Per setting\n\n| setting | method |\n|---|---|\n| s_1^acc | a |\n\n## Comparison\n\n- not copied\n")
    (tmp_path / "study").mkdir()
    (tmp_path / "study" / "results.json").write_text(__import__("json").dumps(doc))
    (tmp_path / "study" / "report.md").write_text(report)
    readme, reproduce, other = tmp_path / "README.md", tmp_path / "reproduce.md", tmp_path / "other.md"
    readme.write_text(README_TEXT)
    reproduce.write_text("# R\n\n<!-- results_page: reproduce_report -->\nstale table\n<!-- /results_page -->\n\nprose\n")
    other.write_text("at most <!-- study: dtau_ratio critical -->0.99<!-- /study -->\n")
    written = study_page.write_study(tmp_path / "study", results_page.fill, readme, reproduce, (readme, other))
    assert set(written) == {readme, reproduce, other}
    copied = reproduce.read_text()
    assert "| row | 1 % |" in copied and "| s_1^acc | a |" in copied and "not copied" not in copied
    assert "stale table" not in copied and copied.endswith("<!-- /results_page -->\n\nprose\n")
    assert other.read_text() == "at most <!-- study: dtau_ratio critical -->0.999<!-- /study -->\n"
    assert "98.7-99.9 %" in readme.read_text()
