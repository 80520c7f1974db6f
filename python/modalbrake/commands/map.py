"""``modalbrake map``: the braking map over the workspace, locally or on a Dask cluster."""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from .arguments import (floats, ints, limits_file, names, nonnegative_float, output_file, positive_float,
                        positive_int, scheduler_address, urdf_file, user_input)


def add_parser(sub) -> None:
    from ..map.sampling import SAMPLINGS
    from ..planner import METHODS

    p = sub.add_parser(
        "map", help="braking map: worst-case stops and modal limits over the workspace (Parquet)",
        description="Samples configurations of the moving joints and stores per configuration the modal limits "
                    "(conservative, optimized) and, per method, the worst-case stopping time, end-effector path "
                    "length and displacement over the velocity vertices +-speed*dq_max (ddq = 0), in a Parquet "
                    "file with the robot, limits and version in its metadata and SHA-256 hashes that loading "
                    "checks, written atomically. Runs in local processes, or on a "
                    "Dask cluster with --scheduler. Query it with modalbrake.BrakingMap.load(FILE).query(q).")
    p.add_argument("--samples", type=positive_int, default=256, help="number of configurations (256); a grid uses "
                   "floor(N^(1/n)) points per joint")
    p.add_argument("--out", type=output_file, required=True, help="Parquet file to write")
    p.add_argument("--sampling", choices=SAMPLINGS, default="halton", help="halton (default), grid or random")
    p.add_argument("--seed", type=int, default=0, help="seed of --sampling random (0)")
    p.add_argument("--speed", type=positive_float, default=1.0,
                   help="fraction of dq_max of the velocity vertices (1.0)")
    p.add_argument("--dt", type=positive_float, default=1e-2,
                   help="prediction grid of the end-effector path [s] (0.01)")
    p.add_argument("--methods", type=names, default=METHODS,
                   help=f"planner methods, e.g. 'orthant' or 'conservative,optimized' (default all of {METHODS})")
    p.add_argument("--robot", choices=["panda"], default="panda", help="embedded robot (panda)")
    p.add_argument("--urdf", type=urdf_file, help="a URDF file instead of --robot (needs --limits)")
    p.add_argument("--limits", type=limits_file,
                   help="JSON file with the Limits fields q_min, q_max, dq_max, ddq_max, dddq_max, tau_max, "
                        "dtau_max (optionally tau_min) for the arm or the moving joints (with --urdf; see "
                        "docs/limits.md)")
    p.add_argument("--ee-frame", help="end-effector frame of --urdf (default: its last body)")
    p.add_argument("--moving-joints", type=ints, default=[1, 2, 4],
                   help="1-based joints that move, e.g. '1,2,4' (default) or '2,4' for the joints 2-4 slice")
    p.add_argument("--locked-configuration", type=floats,
                   help="angles of the locked joints [rad]: the 7 arm joints of the Panda (default ready pose), "
                        "the full model with --urdf")
    p.add_argument("--payload", type=nonnegative_float, help="point-mass payload at the end effector [kg]")
    p.add_argument("--scheduler", type=scheduler_address,
                   help="Dask scheduler address tcp://HOST:PORT (default: local processes)")
    p.add_argument("--workers", type=positive_int,
                   help="local processes (default one per core; ignored with --scheduler)")
    p.add_argument("--chunk-size", type=positive_int,
                   help="configurations per job (default about 8 jobs per worker, <= 64)")
    p.add_argument("--figure", type=output_file, help="also draw heat maps of a 2-D slice to this PNG")
    p.add_argument("--figure-joints", type=joint_pair, default=[2, 4], help="the slice's two joints (2,4)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(run=run)


def joint_pair(text: str) -> list[int]:
    """'2,4' -> [2, 4]: two different joints."""
    joints = ints(text)
    if len(joints) != 2 or joints[0] == joints[1]:
        raise argparse.ArgumentTypeError(f"{text!r} must name two different joints, e.g. '2,4'")
    return joints


def _recipe(args):
    from ..map.recipe import RobotRecipe
    from ..errors import InvalidInputError
    from ..payload import Payload

    payload = None if args.payload is None else Payload.point(args.payload)
    if args.urdf is None:
        if args.limits is not None or args.ee_frame is not None:
            raise InvalidInputError("--limits and --ee-frame apply to --urdf only", field="urdf")
        with user_input("--moving-joints, --locked-configuration"):
            recipe = RobotRecipe.panda(args.moving_joints, args.locked_configuration, payload)
            recipe.build()
        return recipe
    if args.limits is None:
        raise InvalidInputError("--urdf needs --limits FILE.json: a URDF has no acceleration, jerk and torque-rate "
                                "limits", field="limits")
    with user_input(f"--urdf {args.urdf}"):
        recipe = RobotRecipe.from_urdf(str(args.urdf), args.limits, args.moving_joints, args.locked_configuration,
                                       args.ee_frame, payload=payload)
        recipe.build()
    return recipe


def run(args) -> int:
    from ..sweep import sigterm_exits

    # SIGTERM ends the command through SystemExit: the workers stop and no temporary file is left.
    with sigterm_exits():
        return _build_and_save(args)


def _build_and_save(args) -> int:
    from ..map.build import build_map
    from ..errors import InvalidInputError

    if args.figure and not set(args.figure_joints) <= set(args.moving_joints):
        raise InvalidInputError(f"--figure-joints {args.figure_joints} must be among --moving-joints "
                                f"{args.moving_joints}", field="figure_joints")
    recipe = _recipe(args)
    started = time.perf_counter()
    braking_map = build_map(recipe, samples=args.samples, sampling=args.sampling, speed=args.speed, dt=args.dt,
                            seed=args.seed, methods=args.methods, chunk_size=args.chunk_size,
                            scheduler=args.scheduler, workers=args.workers, progress=not args.no_progress)
    elapsed = time.perf_counter() - started
    braking_map.save(str(args.out))
    summary = _summary(braking_map, elapsed, str(args.out))
    if args.figure:
        from ..map.figures import slice_figure

        slice_figure(braking_map, str(args.figure), joints=args.figure_joints)
        summary["figure"] = str(args.figure)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        _print(summary)
    return 0


def _summary(braking_map, elapsed: float, out: str) -> dict:
    from ..planner import FLAGS

    info = braking_map.info
    errors = braking_map.column("error")
    valid = errors == ""
    methods = {}
    for method in braking_map.methods:
        entry = {}
        for qty in ("stopping_time", "path_length", "displacement"):
            v = braking_map.column(f"{method}_{qty}")[valid]
            entry[qty] = dict(median=float(np.median(v)), max=float(np.max(v))) if v.size else None
        flags = braking_map.column(f"{method}_flags")[valid]
        entry["flagged"] = int(np.count_nonzero(flags))
        entry["flags"] = sorted(name for name, bit in FLAGS.items() if np.any(flags & bit))
        methods[method] = entry
    return dict(out=out, robot=info["robot_name"], moving_joints=info["moving_joints"], speed=info["speed"],
                sampling=info["sampling"], configurations=len(braking_map), refused=int((~valid).sum()),
                seconds=elapsed, configurations_per_second=len(braking_map) / elapsed, methods=methods)


def _print(s: dict) -> None:
    print(f"braking map of {s['robot']}, moving joints {s['moving_joints']}, {s['configurations']} configurations "
          f"({s['sampling']}), speed {100 * s['speed']:g} % of dq_max -> {s['out']}")
    print(f"  {s['seconds']:.1f} s, {s['configurations_per_second']:.1f} configurations/s; "
          f"{s['refused']} refused by the core")
    print("  worst case over the velocity vertices, median / max over the configurations:")
    print(f"  {'method':<13}{'stop time [s]':>17}{'EE path [m]':>17}{'EE disp. [m]':>17}  flagged")
    for method, e in s["methods"].items():
        cells = "".join(f"{e[q]['median']:8.3f} /{e[q]['max']:6.3f}  " if e[q] else f"{'-':>17}"
                        for q in ("stopping_time", "path_length", "displacement"))
        print(f"  {method:<13}{cells}{e['flagged']:>7}  {', '.join(e['flags'])}")
    if "figure" in s:
        print(f"  figure: {s['figure']}")
