"""Argument types, the state options that several subcommands share, and the boundary where
what the user gave becomes a one-line error.

Argument types raise ``argparse.ArgumentTypeError``, which the parser reports as one line
with exit code 2. Input that can only be judged once it is used (a robot name, joint
numbers, a URDF's content) is read inside :func:`user_input`, which turns its failures
into :class:`~modalbrake.errors.InvalidInputError`, reported the same way by ``cli.main``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..errors import InvalidInputError, ModalbrakeError
from ..start_state import admit, excesses, flags, warnings


def floats(text: str) -> list[float]:
    """'0.1, 0.2 0.3' -> [0.1, 0.2, 0.3]"""
    return [float(x) for x in text.replace(",", " ").split()]


def ints(text: str) -> list[int]:
    """'1,2,4' -> [1, 2, 4]"""
    return [int(x) for x in text.replace(",", " ").split()]


def names(text: str) -> tuple[str, ...]:
    """'a,b c' -> ('a', 'b', 'c')"""
    return tuple(text.replace(",", " ").split())


def positive_float(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text} must be a finite number > 0")
    return value


def nonnegative_float(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"{text} must be a finite number >= 0")
    return value


def positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text} must be an integer >= 1")
    return value


def grid_intervals(text: str) -> int:
    """Intervals N of an NLP grid: at least two."""
    value = int(text)
    if value < 2:
        raise argparse.ArgumentTypeError(f"{text} must be an integer >= 2")
    return value


def existing_file(text: str) -> Path:
    path = Path(text)
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{text}: no such file")
    return path


def urdf_file(text: str) -> Path:
    """An existing XML file whose root is ``<robot>``, checked before the URDF parser sees it."""
    from xml.etree import ElementTree

    path = existing_file(text)
    try:
        root = ElementTree.parse(path).getroot()
    except (ElementTree.ParseError, OSError) as error:
        raise argparse.ArgumentTypeError(f"{text}: not a URDF (not readable XML: {error})") from None
    if root.tag != "robot":
        raise argparse.ArgumentTypeError(f"{text}: not a URDF (root element <{root.tag}>, expected <robot>)")
    return path


def _writable(folder: Path, text: str) -> None:
    """Creates and removes a scratch directory in ``folder``: the one test that holds for
    every user, file system and permission scheme."""
    try:
        with tempfile.TemporaryDirectory(dir=folder):
            pass
    except OSError as error:
        raise argparse.ArgumentTypeError(f"{text}: cannot write in {folder} ({error.strerror})") from None


def output_file(text: str) -> Path:
    """A file to write: its directory exists and is writable, so no work is lost at the end."""
    path = Path(text)
    folder = path.parent
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a directory, not a file")
    if not folder.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: directory {folder} does not exist")
    _writable(folder, text)
    return path


def output_directory(text: str) -> Path:
    """A directory to write into, created later if missing: it, or the nearest part of its
    path that exists, is a writable directory."""
    path = Path(text)
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: {existing} is a file, not a directory")
    _writable(existing, text)
    return path


def limits_file(text: str):
    """A JSON object of :class:`~modalbrake.Limits` fields -> Limits; a missing or unknown
    field, bad JSON or a refused value is reported naming the file."""
    from dataclasses import MISSING, fields

    from ..limits import Limits

    path = existing_file(text)
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise argparse.ArgumentTypeError(f"{text}: not a readable JSON file ({error})") from None
    if not isinstance(data, dict):
        raise argparse.ArgumentTypeError(f"{text}: expected a JSON object of limit fields")
    declared = [f for f in fields(Limits) if f.init]
    required = [f.name for f in declared if f.default is MISSING and f.default_factory is MISSING]
    missing = [name for name in required if name not in data]
    unknown = sorted(set(data) - {f.name for f in declared})
    if missing or unknown:
        problems = ([f"missing field(s) {', '.join(missing)}"] if missing else []) + \
                   ([f"unknown field(s) {', '.join(unknown)}"] if unknown else [])
        raise argparse.ArgumentTypeError(f"{text}: {'; '.join(problems)}")
    try:
        return Limits(**data)
    except (ValueError, TypeError) as error:
        raise argparse.ArgumentTypeError(f"{text}: {error}") from None


@contextmanager
def user_input(source: str):
    """Reads what the user gave as ``source`` (an option, a file): its failures become one
    :class:`InvalidInputError` naming ``source``; modalbrake's own errors pass unchanged."""
    try:
        yield
    except ModalbrakeError:
        raise
    except OSError as error:
        named = error.filename is not None and str(error.filename) not in source
        where = f" {error.filename}:" if named else ""
        raise InvalidInputError(f"{source}:{where} {error.strerror or error}") from error
    except KeyError as error:
        raise InvalidInputError(f"{source}: missing field {error}") from error
    except (ValueError, TypeError, argparse.ArgumentTypeError) as error:
        raise InvalidInputError(f"{source}: {error}") from error


#: Seconds to reach a Dask scheduler before its address is reported as unreachable.
SCHEDULER_TIMEOUT = 10.0


def scheduler_address(text: str) -> str:
    """A Dask scheduler address that answers: a malformed or unreachable one is reported
    before any work starts (the sweep connects again itself)."""
    import socket

    from ..extras import MissingExtraError, require

    try:
        require(["map"], f"--scheduler {text}")
    except MissingExtraError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    from distributed.comm import parse_address, parse_host_port

    try:
        scheme, location = parse_address(text)
        if scheme not in ("tcp", "tls", "ws", "wss"):
            raise ValueError(f"scheme {scheme!r} is not a network address such as tcp://HOST:PORT")
        host, port = parse_host_port(location)
    except ValueError as error:
        raise argparse.ArgumentTypeError(f"{text}: {error}") from None
    try:
        socket.create_connection((host, port), timeout=SCHEDULER_TIMEOUT).close()
    except OSError as error:
        raise argparse.ArgumentTypeError(f"{text}: no scheduler answers ({error.strerror or error})") from None
    return text


def announce(args, text: str) -> None:
    """One line on stderr before a phase that takes seconds, unless ``--no-progress``."""
    if not getattr(args, "no_progress", False):
        print(f"modalbrake {args.command}: {text}", file=sys.stderr, flush=True)


def add_state_arguments(p, method: bool = False) -> None:
    """The robot options (like annexb's and map's), the state at the trigger and, with
    ``method``, ``--method`` (default: every planner method)."""
    p.add_argument("--robot", default="panda",
                   help="catalogue robot (panda, ur5, ur10, xarm7) or a JSON robot spec file (default panda)")
    p.add_argument("--urdf", type=urdf_file, help="a URDF file instead of --robot (needs --limits)")
    p.add_argument("--limits", type=limits_file,
                   help="limits JSON (q_min, q_max, dq_max, ddq_max, dddq_max, tau_max, dtau_max) for the arm or "
                        "the moving joints of --urdf (see docs/limits.md)")
    p.add_argument("--ee-frame", help="end-effector frame of --urdf (default: its last body)")
    p.add_argument("--payload", type=nonnegative_float, help="point-mass payload at the end effector [kg]")
    p.add_argument("--moving-joints", type=ints,
                   help="1-based joints that move, e.g. '1,2,4' (the Panda's default) or '1,2,3,4,5,6,7' "
                        "(other robots: every arm joint)")
    if method:
        from ..planner import METHODS

        p.add_argument("--method", choices=METHODS, help="one planner method (default: every method)")
    p.add_argument("--q", type=floats, help="joint positions of the moving joints [rad] (default: ready pose)")
    p.add_argument("--dq", type=floats, help="joint velocities [rad/s] (default: --speed x dq_max)")
    p.add_argument("--ddq", type=floats, help="joint accelerations [rad/s^2] (default: 0)")
    p.add_argument("--speed", type=float, default=0.5, help="fraction of dq_max for the default dq (0.5)")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")


def methods(args) -> tuple:
    """The planner methods ``--method`` names: one, or every method."""
    from ..planner import METHODS

    return tuple(METHODS) if getattr(args, "method", None) is None else (args.method,)


def robot_and_state(args):
    """The robot of the robot options and (q, dq, ddq) from the state options."""
    from ..payload import Payload
    from ..robot import Robot
    from ..catalogue import spec

    payload = None if args.payload is None else Payload.point(args.payload)
    if args.urdf is None:
        if args.limits is not None or args.ee_frame is not None:
            raise InvalidInputError("--limits and --ee-frame apply to --urdf only", field="urdf")
        moving = args.moving_joints if args.moving_joints is not None or args.robot != "panda" else [1, 2, 4]
        with user_input(f"--robot {args.robot} --moving-joints"):
            robot = spec(args.robot).robot(moving_joints=moving, payload=payload)
    else:
        if args.limits is None:
            raise InvalidInputError("--urdf needs --limits FILE.json: a URDF has no acceleration, jerk and "
                                    "torque-rate limits", field="limits")
        with user_input(f"--urdf {args.urdf}"):
            robot = Robot.from_urdf(args.urdf, args.limits, args.moving_joints, ee_frame=args.ee_frame,
                                    payload=payload)
    q = np.array(args.q) if args.q is not None else robot.neutral()
    dq = np.array(args.dq) if args.dq is not None else args.speed * robot.limits.dq_max
    ddq = np.array(args.ddq) if args.ddq is not None else np.zeros(robot.dofs)
    with user_input("--q, --dq, --ddq"):
        q, dq, ddq = admit(q, dq, ddq, robot.dofs, robot.moving_joints)
    return robot, q, dq, ddq


def start_warnings(robot, q, dq, ddq) -> dict:
    """The limits the start breaks (modalbrake/start_state.py): ``start_flags`` and one
    ``warnings`` line per limit, for the JSON output and the human one."""
    found = excesses(robot.limits, q, dq, ddq, robot.nonlinear_effects(q, dq), robot.moving_joints,
                     M=robot.mass_matrix(q))
    return dict(start_flags=sorted(flags(found)), warnings=warnings(found))


def print_warnings(lines) -> None:
    """The human output's warnings, one line each."""
    for line in lines:
        print(f"warning: {line}")
