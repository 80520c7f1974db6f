"""The figure of ``modalbrake plan --plot``: the planned stops of one state against the limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .plan_torques import plan_torques

#: The grid the plans are drawn on [s] at the coarsest (1 kHz, a robot's control rate); a
#: stop shorter than a second gets ``MIN_SAMPLES`` samples.
GRID = 1e-3
MIN_SAMPLES = 1000

#: The rows of joint panels, top to bottom: speed, acceleration, bounded torque, rate of the
#: rate-limited torque.
ROWS = ("dq", "ddq", "tau", "dtau")

#: The torque tau_min/tau_max bound and the torque dtau_max bounds the rate of, per torque
#: interface, as axis labels.
_TORQUE_LABELS = {
    "actuator": (r"\tau_{J}", r"\dot\tau_{J}"),
    "without_gravity": (r"\tau_{J}", r"\frac{d}{dt}(\tau_J - g)"),
    "compensated": (r"(M\ddot q)", r"\frac{d}{dt}(M\ddot q)"),
}


def stop_times(plan) -> np.ndarray:
    """Trigger to rest on ``GRID`` or finer, rest included [s]."""
    T = plan.duration
    if T <= 0:
        return np.zeros(1)
    return np.linspace(0.0, T, max(MIN_SAMPLES, int(np.ceil(T / GRID))) + 1)


def plan_figure(robot, plans):
    """(Figure, axes) of the planned stops: per joint (columns) the joint velocity,
    acceleration, bounded torque and rate of the rate-limited torque of every stop against
    their limits, with the robot's model along the stop (:func:`plan_torques`), and below
    them the end-effector path (x-y and x-z, start and rest marked) and speed.
    ``plans`` is [(method, BrakePlan, Prediction)], as ``modalbrake plan`` makes them;
    ``axes`` is {"dq", "ddq", "tau", "dtau": [one per joint], "ee_xy", "ee_xz", "ee_speed"}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .study.figures import fit_to_limit, method_lines

    lines = method_lines([method for method, _, _ in plans])
    L, n = robot.limits, robot.dofs
    tau_symbol, rate_symbol = _TORQUE_LABELS[L.torque_interface]
    rows = {"dq": (L.dq_max, None, "rad/s", r"\dot q"),
            "ddq": (L.ddq_max, None, "rad/s$^2$", r"\ddot q"),
            "tau": (L.tau_max, L.tau_min, "Nm", tau_symbol),
            "dtau": (L.dtau_max, None, "Nm/s", rate_symbol)}
    series = {method: _series(robot, plan) for method, plan, _ in plans}
    fig = plt.figure(figsize=(3.2 * n + 1.0, 13.0), layout="constrained")
    grid = fig.add_gridspec(len(ROWS) + 1, n)
    axes = {key: [] for key in ROWS}
    for row, key in enumerate(ROWS):
        upper, lower, unit, symbol = rows[key]
        for j in range(n):
            ax = fig.add_subplot(grid[row, j])
            for method, (t, values) in series.items():
                color, ls, lw = lines[method]
                ax.plot(t, values[key][:, j], color=color, ls=ls, lw=lw, label=method)
            fit_to_limit(ax, np.concatenate([values[key][:, j] for _, values in series.values()]), float(upper[j]),
                         unit, None if lower is None else float(lower[j]))
            joint = robot.moving_joints[j]
            ax.set_title(f"joint {joint}", fontsize=9)
            ax.set_ylabel(f"${symbol}_{{{joint}}}$ [{unit}]" if key in ("dq", "ddq") else f"${symbol}$ [{unit}]")
            ax.grid(alpha=0.3)
            axes[key].append(ax)
    for ax in axes[ROWS[-1]]:
        ax.set_xlabel("time after the trigger [s]")
    bottom = grid[len(ROWS), :].subgridspec(1, 3)
    axes.update(ee_xy=fig.add_subplot(bottom[0]), ee_xz=fig.add_subplot(bottom[1]), ee_speed=fig.add_subplot(bottom[2]))
    _draw_ee(axes, plans, lines)
    labels = [f"{method}: stop {plan.duration:.3f} s; peak/limit {_peaks(robot, series[method][1])}"
              for method, plan, _ in plans]
    columns = max(1, min(len(plans), int(fig.get_figwidth() / 4.6)))
    flagged = sorted({flag for _, plan, _ in plans for flag in plan.flags})
    title = [f"planned stops of {robot.name}, joints {list(robot.moving_joints)}; torques on the robot's model "
             f"along each stop (torque interface {L.torque_interface})",
             "red dashed: the limits; peak/limit > 1: a limit exceeded"] + ([f"flags: {', '.join(flagged)}"]
                                                                          if flagged else [])
    # The title heads the legend: constrained layout places an outside legend over a suptitle.
    fig.legend([axes["dq"][0].lines[i] for i in range(len(plans))], labels, loc="outside upper center",
               ncol=columns, fontsize=8, title="\n".join(title), title_fontsize=10, frameon=False)
    return fig, axes


def draw_plans(robot, plans, path: Path) -> Path:
    """:func:`plan_figure` as one PNG at ``path``."""
    import matplotlib.pyplot as plt

    fig, _ = plan_figure(robot, plans)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _series(robot, plan) -> tuple:
    """(t, {row key: (len(t), dofs)}) of one plan on :func:`stop_times`."""
    t = stop_times(plan)
    s, torques = plan.sample_many(t), plan_torques(robot, plan, t)
    return t, {"dq": s.dq, "ddq": s.ddq, "tau": torques.bounded, "dtau": torques.rate}


def _peaks(robot, values: dict) -> str:
    """The largest ratio of each row's values to its limits, over joints and time."""
    L = robot.limits
    ratios = {"dq": np.abs(values["dq"]) / L.dq_max, "ddq": np.abs(values["ddq"]) / L.ddq_max,
              "tau": np.maximum(values["tau"] / L.tau_max, values["tau"] / L.tau_min),
              "dtau": np.abs(values["dtau"]) / L.dtau_max}
    return ", ".join(f"{key} {float(ratios[key].max()):.2f}" for key in ROWS)


def _draw_ee(axes: dict, plans, lines: dict) -> None:
    """The end-effector path of every prediction in x-y and x-z, its start (the trigger)
    and each rest marked, and its speed."""
    from matplotlib.lines import Line2D

    for method, _, pred in plans:
        color, ls, lw = lines[method]
        p = pred.ee_position
        for key, (a, b) in (("ee_xy", (0, 1)), ("ee_xz", (0, 2))):
            axes[key].plot(p[:, a], p[:, b], color=color, ls=ls, lw=lw, label=method)
            axes[key].plot(p[-1, a], p[-1, b], "x", color=color, ms=8, mew=2)
        axes["ee_speed"].plot(pred.t, np.linalg.norm(pred.ee_velocity, axis=1), color=color, ls=ls, lw=lw,
                              label=method)
    start = plans[0][2].ee_position[0]
    for key, (a, b), names in (("ee_xy", (0, 1), "xy"), ("ee_xz", (0, 2), "xz")):
        ax = axes[key]
        ax.plot(start[a], start[b], "o", color="black", ms=7, mfc="none", mew=1.5, label="start (trigger)")
        ax.set_xlabel(f"end effector {names[0]} [m]")
        ax.set_ylabel(f"end effector {names[1]} [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    rest = Line2D([], [], marker="x", ms=8, mew=2, color="0.35", ls="none", label="rest, in its method's colour")
    axes["ee_xy"].legend(handles=[axes["ee_xy"].lines[-1], rest], fontsize=7)
    axes["ee_speed"].set_xlabel("time after the trigger [s]")
    axes["ee_speed"].set_ylabel("end-effector speed [m/s]")
    axes["ee_speed"].grid(alpha=0.3)
