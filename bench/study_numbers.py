"""The study's numbers as the README and the docs state them, each by name: one quantity of
the records of some methods (a range over the settings, or the largest), formatted as the
pages print it.

A page states a number of the study inline, between two comments that name it:

    reaches <!-- study: attainment critical -->98.7-99.9 %<!-- /study --> of the optimum

and :func:`fill_numbers` rewrites what stands between them from a study's results.json, so
that no sentence restates an older run. A name is ``QUANTITY METHOD[,METHOD...]``, optionally
followed by ``motion=K`` (the records of reference motion K only); the records of the listed
methods are pooled.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Callable

INLINE = re.compile(r"(<!-- study: ([^>]*?) -->)(.*?)(<!-- /study -->)", re.S)


# -- formats ------------------------------------------------------------------------------

def significant(value: float, digits: int) -> str:
    """``value`` rounded to ``digits`` significant digits, without an exponent."""
    return f"{float(f'{value:.{digits}g}'):g}"


def percent_range(low: float, high: float) -> str:
    """"36-46 %" for fractions of an optimum: whole percents, one decimal when a value lies
    within 2 % of the optimum (whole percents would not tell it from the optimum); a value
    below 1 never prints as 100 %."""
    decimals = 1 if any(0.98 <= v < 1.0 for v in (low, high)) else 0
    step = 10.0 ** -decimals

    def cell(v):
        shown = round(100.0 * v, decimals)
        return f"{min(shown, 100.0 - step) if v < 1.0 else shown:.{decimals}f}"

    return f"{cell(low)} %" if cell(low) == cell(high) else f"{cell(low)}-{cell(high)} %"


def ratio(value: float) -> str:
    """A ratio to a limit: two decimals, three within 0.005 of 1 (so that it shows which
    side of the limit it is on)."""
    return f"{value:.3f}" if abs(value - 1.0) < 0.005 else f"{value:.2f}"


def number_range(fmt: Callable[[float], str]) -> Callable[[float, float], str]:
    """"a-b" of ``fmt`` (one value when both print the same)."""
    def cell(low, high):
        a, b = fmt(low), fmt(high)
        return a if a == b else f"{a}-{b}"
    return cell


def seconds_range(low: float, high: float) -> str:
    """A range of durations, both in the unit of the larger: "98-110 us", "0.39-0.67 s"."""
    scale, unit = next((s, u) for s, u in ((1.0, "s"), (1e-3, "ms"), (1e-6, "us")) if high >= s or u == "us")
    return number_range(lambda v: significant(v / scale, 2))(low, high) + f" {unit}"


def microseconds(value: float) -> str:
    """Whole microseconds, two significant digits below 10 us."""
    us = value * 1e6
    return f"{us:.0f} us" if us >= 10 else f"{significant(us, 2)} us"


def millimetres(value: float) -> str:
    return f"{value * 1e3:.2f} mm"


# -- quantities ---------------------------------------------------------------------------

def acc_dec_ratios(records: list) -> list:
    """T(acc) / T(dec) of each method and motion: the mid-acceleration against the
    mid-deceleration trigger, which see the same speed."""
    ratios = []
    for method, motion in sorted({(r["method"], r["motion"]) for r in records}):
        phase = {r["phase"]: r["braking_time"] for r in records if (r["method"], r["motion"]) == (method, motion)}
        if "acc" in phase and "dec" in phase:
            ratios.append(phase["acc"] / phase["dec"])
    return ratios


def optimum_above_kinematic_bound(records: list) -> list:
    """How much longer each stop lasts than the kinematic bound max_j |dq_j| / ddq_max_j."""
    return [r["braking_time"] / r["kinematic_bound"] - 1.0 for r in records if r["kinematic_bound"] > 0]


def peak_torque_rate_instants(records: list) -> list:
    """t / T at which the applied torque rate peaked, in the stops that exceed its limit."""
    return [r["dtau_peak_time"] / r["planned_duration"] for r in records if r["dtau_ratio"] > 1.0 + 1e-3]


def rest_before_plan_end(records: list) -> list:
    """How long before the planned duration the simulated rest (the 1e-3 rad/s threshold) is reached."""
    return [r["planned_duration"] - r["braking_time"] for r in records]


def field(key: str) -> Callable[[list], list]:
    return lambda records: [r[key] for r in records if r.get(key) is not None]


@dataclass(frozen=True)
class Quantity:
    """The values a quantity takes over some records, and how the pages state them:
    ``largest`` gives the largest magnitude, else the range."""

    values: Callable[[list], list]
    cell: Callable
    largest: bool = False

    def text(self, records: list) -> str:
        values = self.values(records)
        if not values:
            return "-"
        if self.largest:
            return self.cell(max(abs(v) for v in values))
        return self.cell(min(values), max(values))


QUANTITIES = {
    "attainment": Quantity(field("attainment"), percent_range),
    "braking_time": Quantity(field("braking_time"), number_range("{:.3f}".format)),
    "path_length": Quantity(field("ee_path_length"), number_range("{:.3f}".format)),
    "computation_time": Quantity(field("computation_time"), seconds_range),
    "rest_time_error": Quantity(field("rest_time_error"), microseconds, largest=True),
    "path_deviation": Quantity(field("ee_path_deviation"), millimetres, largest=True),
    "tau_ratio": Quantity(field("tau_ratio"), ratio, largest=True),
    "dtau_ratio": Quantity(field("dtau_ratio"), ratio, largest=True),
    "dtau_ratio_range": Quantity(field("dtau_ratio"), number_range(ratio)),
    "dtau_compensated_ratio": Quantity(field("dtau_compensated_ratio"), ratio, largest=True),
    "planned_dtau_ratio": Quantity(field("planned_dtau_ratio"), ratio, largest=True),
    "dtau_peak_at": Quantity(peak_torque_rate_instants, number_range("{:.2f}".format)),
    "rest_before_plan_end": Quantity(rest_before_plan_end, seconds_range),
    "ddq_ratio": Quantity(field("ddq_ratio"), ratio, largest=True),
    "acc_dec_ratio": Quantity(acc_dec_ratios, number_range("{:.2f}".format)),
    "above_kinematic_bound": Quantity(optimum_above_kinematic_bound,
                                      lambda low, high: number_range(lambda v: f"{100 * v:.0f}")(low, high) + " %"),
}


def selected(records: list, methods, motion=None) -> list:
    """The successful records of ``methods`` (of reference motion ``motion`` if given)."""
    return [r for r in records if r.get("success") and r["method"] in methods
            and (motion is None or r["motion"] == motion)]


def number(records: list, name: str) -> str:
    """The text of the number ``name`` ("QUANTITY METHOD[,METHOD] [motion=K]") over ``records``."""
    words = name.split()
    if len(words) not in (2, 3) or words[0] not in QUANTITIES:
        raise ValueError(f"study number {name!r}: expected 'QUANTITY METHOD[,METHOD...] [motion=K]' with a "
                         f"quantity of {', '.join(QUANTITIES)}")
    methods = words[1].split(",")
    motion = None
    if len(words) == 3:
        key, _, value = words[2].partition("=")
        if key != "motion" or not value.isdigit():
            raise ValueError(f"study number {name!r}: the third word is motion=K")
        motion = int(value)
    known = {r["method"] for r in records}
    if set(methods) - known:
        raise ValueError(f"study number {name!r}: no records of {', '.join(sorted(set(methods) - known))}")
    return QUANTITIES[words[0]].text(selected(records, methods, motion))


def fill_numbers(text: str, records: list) -> str:
    """``text`` with every inline study number rewritten from ``records``."""
    return INLINE.sub(lambda m: m.group(1) + number(records, m.group(2)) + m.group(4), text)
