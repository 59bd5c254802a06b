"""``slewopt compare PROBLEM``: bang-bang against shaped torque on the flexible model."""

from __future__ import annotations

import sys

from slewopt.cli.commands import HELP
from slewopt.cli.common import add_problem_argument, dumps, load
from slewopt.jobs.comparison import compare
from slewopt.model import DEFAULT_ELEMENTS, MODEL_KINDS
from slewopt.progress import Reporter

__all__ = ["register", "run"]


def register(sub) -> None:
    """Add the ``compare`` subcommand."""
    p = sub.add_parser("compare", help=HELP["compare"])
    add_problem_argument(p)
    p.add_argument("--modes", type=int, default=None, metavar="N",
                   help="flexible modes of the plant (default 10, or all a lumped model has "
                   "when fewer)")
    p.add_argument("--elements", type=int, default=DEFAULT_ELEMENTS, metavar="NE",
                   help=f"finite elements per beam (default {DEFAULT_ELEMENTS})")
    p.add_argument("--model", choices=MODEL_KINDS, default="fe",
                   help="modal model: finite elements or exact modes "
                   "(default fe)")
    p.add_argument("--alpha", type=float, default=None,
                   help="shaping parameter of the torque-shaped and versine profiles "
                   "in [0, 0.25] (default: the problem's maneuver.alpha)")
    p.add_argument("--level", type=float, default=None, metavar="E",
                   help="residual-energy level of the robustness band, in the problem's "
                   "torque unit times rad (default: 1e-3 of bang-bang's)")
    p.add_argument("--mintime-modes", type=int, default=2, metavar="K",
                   help="also compare the certified minimum-time slew of the rigid + K-mode "
                   "model, flown on the full plant (default 2; -1 to skip)")
    p.add_argument("--robustness-points", type=int, default=201, metavar="N",
                   help="frequency factors of the robustness study over [0.5, 1.5] "
                   "(default 201)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="save a figure (PNG, PDF, SVG; default: none)")
    p.set_defaults(run=run)


def run(args) -> int:
    """Print the comparison table (text or JSON), optionally save the figure."""
    progress = Reporter("compare")  # stderr only: stdout stays one JSON document

    res = compare(load(args), modes=args.modes, elements=args.elements, model=args.model,
                  alpha=args.alpha,
                  level=args.level, mintime_modes=args.mintime_modes,
                  robustness_points=args.robustness_points, progress=progress)
    for note in res.data["notes"]:
        print(f"slewopt compare: {note}", file=sys.stderr)
    if args.plot:
        progress(f"plotting {args.plot}")
        res.plot(args.plot)
    print(dumps(res.to_dict()) if args.json else res.summary())
    return 0
