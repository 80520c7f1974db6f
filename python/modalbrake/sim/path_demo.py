"""The stop on a curved path in closed loop: the Panda's end effector follows circular
arcs through three points (IK into joint waypoints, mb.Path through them) at a share of
its speed limits, and brakes at several points of them. Each stop (``path``, ``critical``,
``direct``, the paper's modal ``optimized``) is simulated on the full nonlinear dynamics
(modalbrake.simulation) and measured: braking time, the end effector's largest distance
from the path, and the ratios of torque and torque rate to their limits."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Dict, List, Sequence

import numpy as np

from ..path import Path
from ..path_stop import PathStopPlanner
from ..planner import BrakePlanner
from ..robot import Robot
from .simulation import simulate


def solve_optimal_path_stop(*args, **kwargs):
    from ..optimal.path_stop import solve_optimal_path_stop as solve  # CasADi, the study extra

    return solve(*args, **kwargs)

#: The stops compared, the path stop first.
METHODS = ("path", "critical", "direct", "optimized")


@dataclass(frozen=True)
class Arc:
    """A circular arc through three points, offsets from the ready pose's end effector [m]."""

    name: str
    points: tuple


#: The path's curvature caps its speed (q'' (ds/dt)^2 within the acceleration limits), and a
#: stop off the path leaves it by the order of its length squared over the arc's radius: the
#: tight arc is run slowly, its stops are short and stay near it; the long, flat arc is run
#: faster, closer to the joint velocity limits, and the stops off the path leave it further.
TIGHT_ARC = Arc("tight", ((0.0, -0.22, 0.0), (0.14, 0.0, -0.05), (0.0, 0.22, 0.0)))
LONG_ARC = Arc("long", ((0.0, -0.40, 0.0), (0.10, 0.0, -0.05), (0.0, 0.40, 0.0)))


@dataclass(frozen=True)
class Scenario:
    """The arcs and the runs on each."""

    arcs: tuple = (TIGHT_ARC, LONG_ARC)
    waypoints: int = 15
    speed_shares: tuple = (0.6, 0.8, 1.0)      # of largest_path_speed
    trigger_shares: tuple = (0.35, 0.5, 0.65)  # of the path length at the trigger
    methods: tuple = METHODS
    ramp_time: float = 0.35                    # smooth start of the reference motion, over before any trigger [s]
    dt: float = 1e-3


def circle_through(a: np.ndarray, b: np.ndarray, c: np.ndarray, count: int) -> np.ndarray:
    """``count`` points of the circular arc from a through b to c (count, 3) [m]."""
    u, v = b - a, c - a
    w = np.cross(u, v)
    centre = a + (np.dot(v, v) * np.cross(w, u) + np.dot(u, u) * np.cross(v, w)) / (2.0 * np.dot(w, w))
    e1 = (a - centre) / np.linalg.norm(a - centre)
    e2 = np.cross(w / np.linalg.norm(w), e1)
    radius = np.linalg.norm(a - centre)

    def angle(p):
        return np.arctan2(np.dot(p - centre, e2), np.dot(p - centre, e1)) % (2 * np.pi)

    phi = np.linspace(0.0, angle(c), count)
    return centre + radius * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)


def inverse_kinematics(robot: Robot, points: np.ndarray, q_start: np.ndarray) -> np.ndarray:
    """Joint positions reaching each point (damped least squares, each from the last; the
    null space pulled toward q_start) (len(points), dofs) [rad]."""
    q = q_start.copy()
    out = []
    for p in points:
        for _ in range(100):
            error = p - robot.ee_position(q)
            if np.linalg.norm(error) < 1e-9:
                break
            J = robot.ee_jacobian(q)
            J_pinv = J.T @ np.linalg.inv(J @ J.T + 1e-6 * np.eye(3))
            q = q + J_pinv @ error + 0.1 * (np.eye(robot.dofs) - J_pinv @ J) @ (q_start - q)
        out.append(q.copy())
    return np.array(out)


class PathReference:
    """The motion along a path: s(t) ramps smoothly (half a cosine in speed) to ``speed``."""

    def __init__(self, path: Path, speed: float, ramp_time: float):
        self.path, self.speed, self.ramp = path, speed, ramp_time
        self.t_end = ramp_time / 2 + (path.end - path.begin) / speed

    def s_profile(self, t: float):
        T, v = self.ramp, self.speed
        if t < T:
            x = np.pi * t / T
            return (self.path.begin + v * (t / 2 - T / (2 * np.pi) * np.sin(x)), v * (1 - np.cos(x)) / 2,
                    v * np.pi / (2 * T) * np.sin(x))
        s = self.path.begin + v * (t - T / 2)
        return min(s, self.path.end), (v if s < self.path.end else 0.0), 0.0

    def time_at(self, s: float) -> float:
        """When the cruise reaches s [s]. An s the ramp reaches raises: the motion is
        slower there than ``speed``."""
        cruise = self.path.begin + self.speed * self.ramp / 2
        if s < cruise:
            raise ValueError(f"s = {s:.4g} falls in the ramp (the cruise at {self.speed:.4g} starts at "
                             f"s = {cruise:.4g}): trigger later or shorten the ramp")
        return self.ramp / 2 + (s - self.path.begin) / self.speed

    def sample(self, t: float):
        return self.path.state(*self.s_profile(t))


def largest_path_speed(path: Path, robot: Robot, curvature_share: float = 0.5) -> float:
    """The largest ds/dt at which every joint stays within its velocity limit all along the
    path, and its acceleration q'' (ds/dt)^2 within ``curvature_share`` of its limit (the
    rest is the brake's)."""
    L = robot.limits
    speed = L.dq_max / np.maximum(np.abs(path.dq_ds), 1e-12)
    turning = np.sqrt(curvature_share * L.ddq_max / np.maximum(np.abs(path.ddq_ds2), 1e-12))
    return float(min(speed.min(), turning.min()))


def peak_ee_speed(path: Path, robot: Robot, speed: float) -> float:
    """The end effector's largest speed along the path at ds/dt = ``speed`` [m/s]."""
    return speed * max(float(np.linalg.norm(robot.ee_jacobian(q) @ dq_ds)) for q, dq_ds in zip(path.q, path.dq_ds))


def path_curve(path: Path, robot: Robot, count: int = 3000) -> np.ndarray:
    """The end effector along the path, densely (count, 3) [m]."""
    return np.array([robot.ee_position(path.evaluate(s)[0]) for s in np.linspace(path.begin, path.end, count)])


def distance_to_curve(points: np.ndarray, curve: np.ndarray) -> np.ndarray:
    """Each point's distance to the polyline ``curve`` [m]."""
    a, b = curve[:-1], curve[1:]
    d = b - a
    x = np.clip(np.einsum("pkc,kc->pk", points[:, None, :] - a[None], d) / np.einsum("kc,kc->k", d, d), 0.0, 1.0)
    nearest = a[None] + x[..., None] * d[None]
    return np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)


@dataclass
class Record:
    arc: str
    speed_share: float
    trigger_share: float
    method: str
    braking_time: float        # trigger to rest, closed loop [s]
    planned_duration: float    # [s]
    deviation_mm: float        # largest end-effector distance from the path while braking [mm]
    tau_ratio: float
    dtau_ratio: float
    optimal_ratio: float = float("nan")  # T_opt / planned duration (the path stop only)
    flags: List[str] = field(default_factory=list)


def brake_of(method: str, robot: Robot, path: Path):
    """brake(robot, state) -> stop for ``simulate``."""
    if method == "path":
        planner = PathStopPlanner(robot.limits)
        return lambda robot, state: planner.plan(state, path)
    planner = BrakePlanner(robot.limits, method=method)
    return lambda robot, state: robot.plan(planner, state)


def build(scenario: Scenario, robot: Robot, arc: Arc = None):
    """The joint path of ``arc`` (the scenario's first by default), its end-effector curve
    and the IK's points on the arc."""
    arc = arc or scenario.arcs[0]
    q_ready = robot.neutral()
    p_ready = robot.ee_position(q_ready)
    a, b, c = (p_ready + np.asarray(p) for p in arc.points)
    points = circle_through(a, b, c, scenario.waypoints)
    waypoints = inverse_kinematics(robot, points, q_ready)
    path = Path.from_waypoints(robot, waypoints)
    return path, path_curve(path, robot), points


def run(scenario: Scenario = Scenario(), robot: Robot = None) -> Dict:
    """Every run of ``scenario``: the records, the braking end-effector paths of each, and
    per arc its path, end-effector curve, largest path speed and peak end-effector speed."""
    robot = robot or Robot.panda()
    records, traces, arcs = [], [], {}
    for arc in scenario.arcs:
        path, curve, points = build(scenario, robot, arc)
        v_max = largest_path_speed(path, robot)
        arcs[arc.name] = dict(path=path, curve=curve, points=points, v_max=v_max,
                              peak_ee_speed=peak_ee_speed(path, robot, v_max))
        for share in scenario.speed_shares:
            reference = PathReference(path, share * v_max, scenario.ramp_time)
            for where in scenario.trigger_shares:
                t_trigger = reference.time_at(path.begin + where * (path.end - path.begin))
                for method in scenario.methods:
                    run_ = simulate(robot, reference, brake_of(method, robot, path), t_trigger, dt=scenario.dt)
                    braking = run_.ee_position[run_.trigger_index:]
                    m = run_.metrics
                    optimal = float("nan")
                    if method == "path":
                        s, ds, dds = path.locate(run_.state.q, run_.state.dq, run_.state.ddq)
                        best = solve_optimal_path_stop(path, robot, s, ds, dds, warm=run_.stop)
                        optimal = best.duration / run_.stop.duration if best.success else float("nan")
                    records.append(Record(arc.name, share, where, method, m.braking_time, m.planned_duration,
                                          1e3 * float(distance_to_curve(braking, curve).max()), m.tau_ratio,
                                          m.dtau_ratio, optimal, list(m.flags)))
                    traces.append((arc.name, share, where, method, braking))
    return dict(records=records, traces=traces, arcs=arcs, dt=scenario.dt)


def table(records: Sequence[Record]) -> str:
    """The records as a Markdown table."""
    lines = ["| arc | speed | trigger | method | braking time [s] | EE deviation [mm] | torque ratio "
             "| torque-rate ratio | T_opt / T |", "|---|---:|---:|---|---:|---:|---:|---:|---:|"]
    for r in records:
        optimal = "" if np.isnan(r.optimal_ratio) else f"{r.optimal_ratio:.4f}"
        lines.append(f"| {r.arc} | {r.speed_share:.0%} | {r.trigger_share:.0%} | {r.method} | {r.braking_time:.4f} | "
                     f"{r.deviation_mm:.3f} | {r.tau_ratio:.4f} | {r.dtau_ratio:.4f} | {optimal} |")
    return "\n".join(lines)


def summary(records: Sequence[Record]) -> Dict:
    """Per arc and method: the largest deviation [mm], torque and torque-rate ratio, the
    median braking time and the range of T_opt / T."""
    out = {}
    for arc in dict.fromkeys(r.arc for r in records):
        out[arc] = {}
        for method in dict.fromkeys(r.method for r in records if r.arc == arc):
            rs = [r for r in records if r.arc == arc and r.method == method]
            optimal = [r.optimal_ratio for r in rs if not np.isnan(r.optimal_ratio)]
            out[arc][method] = dict(max_deviation_mm=max(r.deviation_mm for r in rs),
                                    min_optimal_ratio=min(optimal) if optimal else None,
                                    max_optimal_ratio=max(optimal) if optimal else None,
                                    median_braking_time=float(np.median([r.braking_time for r in rs])),
                                    max_tau_ratio=max(r.tau_ratio for r in rs),
                                    max_dtau_ratio=max(r.dtau_ratio for r in rs))
    return out


def as_json(result: Dict) -> Dict:
    arcs = {name: dict(v_max=a["v_max"], peak_ee_speed=a["peak_ee_speed"]) for name, a in result["arcs"].items()}
    return dict(arcs=arcs, records=[asdict(r) for r in result["records"]], summary=summary(result["records"]))


def draw(result: Dict, file) -> None:
    """On the arc where some stop leaves the path the most, at the fastest speed and the
    middle trigger: each method's distance from the path over the stop, and the braking
    end effector in the arc's plane; and every method's largest deviation on each arc."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    records = result["records"]
    shown = max(records, key=lambda r: r.deviation_mm).arc
    curve = result["arcs"][shown]["curve"]
    colours = dict(zip(METHODS, ("C0", "C3", "C1", "C2")))
    fastest = max(share for arc, share, *_ in result["traces"] if arc == shown)
    wheres = sorted({where for arc, share, where, *_ in result["traces"] if arc == shown})
    middle = wheres[len(wheres) // 2]
    # The arc's plane: along its chord, and across it toward the middle point.
    a, b, c = result["arcs"][shown]["points"][[0, len(result["arcs"][shown]["points"]) // 2, -1]]
    along = (c - a) / np.linalg.norm(c - a)
    across = (b - a) - np.dot(b - a, along) * along
    across /= np.linalg.norm(across)
    fig, (distance, plane, bars) = plt.subplots(1, 3, figsize=(16, 5))
    traces = [(method, braking) for arc, share, where, method, braking in result["traces"]
              if arc == shown and share == fastest and where == middle]
    origin = traces[0][1][0]

    def in_plane(points):
        return 1e3 * (points - origin) @ along, 1e3 * (points - origin) @ across

    for method, braking in traces:
        colour = colours.get(method, "C4")
        t = 1e3 * np.arange(len(braking)) * result.get("dt", 1e-3)
        distance.plot(t, 1e3 * distance_to_curve(braking, curve), color=colour, label=method)
        plane.plot(*in_plane(braking), color=colour, label=method)
    # The window spans the first stop's travel (the path stop's, when it ran), so that the
    # longer stops leave it rather than shrink the shorter ones to dots.
    first = np.array(in_plane(traces[0][1])).T
    span = first[:, 0].max() - first[:, 0].min()
    left, right = first[:, 0].min() - 0.25 * span, first[:, 0].max() + 0.25 * span
    inside = np.concatenate([p[(p[:, 0] >= left) & (p[:, 0] <= right)]
                             for p in [np.array(in_plane(b)).T for _, b in traces] + [np.array(in_plane(curve)).T]])
    plane.plot(*in_plane(curve), color="0.5", lw=4, alpha=0.4, zorder=0, label="the path")
    height = inside[:, 1].max() - inside[:, 1].min()
    plane.set_xlim(left, right)
    plane.set_ylim(inside[:, 1].min() - 0.1 * height, inside[:, 1].max() + 0.1 * height)
    distance.set_yscale("symlog", linthresh=1e-2)
    distance.set_xlabel("time since the trigger [ms]")
    distance.set_ylabel("end effector's distance from the path [mm]")
    distance.set_title(f"{shown} arc, {fastest:.0%} of its speed, trigger at {middle:.0%} of it")
    distance.legend()
    plane.set_xlabel("along the arc's chord from the trigger [mm]")
    plane.set_ylabel("across it, toward the arc's middle point [mm] (scales differ)")
    plane.set_title("the braking end effector in the arc's plane")
    plane.legend(fontsize="small")
    arcs = list(dict.fromkeys(r.arc for r in records))
    methods = list(dict.fromkeys(r.method for r in records))
    width = 0.8 / len(methods)
    for k, method in enumerate(methods):
        worst = [max((r.deviation_mm for r in records if r.arc == arc and r.method == method), default=np.nan)
                 for arc in arcs]
        bars.bar(np.arange(len(arcs)) + (k - (len(methods) - 1) / 2) * width, worst, width,
                 color=colours.get(method, "C4"), label=method)
    bars.set_xticks(np.arange(len(arcs)), [f"{arc} arc" for arc in arcs])
    bars.set_yscale("log")
    bars.set_ylabel("largest EE deviation from the path [mm]")
    bars.set_title("deviation from the path, all runs")
    bars.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(file, dpi=120)
    plt.close(fig)
