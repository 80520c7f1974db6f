"""The figure of ``modalbrake plan --plot``: the planned stops of one state against the limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: Samples per stop drawn (the plans are exact at every time: no prediction grid is needed).
SAMPLES = 400


def draw_plans(robot, plans, path: Path) -> Path:
    """One PNG: per joint (columns), the joint velocity and acceleration of every planned
    stop against +-dq_max and +-ddq_max, and below them the end-effector speed of each.
    ``plans`` is [(method, BrakePlan, Prediction)], as ``modalbrake plan`` makes them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .study.figures import fit_to_limit, method_lines

    lines = method_lines([method for method, _, _ in plans])
    L, n = robot.limits, robot.dofs
    fig = plt.figure(figsize=(3.2 * n + 1.0, 7.5))
    grid = fig.add_gridspec(3, n)
    ee = fig.add_subplot(grid[2, :])
    samples = {}
    for method, plan, _ in plans:
        t = np.linspace(0.0, plan.duration, SAMPLES) if plan.duration > 0 else np.zeros(1)
        samples[method] = (t, plan.sample_many(t))
    for j in range(n):
        for row, (key, limit, unit, symbol) in enumerate((("dq", L.dq_max[j], "rad/s", r"\dot q"),
                                                          ("ddq", L.ddq_max[j], "rad/s$^2$", r"\ddot q"))):
            ax = fig.add_subplot(grid[row, j])
            for method, (t, s) in samples.items():
                color, ls, lw = lines[method]
                ax.plot(t, getattr(s, key)[:, j], color=color, ls=ls, lw=lw, label=method)
            fit_to_limit(ax, np.concatenate([getattr(s, key)[:, j] for _, s in samples.values()]), float(limit), unit)
            ax.set_title(f"joint {robot.moving_joints[j]}", fontsize=9)
            ax.set_ylabel(f"${symbol}_{{{robot.moving_joints[j]}}}$ [{unit}]")
            ax.grid(alpha=0.3)
            if row == 0 and j == 0:
                ax.legend(fontsize=7)
    for method, _, pred in plans:
        color, ls, lw = lines[method]
        ee.plot(pred.t, np.linalg.norm(pred.ee_velocity, axis=1), color=color, ls=ls, lw=lw, label=method)
    ee.set_xlabel("time after the trigger [s]")
    ee.set_ylabel("end-effector speed [m/s]")
    ee.grid(alpha=0.3)
    ee.legend(fontsize=7)
    flagged = sorted({flag for _, plan, _ in plans for flag in plan.flags})
    title = f"planned stops of {robot.name}, joints {list(robot.moving_joints)}"
    fig.suptitle(title + (f"\nflags: {', '.join(flagged)}" if flagged else ""), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
