"""``slewopt simulate PROBLEM --law I|II|exact``: fly the slew in closed loop."""

from __future__ import annotations

from slewopt.cli.common import add_problem_argument, dumps, load
from slewopt.jobs.inputs import PAPER_GAINS, gains_si
from slewopt.jobs.simulation import parse_impulses, simulate
from slewopt.loop.experiment import LAWS
from slewopt.model import DEFAULT_ELEMENTS, MODEL_KINDS
from slewopt.references.spec import SPEC_HELP

__all__ = ["PAPER_GAINS", "parse_gains", "parse_impulses", "register", "run"]


def register(sub) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser("simulate", help="closed-loop slew with law I, II or Eq 20")
    add_problem_argument(p)
    p.add_argument("--law", choices=LAWS, required=True,
                   help="I: fixed-point; II: rigid reference (Eq 17); exact: Eq 20 "
                   "(required, no default)")
    p.add_argument("--gains", metavar="G1,G2,G3", default=None,
                   help="gains in the problem's torque unit per rad, per rad/s, and "
                   "dimensionless (default: the paper's, 600,800,0 for law I and 3000,800,0 "
                   "for II, in the problem's torque unit)")
    p.add_argument("--alpha", type=float, default=None,
                   help="torque-shaping parameter of the reference in [0, 0.25], law II and "
                   "exact only (default: the problem's maneuver.alpha)")
    p.add_argument("--umax", type=float, default=None,
                   help="torque limit in the problem's torque unit (default: the problem's)")
    p.add_argument("--ideal", action="store_true",
                   help="the exact continuous law on the undamped model: no sampling, sensors, "
                   "friction, noise or disturbance (torque saturation stays)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the disturbance and gauge noise, >= 0 (default 0)")
    p.add_argument("--modes", type=int, default=None, metavar="N",
                   help="flexible modes of the plant (default 10, or all a lumped model has "
                   "when fewer)")
    p.add_argument("--elements", type=int, default=DEFAULT_ELEMENTS, metavar="NE",
                   help=f"finite elements per beam (default {DEFAULT_ELEMENTS})")
    p.add_argument("--model", choices=MODEL_KINDS, default="fe", help="modal model (default fe)")
    p.add_argument("--duration", type=float, default=None,
                   help="length of the run [s] (default: the problem's "
                   "experiment.duration)")
    p.add_argument("--band", type=float, default=0.02,
                   help="settling band, a fraction of the slew in (0, 1) "
                   "(default 0.02)")
    p.add_argument("--damping", type=float, default=None, metavar="ZETA",
                   help="modal damping of the flexible modes (default: "
                   "experiment.damping_ratio, or the structure's with --ideal)")
    p.add_argument("--plant", choices=("linear", "nonlinear"), default="linear",
                   help="linear (default) or nonlinear: the large-slew model with its higher-order "
                   "(centrifugal, "
                   "Coriolis) terms, integrated by CVODES (slower; --ideal then flies a 2 kHz "
                   "sampled stand-in)")
    p.add_argument("--allow-unstable", action="store_true",
                   help="simulate gains outside the Lyapunov-stable region")
    p.add_argument("--open-loop", action="store_true",
                   help="no feedback: the law's reference torque alone (law II or exact)")
    p.add_argument("--no-friction", action="store_true", help="no bearing friction (Eq 23)")
    p.add_argument("--impulse", action="append", default=[], metavar="T,J",
                   help="impulsive hub disturbance at T s of J (problem's torque unit * s), "
                   "e.g. 1.5,10; repeatable")
    p.add_argument("--reference", default=None, metavar="SPEC",
                   help="the reference law II or exact flies: " + SPEC_HELP
                   + " (values in the problem's units; default torque-shaped; law I has none)")
    p.add_argument("--save-reference", default=None, metavar="FILE.csv",
                   help="write the reference (time, torque, torque rate, rigid angle and rate, "
                   "the flexible reference's outputs) as CSV in the problem's units")
    p.add_argument("--save-reference-rate", type=float, default=None, metavar="HZ",
                   help="sample rate of --save-reference (default: the loop's sample rate)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE",
                   help="save the histories (PNG, PDF, SVG; default: none)")
    p.set_defaults(run=run)


def parse_gains(text: str | None, law: str, torque_unit: str) -> tuple[float, float, float]:
    """Gains in display units -> SI."""
    return gains_si(text, law, torque_unit)


def run(args) -> int:
    """Simulate and print the metrics (text or JSON)."""
    result = simulate(load(args), args.law, gains=args.gains, alpha=args.alpha, umax=args.umax,
                      ideal=args.ideal, seed=args.seed, modes=args.modes, model=args.model,
                      elements=args.elements, duration=args.duration, band=args.band,
                      damping=args.damping, plant=args.plant,
                      allow_unstable=args.allow_unstable, open_loop=args.open_loop,
                      no_friction=args.no_friction, impulse=args.impulse,
                      reference=args.reference, save_reference=args.save_reference,
                      save_reference_rate=args.save_reference_rate)
    if args.plot:
        result.plot(args.plot)
    print(dumps(result.to_dict()) if args.json else result.summary())
    return 0
