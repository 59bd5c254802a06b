"""``slewopt`` command line: one subcommand per module in :mod:`slewopt.cli`."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from slewopt import __version__
from slewopt.cli import check, compare, frontier, mintime, modes, simulate, surfaces, tune
from slewopt.problem.errors import ProblemError

COMMANDS = (check, modes, compare, surfaces, mintime, frontier, simulate, tune)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="slewopt",
        description="Near-minimum-time slews of flexible structures (Junkins, Rahman & Bang 1991).",
    )
    parser.add_argument("--version", action="version", version=f"slewopt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``slewopt``; returns the process exit code (2 for a bad problem or argument, 1 for
    a solve or simulation that failed, with the reason)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except ProblemError as exc:
        print(f"slewopt: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"slewopt {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:  # solver failures (OCPSolveError, SimulationError, ...)
        print(f"slewopt {args.command}: failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
