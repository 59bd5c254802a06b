"""``slewopt frontier PROBLEM``: minimum time against the torque-rate limit, beside shaping."""

from __future__ import annotations

import sys

from slewopt.cli.commands import HELP
from slewopt.cli.common import add_problem_argument, dumps, load
from slewopt.jobs.frontier import DEFAULT_ALPHAS, frontier
from slewopt.model import DEFAULT_ELEMENTS


def register(sub) -> None:
    """Add the ``frontier`` subcommand."""
    p = sub.add_parser("frontier", help=HELP["frontier"])
    add_problem_argument(p)
    p.add_argument("--modes", type=int, default=None, metavar="N",
                   help="flexible modes of the model (default 2, or all a lumped model has "
                   "when fewer)")
    p.add_argument("--elements", type=int, default=DEFAULT_ELEMENTS, metavar="NE",
                   help=f"finite elements per beam (default {DEFAULT_ELEMENTS})")
    p.add_argument("--rates", default=None, metavar="R1,R2,...",
                   help="torque-rate limits in the problem's torque unit per second (default: "
                   "the max rates of the torque-shaped profiles at alpha = "
                   + ", ".join(f"{a:g}" for a in DEFAULT_ALPHAS) + ")")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE",
                   help="save the figure (format from the extension: png, pdf, svg, ...)")
    p.set_defaults(run=run)


def run(args) -> int:
    """Solve the frontier and print it (text or JSON)."""
    problem = load(args)

    def progress(msg: str) -> None:
        print(f"[frontier] {msg}", file=sys.stderr, flush=True)

    res = frontier(problem, modes=args.modes, elements=args.elements, rates=args.rates,
                   progress=progress)
    if args.plot:
        res.figure(args.plot)
    if args.json:
        d = res.to_dict()
        for key in ("torque_limit", "units"):  # the command's JSON, as it was
            d.pop(key)
        print(dumps(d))
        return 0
    print(res.summary())
    return 0
