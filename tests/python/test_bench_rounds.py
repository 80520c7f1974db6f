"""bench/common.py's rounds: the C++ timing and its peer's taken in turn, their summaries
combined and each ratio the median of the rounds' own."""

import pytest

common = pytest.importorskip("bench.common")


def test_the_summary_over_rounds_takes_the_median_time_and_the_largest_single_call():
    rounds = [[{"operation": "plan/critical", "median_us": "10", "worst_state_us": "40", "max_call_us": "90",
                "calls": "100"}],
              [{"operation": "plan/critical", "median_us": "30", "worst_state_us": "20", "max_call_us": "50",
                "calls": "100"}],
              [{"operation": "plan/critical", "median_us": "20", "worst_state_us": "60", "max_call_us": "70",
                "calls": "100"}]]
    (row,) = common.over_rounds(rounds)
    assert float(row["median_us"]) == 20.0 and float(row["worst_state_us"]) == 40.0
    assert float(row["max_call_us"]) == 90.0
    assert row["operation"] == "plan/critical" and row["calls"] == "100"


def test_the_ratio_is_the_median_of_each_rounds_own_not_the_quotient_of_the_medians():
    # A slow round slows both: its ratio stays what the others' are.
    assert common.ratio_over_rounds([10.0, 20.0, 30.0], [1.0, 1.0, 10.0]) == pytest.approx(10.0)  # medians: 20 / 1


def test_the_repeats_are_shared_over_the_rounds_and_each_round_times_at_least_one():
    assert common.round_share(20, 5) == 4 and common.round_share(21, 5) == 5 and common.round_share(3, 5) == 1
