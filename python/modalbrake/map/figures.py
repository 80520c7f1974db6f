"""Heat maps of a braking map over a 2-D slice of the workspace (PNG).

The slice varies two moving joints over their position limits; every other moving joint
stays at the robot's locked configuration (the Panda's ready pose by default). A map
sampled on a grid over exactly those two joints is drawn cell by cell from its stored
values; any other map is evaluated on a regular grid by :meth:`BrakingMap.lookup`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from ..errors import InvalidInputError

#: Quantities drawn by default, with their labels.
QUANTITIES = {
    "stopping_time": "worst-case stopping time [s]",
    "path_length": "worst-case EE path length [m]",
    "displacement": "worst-case EE displacement [m]",
}


def slice_values(braking_map, joints: Sequence[int] = (2, 4), resolution: int = 60, mode: str = "interpolate",
                 k: Optional[int] = None) -> tuple[np.ndarray, np.ndarray, dict]:
    """``(x, y, values)`` over the slice of ``joints`` (1-based joint numbers, two of the
    map's moving joints): axes ``x`` [rad] (first joint), ``y`` [rad] (second joint) and
    ``values[column]`` of shape (len(x), len(y)). ``mode``/``k`` as
    :meth:`BrakingMap.lookup`; a grid map over exactly ``joints`` uses its own grid and
    stored values (``mode`` is then ignored)."""
    robot = braking_map.robot
    joints = tuple(int(j) for j in joints)
    if len(joints) != 2 or joints[0] == joints[1]:
        raise InvalidInputError(f"joints = {list(joints)} must be two different joints", field="joints")
    missing = [j for j in joints if j not in robot.moving_joints]
    if missing:
        raise InvalidInputError(f"joint {missing[0]} is not a moving joint of the map (moving joints "
                                f"{list(robot.moving_joints)})", field="joints", value=float(missing[0]))
    a, b = (robot.moving_joints.index(j) for j in joints)
    L = robot.limits
    q = braking_map.configurations
    grid = braking_map.info.get("sampling") == "grid" and set(robot.moving_joints) == set(joints)
    if grid:
        x, y = np.unique(q[:, a]), np.unique(q[:, b])
        mode = "nearest"  # every grid point is a sample: its stored values
    else:
        if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or resolution < 2:
            raise InvalidInputError(f"resolution = {resolution!r} must be an integer >= 2", field="resolution")
        x, y = np.linspace(L.q_min[a], L.q_max[a], resolution), np.linspace(L.q_min[b], L.q_max[b], resolution)
    X, Y = np.meshgrid(x, y, indexing="ij")
    qs = np.tile(robot.neutral(), (X.size, 1))
    qs[:, a], qs[:, b] = X.ravel(), Y.ravel()
    values = braking_map.lookup(qs, mode=mode, k=k)
    return x, y, {name: v.reshape(X.shape) for name, v in values.items()}


def slice_figure(braking_map, path, joints: Sequence[int] = (2, 4), methods: Optional[Sequence[str]] = None,
                 quantities: Sequence[str] = ("stopping_time", "path_length"), resolution: int = 60,
                 mode: str = "interpolate", k: Optional[int] = None) -> dict:
    """Draws heat maps (rows: methods, columns: ``quantities``) of the slice to the PNG
    ``path``; one colour scale per quantity, shared by the methods so they compare.
    Returns what was drawn: ``{"x", "y", "values"}`` as :func:`slice_values`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = tuple(braking_map.methods if methods is None else methods)
    unknown = [m for m in methods if m not in braking_map.methods]
    if unknown:
        raise InvalidInputError(f"method {unknown[0]!r} is not in the map (methods {list(braking_map.methods)})",
                                field="methods")
    bad = [qty for qty in quantities if qty not in QUANTITIES]
    if bad:
        raise InvalidInputError(f"quantity {bad[0]!r} must be one of {list(QUANTITIES)}", field="quantities")
    x, y, values = slice_values(braking_map, joints, resolution, mode, k)
    info = braking_map.info
    robot = braking_map.robot
    a, b = (robot.moving_joints.index(int(j)) for j in joints)
    fig, axes = plt.subplots(len(methods), len(quantities), figsize=(4.6 * len(quantities), 3.6 * len(methods)),
                             squeeze=False, constrained_layout=True)
    for col, qty in enumerate(quantities):
        stack = np.array([values[f"{m}_{qty}"] for m in methods])
        lo, hi = np.nanmin(stack), np.nanmax(stack)
        for row, method in enumerate(methods):
            ax = axes[row, col]
            mesh = ax.pcolormesh(x, y, values[f"{method}_{qty}"].T, shading="nearest", vmin=lo, vmax=hi,
                                 cmap="viridis")
            ax.plot(robot.neutral()[a], robot.neutral()[b], "w+", markersize=10)  # the locked (ready) pose
            ax.set_title(f"{method}: {QUANTITIES[qty]}", fontsize=9)
            ax.set_xlabel(f"q{joints[0]} [rad]")
            ax.set_ylabel(f"q{joints[1]} [rad]")
            fig.colorbar(mesh, ax=ax)
    others = [j for j in robot.moving_joints if j not in joints]
    fixed = f"; joints {others} at the locked pose" if others else ""
    fig.suptitle(f"{info['robot_name']} braking map, moving joints {list(robot.moving_joints)}{fixed}\n"
                 f"worst case over the velocity vertices at {100 * info['speed']:g} % of dq_max, ddq = 0 "
                 f"(+: locked pose)", fontsize=10)
    fig.savefig(Path(path), dpi=110)
    plt.close(fig)
    return {"x": x, "y": y, "values": values}
