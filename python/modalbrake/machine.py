"""The machine a measurement runs on: CPU model, cores, load average and the UTC date.

A number in the docs is stated with the machine and the date it was measured on; the
study records this in results.json and the benchmarks print it at their start. The load
average says how much other work shared the cores, which moves every timing.
"""

from __future__ import annotations

import datetime
import os
from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo, or "unknown CPU" where there is none."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"


def machine() -> dict:
    """This machine now: ``cpu``, ``logical_cores``, ``usable_cores`` (this process's
    affinity), ``load_average`` (1, 5, 15 min) and ``date`` (UTC, ISO 8601 to the minute)."""
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return dict(cpu=cpu_model(), logical_cores=os.cpu_count(), usable_cores=usable, load_average=load, date=date)


def described(m: dict) -> str:
    """``m`` (from :func:`machine`) as one line: "CPU: ...; N logical cores (K usable);
    load average a b c"."""
    load = " ".join(f"{x:.2f}" for x in m["load_average"]) if m.get("load_average") else "unknown"
    return f"CPU: {m['cpu']}; {m['logical_cores']} logical cores ({m['usable_cores']} usable); load average {load}"
