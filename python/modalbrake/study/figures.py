"""Figures of the braking study (paper Figs. 5-8 and the predicted end-effector path), PNG."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from .config import FIG8_SETTING, OPTIMAL, study_robot

#: File names of the figures.
FIGURES = {
    "fig5": "fig5_reference_motions.png",
    "fig6": "fig6_braking_and_computation_times.png",
    "fig7": "fig7_time_vs_distance.png",
    "fig8": "fig8_torques_velocities_s1_cruise.png",
    "ee_path": "fig_ee_path_predicted_vs_simulated.png",
}

_JOINTS = (1, 2, 4)


def _label(setting: str) -> str:
    """'s_1^acc' -> mathtext '$s_1^{acc}$'."""
    base, phase = setting.split("^")
    return f"${base}^{{{phase}}}$"


def _colors(methods):
    cycle = ["tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive"]
    out, i = {}, 0
    for m in methods:
        if m == OPTIMAL:
            out[m] = "black"
        else:
            out[m] = cycle[i % len(cycle)]
            i += 1
    return out


#: Line styles and widths in the order of the methods: methods whose curves coincide
#: (optimized and orthant, critical and the optimum) stay visible, a thin one over a wide one.
_LINES = [("-", 2.6), ("--", 2.2), (":", 1.8), ("-.", 1.5), ("-", 1.1), ((0, (1, 1)), 0.9), ("--", 0.7)]


def method_lines(methods) -> dict:
    """{method: (colour, line style, width)}, each method its own."""
    colors = _colors(methods)
    return {m: (colors[m],) + _LINES[i % len(_LINES)] for i, m in enumerate(methods)}


#: The brake trigger's line: a colour no method has.
_TRIGGER = dict(color="0.45", ls=(0, (4, 2, 1, 2)), lw=1.0, label="brake trigger")


def fit_to_limit(ax, values, limit: float, unit: str, lower: Optional[float] = None) -> None:
    """Y axis fitted to ``values``; each of the limits ``limit`` and ``lower`` (default
    -limit) drawn where it is near the data (the axis then reaches it; the line's gid is
    "limit"), else named at the bottom edge as off scale."""
    lower = -limit if lower is None else lower
    lo, hi = (float(np.nanmin(values)), float(np.nanmax(values))) if np.size(values) else (lower, limit)
    span = max(hi - lo, 1e-6 * (limit - lower))
    lo, hi = lo - 0.08 * span, hi + 0.08 * span
    off_scale = []
    for bound in (limit, lower):
        if lo - 0.6 * span <= bound <= hi + 0.6 * span:
            ax.axhline(bound, color="red", ls="--", lw=0.8, gid="limit")
            lo, hi = min(lo, bound - 0.04 * span), max(hi, bound + 0.04 * span)
        else:
            off_scale.append(f"{bound:+g}")
    if off_scale:
        ax.text(0.99, 0.02, f"limit {' / '.join(off_scale)} {unit} off scale", transform=ax.transAxes, ha="right",
                va="bottom", fontsize=7, color="red")
    ax.set_ylim(lo, hi)


def draw_figures(result, out) -> dict:
    """Draws every figure into directory ``out``; returns {key: path}."""
    import matplotlib

    matplotlib.use("Agg")
    out = Path(out)
    paths = {}
    for key, draw in (("fig5", _fig5), ("fig6", _fig6), ("fig7", _fig7), ("fig8", _fig8), ("ee_path", _ee_path)):
        path = out / FIGURES[key]
        if draw(result, path):
            paths[key] = path
    return paths


def _save(fig, title: str, path, rect=(0, 0, 1, 1)) -> bool:
    """Titles, lays out and writes ``fig`` as ``path``, then frees it; True: it was drawn."""
    import matplotlib.pyplot as plt

    fig.suptitle(title)
    fig.tight_layout(rect=rect)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def _fig5(result, path) -> bool:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(result.motions), figsize=(5.5 * len(result.motions), 3.6), squeeze=False)
    for i, (motion, ax) in enumerate(zip(result.motions, axes[0]), start=1):
        ts = np.linspace(0.0, motion.t_end + 0.1, 800)
        dq = motion.sample_many(ts)[1]
        for j in range(dq.shape[1]):
            ax.plot(ts, dq[:, j], lw=2.4 - 0.6 * j, ls=("-", "--", ":")[j % 3], label=f"joint {_JOINTS[j]}")
        for s in result.settings:
            if s.motion == i:
                ax.axvline(s.trigger_time, color="purple", lw=1.2)
                ax.text(s.trigger_time, ax.get_ylim()[1] * 0.97, _label(s.name), color="purple",
                        ha="center", va="top", fontsize=10, backgroundcolor="white")
        ax.set_title(motion.name)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("reference dq [rad/s]")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower center", fontsize=8)
    return _save(fig, "Fig. 5: reference motions and brake triggers", path)


def _fig6(result, path) -> bool:
    import matplotlib.pyplot as plt

    names = [s.name for s in result.settings]
    colors = _colors(result.methods)
    width = 0.8 / max(1, len(result.methods))
    fig, (ax_t, ax_c) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    x = np.arange(len(names))
    for i, m in enumerate(result.methods):
        bt = [_value(result.record(s, m), "braking_time") for s in names]
        ct = [_value(result.record(s, m), "computation_time") for s in names]
        offset = (i - (len(result.methods) - 1) / 2) * width
        ax_t.bar(x + offset, bt, width, color=colors[m], label=m)
        ax_c.bar(x + offset, ct, width, color=colors[m], label=m)
    ax_t.set_ylabel("braking time [s]")
    ax_t.legend(fontsize=8, ncol=len(result.methods))
    ax_t.grid(axis="y", alpha=0.3)
    ax_c.set_yscale("log")
    ax_c.set_ylabel("computation time [s]")
    ax_c.axhline(result.config.dt, color="red", ls="--", lw=1)
    ax_c.text(x[-1] + 0.45, result.config.dt, "control period", color="red", ha="right", va="bottom", fontsize=8)
    ax_c.grid(axis="y", alpha=0.3)
    ax_c.set_xticks(x, [_label(n) for n in names])
    return _save(fig, "Fig. 6: braking (simulated) and computation times per setting", path)


def _fig7(result, path) -> bool:
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    colors = _colors(result.methods)
    markers = {"acc": "^", "cruise": "o", "dec": "v"}
    motions = sorted({s.motion for s in result.settings})
    fig, axes = plt.subplots(1, len(motions), figsize=(5.5 * len(motions), 4.5), squeeze=False)
    for ax, motion in zip(axes[0], motions):
        for i, m in enumerate(result.methods):
            size = max(20, 130 - 30 * i)  # shrinking markers: methods with equal results stay visible
            for s in result.settings:
                r = result.record(s.name, m)
                if s.motion != motion or r is None or not r.get("success"):
                    continue
                ax.scatter(r["braking_time"], r["ee_path_length"], color=colors[m], marker=markers.get(s.phase, "s"),
                           s=size, zorder=3 + i, edgecolors="white", linewidths=0.5)
        ax.set_title(result.motions[motion - 1].name)
        ax.set_xlabel("braking time (simulated) [s]")
        ax.set_ylabel("end-effector stopping distance (path length) [m]")
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
    handles = [Line2D([], [], color=colors[m], marker="s", ls="", label=m) for m in result.methods]
    handles += [Line2D([], [], color="gray", marker=mk, ls="", label=f"trigger in {ph}") for ph, mk in markers.items()]
    axes[0, 0].legend(handles=handles, fontsize=8)
    return _save(fig, "Fig. 7: braking time and stopping distance per setting", path)


def _fig8_runs(result) -> dict:
    """The series of every method at the Fig. 8 setting that has one."""
    runs = {m: result.series.get((FIG8_SETTING, m)) for m in result.methods}
    return {m: s for m, s in runs.items() if s is not None}


def _fig8(result, path) -> bool:
    import matplotlib.pyplot as plt

    runs = _fig8_runs(result)
    if not runs:
        return False
    limits = study_robot().limits
    lines = method_lines(result.methods)
    dofs = next(iter(runs.values()))["dq"].shape[1]
    rows = (("tau_J", "tau_J [Nm]", limits.tau_max, "Nm"),
            ("dtau_J", "dtau_J/dt [Nm/s]", limits.dtau_max, "Nm/s"),
            ("dq", "dq [rad/s]", limits.dq_max, "rad/s"))
    fig, axes = plt.subplots(len(rows), dofs, figsize=(4.2 * dofs, 8.5), sharex=True, squeeze=False)
    for j in range(dofs):
        for row, (key, label, limit, unit) in enumerate(rows):
            ax, drawn = axes[row, j], []
            for m, s in runs.items():
                color, style, width = lines[m]
                t, y = _fig8_series(s, key, j)
                ax.plot(t, y, color=color, ls=style, lw=width, label=m, drawstyle="steps-post" if key != "dq" else
                        "default")
                drawn.append(y[t >= _FIG8_FROM])
            fit_to_limit(ax, np.concatenate(drawn), float(limit[j]), unit)
            ax.axvline(0.0, **_TRIGGER)
            ax.set_ylabel(f"joint {_JOINTS[j]}: {label}")
            ax.grid(alpha=0.3)
        axes[-1, j].set_xlabel("time since trigger [s]")
        axes[0, j].set_xlim(_FIG8_FROM, max(float(s["t"][-1]) for s in runs.values()))
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=9)
    return _save(fig, f"Fig. 8: joint torques, torque rates and velocities, setting {_label(FIG8_SETTING)}; "
                 "red dashed: limits", path, rect=(0, 0.04, 1, 1))


#: Fig. 8 starts this long before the trigger [s].
_FIG8_FROM = -0.1


def _fig8_series(series, key: str, joint: int) -> tuple:
    """(t, values) of one joint: the commanded torque, its rate per control cycle (the
    difference of consecutive commands over the period, as a torque interface's rate
    limiter sees it), or the velocity."""
    t = np.asarray(series["t"])
    if key != "dtau_J":
        return t, np.asarray(series[key])[:, joint]
    tau = np.asarray(series["tau_J"])[:, joint]
    return t[1:], np.diff(tau) / np.diff(t)


def _ee_path(result, path) -> bool:
    import matplotlib.pyplot as plt

    runs = _fig8_runs(result)
    if not runs:
        return False
    colors = _colors(result.methods)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for m, s in runs.items():
        p, pp = s["ee_position"], s["predicted_ee"]
        for ax, (a, b) in zip(axes[:2], ((0, 1), (0, 2))):
            ax.plot(p[:, a], p[:, b], color=colors[m], lw=2.5, alpha=0.5, label=f"{m} simulated")
            ax.plot(pp[:, a], pp[:, b], color=colors[m], lw=1, ls="--", label=f"{m} predicted")
            ax.plot(pp[-1, a], pp[-1, b], "x", color=colors[m])
        predicted = np.array([np.interp(s["ee_t"], s["predicted_t"], pp[:, i]) for i in range(3)]).T
        deviation = np.linalg.norm(p - predicted, axis=1)
        axes[2].semilogy(s["ee_t"], np.maximum(deviation, 1e-12), color=colors[m], label=m)
    for ax, (a, b) in zip(axes[:2], (("x", "y"), ("x", "z"))):
        ax.set_xlabel(f"{a} [m]")
        ax.set_ylabel(f"{b} [m]")
        ax.axis("equal")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[2].set_xlabel("time since trigger [s]")
    axes[2].set_ylabel("|p_simulated - p_predicted| [m]")
    axes[2].grid(alpha=0.3)
    axes[2].legend(fontsize=8)
    return _save(fig, f"End-effector path from the trigger, setting {_label(FIG8_SETTING)}: predicted at the "
                 "trigger (eq. 18, dashed, x = predicted rest) and simulated (solid)", path)


def _value(record, key) -> float:
    if record is None or not record.get("success") or record.get(key) is None:
        return float("nan")
    return float(record[key])
