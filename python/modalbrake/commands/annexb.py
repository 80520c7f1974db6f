"""``modalbrake annexb``: ISO 10218-1 Annex B style stopping data and charts, predicted."""

from __future__ import annotations

from ..start_state import START_FLAGS, warning
from .arguments import output_directory, positive_float, positive_int, scheduler_address, urdf_file, user_input


def add_parser(sub) -> None:
    from ..planner import METHODS
    from ..catalogue import NAMES

    p = sub.add_parser("annexb", help="ISO 10218-1 Annex B style stopping charts (predicted)",
                       description="For the three joints of largest motion, each moving alone, predicts the "
                                   "stopping time, stopping angle and end-effector stopping distance at 33/66/100 %% "
                                   "of speed, extension and payload (shoulder and elbow moving downward). Writes "
                                   "one PNG chart per joint, annexb_<robot>.csv and annexb_<robot>.json. These are "
                                   "model predictions, not a measurement per ISO 10218-1 Annex B.")
    p.add_argument("--robot", default="panda",
                   help=f"robot name ({', '.join(NAMES)}) or a JSON spec file naming a URDF (default panda)")
    p.add_argument("--out", type=output_directory, required=True, help="output directory (created if missing)")
    p.add_argument("--method", default="orthant", choices=METHODS,
                   help="modal limits (default orthant: it uses the braking direction's torque bound, so the "
                        "gravity-aided direction counts; conservative and optimized take the smaller side)")
    p.add_argument("--dt", type=positive_float, default=1e-3, help="prediction grid [s] (1e-3)")
    p.add_argument("--workers", type=positive_int, default=None, help="local processes (default: one per core)")
    p.add_argument("--scheduler", type=scheduler_address, default=None,
                   help="Dask scheduler address, e.g. tcp://host:8786")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..safety.annexb import annexb
    from ..safety.annexb_figures import draw
    from ..catalogue import spec

    with user_input(f"--robot {args.robot}"):
        robot_spec = spec(args.robot)
        if robot_spec.urdf is not None:
            urdf_file(str(robot_spec.urdf_path()))
        robot_spec.robot()
    result = annexb(args.robot, args.method, dt=args.dt, scheduler=args.scheduler, workers=args.workers,
                    progress=not args.no_progress)
    args.out.mkdir(parents=True, exist_ok=True)
    written = [result.write_csv(args.out / f"annexb_{result.robot}.csv"),
               result.write_json(args.out / f"annexb_{result.robot}.json"), *draw(result, args.out)]
    print(f"{result.robot}: {len(result.points)} points, joints {list(result.joints)}, method {result.method}")
    print(f"  {'joint':>5} {'ext.':>5} {'payload':>7}   stop time [s] / angle [deg] at 33 / 66 / 100 % speed")
    for joint in result.joints:
        for extension in sorted({p["extension"] for p in result.points}):
            for payload in sorted({p["payload"] for p in result.points}):
                row = sorted(result.select(joint=joint, extension=extension, payload=payload),
                             key=lambda p: p["speed"])
                cells = "  ".join(f"{p['stopping_time']:.3f}/{p['stopping_angle_deg']:5.1f}" for p in row)
                print(f"  {joint:>5} {extension:>5.0%} {payload:>7.0%}   {cells}")
    refused = [p for p in result.points if any(f.startswith("refused") for f in p["flags"])]
    if refused:
        print(f"  {len(refused)} point(s) refused by the planner (see the flags column)")
    for flag in dict.fromkeys(flag for flag, _ in START_FLAGS.values()):
        flagged = [p for p in result.points if flag in p["flags"]]
        if flagged:
            print(f"warning: {warning(flag, f'{len(flagged)} of {len(result.points)} points, the flags column')}")
    for path in written:
        print(f"wrote {path}")
    return 0
