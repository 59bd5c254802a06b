"""``slewopt mintime PROBLEM``: the true minimum-time rest-to-rest slew."""

from __future__ import annotations

from slewopt.cli import mintime_variants
from slewopt.cli.commands import HELP
from slewopt.cli.common import add_problem_argument, dumps, load
from slewopt.jobs.mintime import min_time
from slewopt.model import DEFAULT_ELEMENTS, MODEL_KINDS
from slewopt.ocp.solve import COLLOCATION_BUDGET, TRANSCRIPTIONS
from slewopt.progress import Reporter

__all__ = ["register", "run"]


def register(sub) -> None:
    """Add the ``mintime`` subcommand."""
    p = sub.add_parser("mintime", help=HELP["mintime"])
    add_problem_argument(p)
    p.add_argument("--modes", type=int, default=None, metavar="N",
                   help="flexible modes (default 2, or all a lumped model has when fewer)")
    p.add_argument("--elements", type=int, default=DEFAULT_ELEMENTS, metavar="NE",
                   help=f"finite elements per beam (default {DEFAULT_ELEMENTS})")
    p.add_argument("--model", choices=MODEL_KINDS, default="fe",
                   help="modal model: finite elements (fe, default) or the exact "
                   "characteristic-equation modes (exact); lumped problems are exact either way")
    p.add_argument("--method", choices=("auto", "costate", "collocation"), default="auto",
                   help="costate continuation (falling back to collocation: auto, default), "
                   "costate only, or the collocation pipeline")
    p.add_argument("--transcription", choices=sorted(TRANSCRIPTIONS), default="trapezoidal",
                   help="collocation scheme (default trapezoidal)")
    p.add_argument("--mesh", type=int, default=None, metavar="N",
                   help="collocation intervals, 2 to 20000 (default: scaled to the "
                   "highest mode)")
    p.add_argument("--time-budget", type=float, default=None, metavar="S",
                   help=f"wall seconds the collocation pipeline may run (default "
                   f"{COLLOCATION_BUDGET:g}); at the budget it stops and says how far it got")
    p.add_argument("--rate-limit", type=float, default=None, metavar="R",
                   help="torque-rate limit |du/dt| <= R, in the problem's torque unit per s "
                   "(default: the file's maneuver.torque_rate_limit, if any); solved to exact "
                   "switch times and certified")
    mintime_variants.add_arguments(p)
    p.add_argument("--starts", type=int, default=None, metavar="N",
                   help="rigid-body problems: starting guesses of the collocation (default 4: "
                   "the eigenaxis rotation both ways round, then perturbed ones)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="save a figure (PNG, PDF, SVG; default: none)")
    p.add_argument("--save", metavar="STEM", help="write STEM.json (summary) and STEM.npz "
                   "(histories; default: none)")
    p.set_defaults(run=run)


def run(args) -> int:
    """Solve and print the result (text or JSON)."""
    problem = load(args, rigid=True)

    progress = Reporter("mintime")  # stderr only: stdout stays one JSON document

    res = min_time(problem, args.modes, elements=args.elements, model=args.model,
                   method=args.method, transcription=args.transcription, mesh=args.mesh,
                   rate_limit=args.rate_limit, robust=args.robust,
                   robust_models=args.robust_models, starts=args.starts, progress=progress,
                   time_budget=args.time_budget)
    if args.plot:
        progress(f"plotting {args.plot}")
        res.plot(args.plot)
        progress("plot written")
    if args.save:
        res.save(args.save)
    print(dumps(res.to_dict()) if args.json else res.summary())
    return 0
