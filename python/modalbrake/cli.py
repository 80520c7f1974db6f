"""The ``modalbrake`` command line."""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import NoReturn, Optional, Sequence

from .errors import ModalbrakeError


def _one_line(message: str) -> str:
    return " ".join(str(message).split())


class _Parser(argparse.ArgumentParser):
    """Reports a bad argument in one line, not the usage block (``--help`` shows that)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {_one_line(message)} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    from . import __version__
    from .commands import COMMANDS

    parser = _Parser(prog="modalbrake", description=__doc__)
    parser.add_argument("--version", action="version", version=f"modalbrake {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        importlib.import_module(f".commands.{name}", __package__).add_parser(sub)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    from .commands import EXTRAS_OF
    from .extras import require

    args = build_parser().parse_args(argv)
    try:
        require(EXTRAS_OF.get(args.command.replace("-", "_"), []), f"modalbrake {args.command}")
        return args.run(args)
    except ModalbrakeError as error:  # a refused input: say why, no traceback
        print(f"modalbrake {args.command}: error: {_one_line(error)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
