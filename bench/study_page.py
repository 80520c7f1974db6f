"""What ``bench/results_page.py --study DIR`` writes from a run of the paper's study
(``modalbrake reproduce --out DIR``): the README's results table from DIR/results.json,
docs/reproduce.md's copy of the measured tables of DIR/report.md, and every inline study
number (:mod:`.study_numbers`) of the README and the docs.

The table's rows are the records' ranges over the settings; the paper's Table 1 row is the
paper's (``PAPER_TABLE1``), and the computation row's planner cells are the benchmarks'
(``results_page --readme`` writes them): only its NLP cell is the study's.
"""

from __future__ import annotations

import json
from pathlib import Path

from modalbrake.machine import described
from modalbrake.study.report import PAPER_TABLE1

from .common import ROOT
from .study_numbers import QUANTITIES, fill_numbers, percent_range, selected

README_TABLE = "readme_study"
REPORT_TABLES = "reproduce_report"
README = ROOT / "README.md"
REPRODUCE_PAGE = ROOT / "docs" / "reproduce.md"
#: Pages whose prose states study numbers inline.
NUMBER_PAGES = (README, REPRODUCE_PAGE, ROOT / "docs" / "results.md", ROOT / "docs" / "methods" / "direct.md")
#: The sections of report.md that docs/reproduce.md copies.
REPORT_SECTIONS = ("## Table 1, measured", "## Per setting")
#: The study as the pages report it: every setting, every method, the NLP on 100 intervals.
FULL_INTERVALS = 100

#: (label, quantity) of the README's rows from the records, in order; None marks where the
#: paper's row and the computation row go.
ROWS = (
    ("attainment T_optimal / T_method (simulated)", "attainment"),
    ("the paper's Table 1", None),
    ("braking time [s]", "braking_time"),
    ("EE stopping distance (path) [m]", "path_length"),
    ("computation", None),
    ("prediction: rest-time error / EE path deviation", ("rest_time_error", "path_deviation")),
    ("closed-loop torque rate / dtau_max", "dtau_ratio"),
    ("closed-loop ddq / ddq_max", "ddq_ratio"),
)


def load(study: Path) -> tuple:
    """(results.json as a dict, report.md's text) of the study written to ``study``."""
    return json.loads((study / "results.json").read_text()), (study / "report.md").read_text()


def methods_of(doc: dict) -> list:
    return [m["name"] for m in doc["methods"]]


def is_full(doc: dict) -> bool:
    config = doc["config"]
    return config["settings"] is None and config["methods"] is None and config["intervals"] == FULL_INTERVALS


def provenance(doc: dict) -> str:
    """When, where and how big the run was, for the line above what it measured."""
    machine = doc.get("machine") or {}
    where = f"{machine['date']}, {described(machine)} at its start" if machine else "an unrecorded date and machine"
    size = ("" if is_full(doc) else
            " (a partial or `--quick` run: a check of the script, not the study's numbers)")
    return f"a run of `modalbrake reproduce --out DIR`{size} on {where}; {doc['wall_time']:.1f} s for its jobs"


def cell(records: list, method: str, quantity) -> str:
    if isinstance(quantity, tuple):
        return " / ".join(cell(records, method, q) for q in quantity)
    return QUANTITIES[quantity].text(selected(records, [method]))


def paper_cell(method: str) -> str:
    paper = PAPER_TABLE1.get(method)
    return percent_range(*paper["attainment"]) if paper else "-"


def computation_row(doc: dict, old_row: str) -> str:
    """The README's computation row: its planner cells as they are (the benchmarks'), its
    last cell the NLP's solve time in this study."""
    solve = QUANTITIES["computation_time"].text(selected(doc["records"], ["optimal"]))
    return old_row.rsplit("|", 2)[0] + f"| {solve} (IPOPT) |"


def readme_table(doc: dict, readme: str) -> str:
    """The README's results region: where the numbers come from, then the table."""
    methods = methods_of(doc)
    old_computation = next(line for line in readme.splitlines() if line.startswith("| computation"))
    lines = ["| | " + " | ".join(f"{m} (NLP)" if m == "optimal" else m for m in methods) + " |",
             "|---|" + "---|" * len(methods)]
    for label, quantity in ROWS:
        if label == "computation":
            lines.append(computation_row(doc, old_computation))
        elif quantity is None:
            lines.append(f"| {label} | " + " | ".join(paper_cell(m) for m in methods) + " |")
        else:
            lines.append(f"| {label} | " + " | ".join(cell(doc["records"], m, quantity) for m in methods) + " |")
    return (f"<!-- results_page: {README_TABLE} -->\n"
            f"Written by `bench/results_page.py --study DIR` from DIR/results.json of {provenance(doc)}:\n\n"
            + "\n".join(lines) + "\n\n<!-- /results_page -->")


def report_section(report: str, heading: str) -> str:
    """The body of ``heading``'s section of report.md, up to the next heading."""
    lines = report.splitlines()
    if heading not in lines:
        raise SystemExit(f"results_page: the study's report.md has no section {heading!r}")
    start = lines.index(heading) + 1
    end = next((i for i in range(start, len(lines)) if lines[i].startswith("## ")), len(lines))
    return "\n".join(lines[start:end]).strip("\n")


def report_tables(doc: dict, report: str) -> str:
    """docs/reproduce.md's measured region: report.md's Table 1 and per-setting sections."""
    body = "\n\n".join(f"**{heading[3:]}** (report.md)\n\n{report_section(report, heading)}"
                       for heading in REPORT_SECTIONS)
    return (f"<!-- results_page: {REPORT_TABLES} -->\n"
            f"Copied by `bench/results_page.py --study DIR` from DIR/report.md of {provenance(doc)}.\n\n"
            f"{body}\n<!-- /results_page -->")


def write_study(study: Path, fill, readme: Path = README, reproduce: Path = REPRODUCE_PAGE,
                number_pages=NUMBER_PAGES) -> list:
    """Writes the README's table, docs/reproduce.md's tables and every inline study number
    of ``number_pages`` from the study in ``study``; ``fill(page, regions, path)`` replaces
    marked regions. Returns the pages it changed."""
    doc, report = load(study)
    regions = {readme: {README_TABLE: readme_table(doc, readme.read_text())},
               reproduce: {REPORT_TABLES: report_tables(doc, report)}}
    written = []
    for page in dict.fromkeys((*regions, *number_pages)):
        text = page.read_text()
        new = fill_numbers(fill(text, regions.get(page, {}), page), doc["records"])
        if new != text:
            page.write_text(new)
            written.append(page)
    return written
