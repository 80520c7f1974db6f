"""bench/attainment_report.py's --losses listing: the states where a method stays below
the target, with its entry's share of the stop and every frozen-M row there."""

import numpy as np
import pytest

report = pytest.importorskip("bench.attainment_report")
settings = pytest.importorskip("bench.attainment_settings")


def test_the_listing_names_each_state_below_the_target_and_counts_what_each_frozen_row_recovers(capsys):
    rows = [report.MethodRow("critical", np.array([0.99, 0.95, 0.90, 0.98]),
                             entry_share=np.array([0.01, 0.2, 0.3, np.nan])),
            report.MethodRow("Ruckig", np.array([1.0, 1.0, 1.0, 1.0])),
            report.MethodRow("crit., frozen", np.array([0.99, 0.96, 0.97, 0.98]), frozen=True),
            report.MethodRow("frozen LP 40", np.array([0.99, 0.985, 0.99, 0.99]), frozen=True)]
    result = report.SettingResult(settings.setting("ur5", None, 0.0, 4), 6, "actuator", np.array([3, 5, 8, 13]),
                                  0, 0, 0, rows)
    report.print_losses(result, "critical")
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "critical below 97% on 2 of 4 states; T_opt / T there:"
    assert lines[1:3] == ["  #5: critical 0.950 (entry 20.0% of the stop), crit., frozen 0.960, frozen LP 40 0.985",
                          "  #8: critical 0.900 (entry 30.0% of the stop), crit., frozen 0.970, frozen LP 40 0.990"]
    assert lines[3:5] == ["  crit., frozen at or above 97% on 1 of them", "  frozen LP 40 at or above 97% on 2 of them"]
    # The direct plan (NaN) is left out of the median of the states at or above.
    assert lines[5] == "  the entry's median share of the critical stops: 25.0% below 97%, 1.0% at or above"
