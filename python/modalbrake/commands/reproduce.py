"""``modalbrake reproduce``: the paper's simulation study (Sec. 4, Figs. 5-8, Table 1), measured."""

from __future__ import annotations

import argparse
import time

from .arguments import (announce, floats, grid_intervals, names, output_directory, positive_float, positive_int,
                        scheduler_address)


def add_parser(sub) -> None:
    p = sub.add_parser(
        "reproduce", help="run the paper's braking study in closed loop and write the report",
        description="Simulates the paper's study on the embedded Panda (joints 1, 2, 4 moving): two trapezoidal "
                    "motions, braking triggered in each phase (six settings), every real-time planner method and "
                    "the time-optimal NLP, each on the full nonlinear dynamics at 1 kHz. Writes DIR/results.json, "
                    "DIR/report.md (the Table 1 analogue and the comparison with the paper) and the figures.")
    p.add_argument("--out", type=output_directory, required=True, help="output directory (created if missing)")
    p.add_argument("--quick", action="store_true",
                   help="coarser NLP grid (40 intervals instead of 100) and fewer timing repeats; same settings "
                        "and methods")
    p.add_argument("--workers", type=positive_int, default=None,
                   help="local worker processes (default: one per core)")
    p.add_argument("--scheduler", type=scheduler_address, default=None,
                   help="Dask scheduler address, e.g. tcp://host:8786")
    p.add_argument("--methods", type=_methods, default=None,
                   help="methods to run, e.g. 'conservative,optimal' (default: every planner method and optimal)")
    p.add_argument("--settings", type=_settings, default=None,
                   help="settings to run, e.g. 's_1^cruise,s_2^acc' (default: all six)")
    p.add_argument("--intervals", type=grid_intervals, default=None,
                   help="NLP intervals N >= 2 (default 100, --quick 40)")
    p.add_argument("--dt", type=positive_float, default=1e-3, help="control period [s] (1e-3)")
    p.add_argument("--substeps", type=positive_int, default=4, help="RK4 sub-steps per control period (4)")
    p.add_argument("--gains", type=_gains, default=None, help="Kp,Kd of both controllers (default 400,40)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def _methods(text: str) -> tuple:
    from ..study.config import study_methods

    return _known(text, study_methods(), "method")


def _settings(text: str) -> tuple:
    from ..sim.reference import paper_motions
    from ..robot import Robot
    from ..study.config import settings

    return _known(text, [s.name for s in settings(paper_motions(Robot.panda(moving_joints=[1, 2, 4])))], "setting")


def _known(text: str, known, what: str) -> tuple:
    """The names listed in ``text``, each one of ``known``, else an argparse error naming the others."""
    chosen = names(text)
    unknown = [name for name in chosen if name not in known]
    if unknown or not chosen:
        raise argparse.ArgumentTypeError(f"unknown {what}(s) {', '.join(unknown) or '(none given)'}; "
                                         f"known: {', '.join(known)}")
    return chosen


def _gains(text: str) -> tuple:
    gains = floats(text)
    if len(gains) != 2 or not all(g > 0 for g in gains):
        raise argparse.ArgumentTypeError(f"{text!r} must be two numbers Kp,Kd > 0")
    return tuple(gains)


def run(args) -> int:
    from dataclasses import replace

    from ..study import OPTIMAL, StudyConfig, quick_config, run_study, write_study

    config = StudyConfig(dt=args.dt, substeps=args.substeps, settings=args.settings, methods=args.methods)
    if args.gains is not None:
        config = replace(config, kp=args.gains[0], kd=args.gains[1])
    if args.quick:
        config = quick_config(config)
    if args.intervals is not None:
        config = replace(config, intervals=args.intervals)
    with_nlp = config.methods is None or OPTIMAL in config.methods
    announce(args, "simulating the study" + (" (the time-optimal NLPs start first: the bar moves once their "
                                             "builds are done, seconds each)" if with_nlp else ""))
    started = time.perf_counter()
    result = run_study(config, scheduler=args.scheduler, workers=args.workers, progress=not args.no_progress)
    announce(args, f"writing the report and figures to {args.out}")
    paths = write_study(result, args.out)
    failed = [r for r in result.records if not r.get("success")]
    print(f"{len(result.records)} runs ({len(result.settings)} settings x {len(result.methods)} methods) in "
          f"{time.perf_counter() - started:.1f} s, {len(failed)} failed")
    for note in result.notes:
        print(f"note: {note}")
    for name, path in paths.items():
        print(f"  {name}: {path}")
    return 0 if not failed else 1
