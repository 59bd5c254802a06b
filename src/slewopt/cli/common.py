"""Helpers shared by the subcommands: loading, JSON output, number formatting."""

from __future__ import annotations

import json
from typing import Any

from slewopt.problem.load import load_problem
from slewopt.problem.spec import Problem, RigidBodyProblem
from slewopt.results import plain, text_table


def add_problem_argument(parser) -> None:
    """The positional ``PROBLEM`` argument (a TOML problem file)."""
    parser.add_argument("problem", metavar="PROBLEM", help="problem file (TOML), e.g. "
                        "problems/tamu1991.toml")


def load(args, *, rigid: bool = False) -> Problem | RigidBodyProblem:
    """Load the problem named on the command line (a rigid-body one only if ``rigid``)."""
    problem = load_problem(args.problem)
    if isinstance(problem, RigidBodyProblem) and not rigid:
        raise ValueError(f"{args.problem}: a rigid-body problem (kind = 'rigid-body'); only "
                         "mintime takes one")
    return problem


def dumps(obj: dict[str, Any]) -> str:
    """JSON text of ``obj`` (numpy values converted, non-finite numbers as null)."""
    return json.dumps(plain(obj), indent=2, allow_nan=False)


def table(headers: list[str], rows: list[list[str]]) -> str:
    """A plain-text table with right-aligned columns."""
    return text_table(headers, rows)
