"""``modalbrake path-demo``: the stop that stays on a curved path, against the others, in closed loop."""

from __future__ import annotations

import json

from .arguments import output_directory


def add_parser(sub) -> None:
    p = sub.add_parser("path-demo", help="the stop on the robot's path against critical, direct and the paper's",
                       description="The Panda's end effector follows two circular arcs through three points each, a "
                                   "tight one and a long flat one (IK into joint waypoints, a spline through them), "
                                   "at 60, 80 and 100 %% of the largest speed each path allows, and brakes at three "
                                   "points of it with each method, in closed loop on the full dynamics. Writes "
                                   "path_demo.md (the table), path_demo.json and path_demo.png (the braking "
                                   "end-effector paths).")
    p.add_argument("--out", type=output_directory, required=True, help="output directory (created if missing)")
    p.add_argument("--quick", action="store_true",
                   help="the long arc only, one speed, one trigger point, the path and critical stops")
    p.set_defaults(run=run)


def run(args) -> int:
    from dataclasses import replace

    from ..sim.path_demo import LONG_ARC, Scenario, as_json, draw, run as simulate_demo, summary, table

    scenario = Scenario()
    if args.quick:
        scenario = replace(scenario, arcs=(LONG_ARC,), speed_shares=(0.8,), trigger_shares=(0.5,),
                           methods=("path", "critical"))
    result = simulate_demo(scenario)
    args.out.mkdir(parents=True, exist_ok=True)
    draw(result, args.out / "path_demo.png")
    speeds = "\n".join(f"- {name} arc: largest path speed {a['v_max']:.3f} rad/s of path (joint-space arc "
                       f"length), the end effector's peak speed at it {a['peak_ee_speed']:.3f} m/s"
                       for name, a in result["arcs"].items())
    text = table(result["records"])
    (args.out / "path_demo.md").write_text(f"{speeds}\n\n{text}\n")
    (args.out / "path_demo.json").write_text(json.dumps(as_json(result), indent=1))
    print(speeds)
    print(text)
    for arc, methods in summary(result["records"]).items():
        for method, s in methods.items():
            print(f"{arc} arc, {method}: largest deviation {s['max_deviation_mm']:.3f} mm, median braking time "
                  f"{s['median_braking_time']:.4f} s, torque ratio {s['max_tau_ratio']:.4f}, "
                  f"torque-rate ratio {s['max_dtau_ratio']:.4f}"
                  + ("" if s["min_optimal_ratio"] is None else
                     f", T_opt / T {s['min_optimal_ratio']:.4f} to {s['max_optimal_ratio']:.4f}"))
    for name in ("path_demo.md", "path_demo.json", "path_demo.png"):
        print(f"wrote {args.out / name}")
    return 0
