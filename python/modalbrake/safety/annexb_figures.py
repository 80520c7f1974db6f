"""Annex B charts in the style vendors publish: per joint, stopping angle and time over speed."""

from __future__ import annotations

from pathlib import Path
from typing import List

import numpy as np

from .annexb import AnnexB


def draw(result: AnnexB, out_dir) -> List[Path]:
    """One PNG per tested joint, ``annexb_<robot>_joint<j>.png`` in ``out_dir``.

    Each figure has one column per extension; the top row is the stopping angle [deg], the
    bottom row the stopping time [s], over the speed [% of dq_max], one curve per payload
    [% of rated]. Points the planner refused (NaN) leave gaps.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    extensions = sorted({p["extension"] for p in result.points})
    payloads = sorted({p["payload"] for p in result.points})
    colors = plt.cm.viridis(np.linspace(0.0, 0.85, len(payloads)))
    paths = []
    for joint in result.joints:
        points = result.select(joint=joint)
        fig, axes = plt.subplots(2, len(extensions), figsize=(4.0 * len(extensions), 6.2), sharex=True,
                                 sharey="row", squeeze=False)
        for column, extension in enumerate(extensions):
            here = [p for p in points if p["extension"] == extension]
            achieved = here[0]["extension_achieved"]
            title = f"extension {extension:.0%}"
            if here[0]["extension_clipped"]:
                title += f" (reached {achieved:.0%})"
            axes[0, column].set_title(f"{title}, r = {here[0]['radius']:.3f} m", fontsize=9)
            for payload, color in zip(payloads, colors):
                curve = sorted((p for p in here if p["payload"] == payload), key=lambda p: p["speed"])
                speed = [100 * p["speed"] for p in curve]
                label = f"payload {payload:.0%} ({curve[0]['payload_mass']:.2f} kg)"
                axes[0, column].plot(speed, [p["stopping_angle_deg"] for p in curve], "o-", color=color, label=label)
                axes[1, column].plot(speed, [p["stopping_time"] for p in curve], "o-", color=color, label=label)
            axes[1, column].set_xlabel("speed [% of dq_max]")
            for ax in axes[:, column]:
                ax.grid(True, alpha=0.3)
                ax.set_xlim(0, 105)
        for row, key in enumerate(("stopping_angle_deg", "stopping_time")):
            values = [p[key] for p in points if np.isfinite(p[key])]
            axes[row, 0].set_ylim(0, 1.08 * max(values) if values else 1)  # shared by the row
        axes[0, 0].set_ylabel("stopping angle [deg]")
        axes[1, 0].set_ylabel("stopping time [s]")
        axes[0, -1].legend(fontsize=8, loc="upper left")
        direction = "downward" if any(abs(p["gravity_torque"]) >= 1e-6 for p in points) else "gravity-free axis"
        fig.suptitle(f"{result.robot}, joint {joint} ({points[0]['joint_name']}) moving alone, {direction}; "
                     f"predicted stop, method {result.method}", fontsize=10)
        fig.tight_layout()
        path = out_dir / f"annexb_{result.robot}_joint{joint}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
