"""``slewopt compare PROBLEM``: bang-bang against shaped torque on the flexible model, open loop
or (``--closed-loop``) flown with feedback in the realistic loop."""

from __future__ import annotations

import os
import sys

from slewopt.cli.commands import HELP
from slewopt.cli.common import add_problem_argument, dumps, load
from slewopt.jobs.comparison import compare
from slewopt.jobs.loop_comparison import LOOP_LAWS
from slewopt.model import DEFAULT_ELEMENTS, MODEL_KINDS
from slewopt.progress import Reporter
from slewopt.references.spec import SPEC_HELP

__all__ = ["register", "run"]


def register(sub) -> None:
    """Add the ``compare`` subcommand."""
    p = sub.add_parser("compare", help=HELP["compare"])
    add_problem_argument(p)
    p.add_argument("--modes", type=int, default=None, metavar="N",
                   help="flexible modes of the plant (default 10, or all a lumped model has "
                   "when fewer)")
    p.add_argument("--elements", type=int, default=None, metavar="NE",
                   help=f"finite elements per beam (default {DEFAULT_ELEMENTS}; with "
                   "--closed-loop 12)")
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
    g = p.add_argument_group("closed loop", "every reference flown in the realistic loop of "
                             "the problem's [experiment] (75 Hz, sensors, friction, "
                             "disturbances), nominal and over fresh plant draws of "
                             "[uncertainty]")
    g.add_argument("--closed-loop", action="store_true",
                   help="fly torque-shaped, bang-bang, versine, zv, zvd, zvdd, ei and mintime "
                   "with feedback (default modes 6, elements 12, as tune)")
    g.add_argument("--law", choices=LOOP_LAWS, default=None,
                   help="II: the rigid reference (default); exact: Eq 20, the design model's "
                   "flexible response to the reference torque")
    g.add_argument("--gains", default=None, metavar="G1,G2,G3",
                   help="the gains every reference flies, in the problem's torque unit per rad, "
                   "per rad/s and dimensionless (default the paper's 3000,800,0)")
    g.add_argument("--tuned", action="store_true",
                   help="also give each reference its own gains, searched over a fleet of "
                   "plant draws as tune --fleet (the same fleet for all)")
    g.add_argument("--draws", type=int, default=None, metavar="D",
                   help="fresh plant draws every reference is flown on (default 1000)")
    g.add_argument("--seed", type=int, default=None,
                   help="seed of the noise, the fresh draws and the fleet (default 0)")
    g.add_argument("--fleet", type=int, default=None, metavar="K",
                   help="with --tuned: plant draws of the gain search (default 32)")
    g.add_argument("--popsize", type=int, default=None,
                   help="with --tuned: population per free gain (default 4)")
    g.add_argument("--generations", type=int, default=None,
                   help="with --tuned: generations of the search (default 8)")
    g.add_argument("--reference", action="append", default=None, metavar="SPEC",
                   dest="references",
                   help="fly this reference instead of the catalogue (repeat for several, in "
                   "order): " + SPEC_HELP)
    g.add_argument("--duration", type=float, default=None, metavar="S",
                   help="length of every run [s] (default experiment.duration)")
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help="processes the references are flown and tuned on (default: the "
                   "machine's cores, at most 8); the numbers do not depend on it")
    g.add_argument("--save", metavar="STEM",
                   help="write STEM.json and STEM.npz (every draw of every reference)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="save a figure (PNG, PDF, SVG; default: none)")
    p.set_defaults(run=run)


def run(args) -> int:
    """Print the comparison table (text or JSON), optionally save the figure."""
    progress = Reporter("compare")  # stderr only: stdout stays one JSON document

    loop = {k: v for k, v in (("law", args.law), ("gains", args.gains), ("draws", args.draws),
                              ("seed", args.seed), ("fleet", args.fleet),
                              ("popsize", args.popsize), ("generations", args.generations),
                              ("references", args.references), ("duration", args.duration),
                              ("workers", args.workers)) if v is not None}
    if args.closed_loop:
        loop["closed_loop"] = True
    if args.tuned:
        loop["tuned"] = True
    if args.closed_loop and args.workers is None:
        loop["workers"] = min(8, os.cpu_count() or 1)
    if args.save and not args.closed_loop:
        raise ValueError("--save: only with --closed-loop")
    elements = args.elements
    if elements is None and not args.closed_loop:
        elements = DEFAULT_ELEMENTS  # the closed loop's default (12) is the job's
    res = compare(load(args), modes=args.modes, elements=elements, model=args.model,
                  alpha=args.alpha,
                  level=args.level, mintime_modes=args.mintime_modes,
                  robustness_points=args.robustness_points, progress=progress, **loop)
    for note in res.data["notes"]:
        print(f"slewopt compare: {note}", file=sys.stderr)
    if args.plot:
        progress(f"plotting {args.plot}")
        res.plot(args.plot)
    if args.save:
        for path in res.save(args.save):
            progress(f"wrote {path}")
    print(dumps(res.to_dict()) if args.json else res.summary())
    return 0
