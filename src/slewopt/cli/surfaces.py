"""``slewopt surfaces PROBLEM``: the paper's Figs 5, 6 (and 7, with ``--mu-gains``) over
(alpha, u_max)."""

from __future__ import annotations

from slewopt.cli.commands import HELP
from slewopt.cli.common import add_problem_argument, dumps, load
from slewopt.jobs.surface_maps import FAMILIES, surfaces
from slewopt.model import DEFAULT_ELEMENTS
from slewopt.progress import Reporter

__all__ = ["register", "run"]


def register(sub) -> None:
    """Add the ``surfaces`` subcommand."""
    p = sub.add_parser("surfaces", help=HELP["surfaces"])
    add_problem_argument(p)
    p.add_argument("--modes", type=int, default=None, metavar="N",
                   help="flexible modes (default 6, as the paper, or all a lumped model has "
                   "when fewer)")
    p.add_argument("--elements", type=int, default=DEFAULT_ELEMENTS, metavar="NE",
                   help=f"finite elements per beam (default {DEFAULT_ELEMENTS})")
    p.add_argument("--grid", type=int, default=50, metavar="N",
                   help="points per axis, 2 to 1000 (default 50)")
    p.add_argument("--alpha-max", type=float, default=0.24,
                   help="largest alpha, in (0, 0.25) (default 0.24)")
    p.add_argument("--umax-range", nargs="+", default=None, metavar="LO,HI",
                   help="u_max range as multiples of the problem's torque limit (default "
                   "0.25,2.5; the older form LO HI is accepted too)")
    p.add_argument("--family", choices=sorted(FAMILIES), default="torque-shaped",
                   help="reference family (default torque-shaped)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE",
                   help="save Figs 5 and 6 (PNG, PDF, SVG; default: none)")
    p.add_argument("--mu-gains", metavar="G1,G2,G3", default=None,
                   help="also compute Fig 7, max mu of Eq 22 along each reference, for these "
                   "law II gains (problem units, g2 > 0), e.g. 3000,800,0 "
                   "(default: none)")
    p.add_argument("--mu-rate", type=float, default=1000.0, metavar="HZ",
                   help="samples per second [Hz] along each reference for Fig 7 "
                   "(default 1000)")
    p.add_argument("--plot-mu", metavar="FILE", help="save Fig 7 (needs --mu-gains; default: none)")
    p.set_defaults(run=run)


def run(args) -> int:
    """Compute the surfaces; print a summary (text or JSON), optionally save the figure."""
    if args.plot_mu and not args.mu_gains:
        raise ValueError("--plot-mu: needs --mu-gains (Fig 7 depends on the gains)")

    progress = Reporter("surfaces")  # stderr only: stdout stays one JSON document

    umax_range = (0.25, 2.5) if args.umax_range is None else " ".join(args.umax_range)
    res = surfaces(load(args), modes=args.modes, elements=args.elements, grid=args.grid,
                   alpha_max=args.alpha_max, umax_range=umax_range, family=args.family,
                   mu_gains=args.mu_gains, mu_rate=args.mu_rate, progress=progress)
    if args.plot:
        progress(f"plotting {args.plot}")
        res.plot(args.plot)
    if args.plot_mu:
        progress(f"plotting {args.plot_mu}")
        res.plot_mu(args.plot_mu)
    print(dumps(res.to_dict()) if args.json else res.summary())
    return 0
