"""``slewopt`` command line: one subcommand per module in :mod:`slewopt.cli`."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from slewopt import __version__
from slewopt._io import FIGURE_FORMATS, check_output_path
from slewopt.cli.commands import COMMANDS, HELP
from slewopt.problem.errors import ProblemError

#: output flags (argparse destinations) checked before any computation: figures, and stems /
#: folders that take any name
_FIGURE_OUTPUTS = ("plot", "plot_mu")
_OTHER_OUTPUTS = ("save",)


def _negative_values(argv: list[str]) -> list[str]:
    """``--gains -600,800,0`` as ``--gains=-600,800,0``: argparse would read a value that
    starts with ``-`` (and is not a plain number) as an option."""
    out: list[str] = []
    it = iter(range(len(argv)))
    for i in it:
        tok = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if (tok.startswith("--") and "=" not in tok and len(nxt) > 1 and nxt[0] == "-"
                and (nxt[1].isdigit() or nxt[1] == ".")):
            out.append(f"{tok}={nxt}")
            next(it, None)
        else:
            out.append(tok)
    return out


def _check_outputs(args: argparse.Namespace) -> None:
    for dest in _FIGURE_OUTPUTS + _OTHER_OUTPUTS:
        value = getattr(args, dest, None)
        if value is not None:
            flag = "--" + dest.replace("_", "-")
            check_output_path(value, flag, FIGURE_FORMATS if dest in _FIGURE_OUTPUTS else None)


class _OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (``prog: error: ...``), no usage block."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _command_of(argv: Sequence[str]) -> str | None:
    """The subcommand ``argv`` asks for (its first token that is not an option), if any."""
    for tok in argv:
        if not tok.startswith("-"):
            return tok if tok in COMMANDS else None
    return None


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser: every subcommand fully registered, or with ``argv`` only the one it
    asks for (the others listed by name and help, their modules not imported)."""
    parser = _OneLineParser(
        prog="slewopt",
        description="Near-minimum-time slews of flexible structures (Junkins, Rahman & Bang 1991).",
    )
    parser.add_argument("--version", action="version", version=f"slewopt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    wanted = None if argv is None else _command_of(argv)
    for name, module in COMMANDS.items():
        if argv is None or name == wanted:
            importlib.import_module(module).register(sub)
        else:
            sub.add_parser(name, help=HELP[name])
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``slewopt``; returns the process exit code (2 for a bad problem or argument, 1 for
    a solve or simulation that failed, with the reason)."""
    argv = _negative_values(list(sys.argv[1:] if argv is None else argv))
    args = build_parser(argv).parse_args(argv)
    try:
        _check_outputs(args)
        return int(args.run(args) or 0)
    except BrokenPipeError:  # `slewopt ... --json | head`: the reader left; not an error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except ProblemError as exc:
        print(f"slewopt: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"slewopt {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that could not be read or written after all
        where = f": {exc.filename}" if exc.filename else ""
        print(f"slewopt {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except RuntimeError as exc:  # solver failures (OCPSolveError, SimulationError, ...)
        print(f"slewopt {args.command}: failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
