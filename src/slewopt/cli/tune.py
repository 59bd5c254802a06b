"""``slewopt tune PROBLEM --law I|II``: gains inside the stable region, validated by Monte Carlo."""

from __future__ import annotations

import sys

from slewopt.cli.commands import HELP
from slewopt.cli.common import add_problem_argument, dumps, load
from slewopt.design.search import OBJECTIVES
from slewopt.jobs.tuning import TUNE_LAWS, tune
from slewopt.references.spec import SPEC_HELP

__all__ = ["register", "run"]


def register(sub) -> None:
    """Add the ``tune`` subcommand."""
    p = sub.add_parser("tune", help=HELP["tune"])
    add_problem_argument(p)
    p.add_argument("--law", choices=TUNE_LAWS, required=True,
                   help="I: fixed-point; II: rigid torque-shaped reference; exact: Eq 20, the "
                   "design model's flexible response to the torque shape (required)")
    p.add_argument("--objective", choices=sorted(OBJECTIVES), default=None,
                   help="what to minimize (default: the problem's [tuning] objective, else "
                   "settling_time)")
    p.add_argument("--max-overshoot", type=float, default=None, metavar="DEG",
                   help="overshoot bound in the problem's angle unit, deg for tamu1991 "
                   "(default: the problem's [tuning], else none)")
    p.add_argument("--max-settling", type=float, default=None, metavar="S",
                   help="settling-time bound [s], > 0 (default: the problem's [tuning], else none)")
    p.add_argument("--max-saturation", type=float, default=None, metavar="S",
                   help="bound on the time at the torque limit [s] (default: [tuning], else none)")
    p.add_argument("--min-margin", type=float, default=None,
                   help="required 1 - spectral radius of the sampled loop (default: [tuning], "
                   "else 1e-3)")
    p.add_argument("--no-constraints", action="store_true",
                   help="ignore the problem file's [tuning] constraints")
    p.add_argument("--g1-max", type=float, default=None,
                   help="upper bound of g1 in the problem's torque unit per rad "
                   "(default: 10x the torque limit per rad)")
    p.add_argument("--g2-max", type=float, default=None, metavar="G2",
                   help="upper bound of g2, torque unit per rad/s (default: 5x the torque limit)")
    p.add_argument("--tune-g3", action="store_true",
                   help="also search g3 (dimensionless) in [-3.5, 4]")
    p.add_argument("--reference", default=None, metavar="SPEC",
                   help="laws II and exact: the reference flown (default torque-shaped); "
                   "torque-shaped and versine keep their alpha knob (--alpha, --tune-alpha), "
                   "any other is flown as designed and only the gains are searched: "
                   + SPEC_HELP)
    p.add_argument("--alpha", type=float, default=None,
                   help="laws II and exact: the reference's alpha (default: the problem's)")
    p.add_argument("--ref-umax", type=float, default=None, metavar="U",
                   help="laws II and exact: the reference's u_max in the problem's torque unit "
                   "(default: the torque limit); the actuator keeps the problem's torque limit")
    p.add_argument("--umax", default=None, metavar="U",
                   help="refused with a message: the reference's u_max is --ref-umax (--umax "
                   "means the actuator's torque limit, as in simulate)")
    p.add_argument("--umax-range", default=None, metavar="LO,HI",
                   help="refused with a message: the old spelling of --ref-umax-range")
    p.add_argument("--tune-alpha", action="store_true",
                   help="law II: also search alpha in [0, 0.24]")
    p.add_argument("--tune-umax", action="store_true",
                   help="law II: also search the reference's u_max in --ref-umax-range")
    p.add_argument("--ref-umax-range", default=None, metavar="LO,HI",
                   help="law II: u_max search range, torque unit (default: 0.5 to 1 x the "
                   "torque limit; never above it)")
    p.add_argument("--max-mu", type=float, default=None, metavar="DEG_S",
                   help="law II: bound on max mu(t) of Eq 22 along the reference, the "
                   "problem's angle unit per second, deg/s for tamu1991; computed on the "
                   "paper's model as Fig 7 (default: the problem's [tuning], else none)")
    p.add_argument("--robust", action="store_true",
                   help="also fly every candidate on four corners of the [uncertainty] box "
                   "(robust_* objectives, Pareto front against robustness)")
    p.add_argument("--worst-case", action="store_true",
                   help="with --robust: check overshoot and settling on the worst corner")
    p.add_argument("--fleet", type=int, default=None, metavar="K",
                   help="fly every candidate on K plant draws of [uncertainty] (the same draws "
                   "and noise for every candidate: common random numbers; never the "
                   "validation's), 1 to 1024: minimize the --quantile of the objective over "
                   "them, each constraint to hold in at least --chance of them (default: "
                   "nominal plant)")
    p.add_argument("--quantile", type=float, default=None, metavar="Q",
                   help="with --fleet: quantile of the objective over the draws, in (0, 1) "
                   "(default 0.95)")
    p.add_argument("--chance", type=float, default=None, metavar="P",
                   help="with --fleet: fraction of the draws each constraint must hold on, in "
                   "(0, 1] (default: --quantile)")
    p.add_argument("--draws", type=int, default=100, metavar="N",
                   help="Monte Carlo plant draws of the validation (fresh: never the search's), "
                   "1 to 10000 (default 100; more: slewopt sweep)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="length of every run [s] (default: experiment.duration); the "
                   "residual vibration energy is measured at its end")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the search, the noise and the draws, >= 0 (default 0)")
    p.add_argument("--modes", type=int, default=None, metavar="N",
                   help="flexible modes (default 6, or all a lumped model has when fewer)")
    p.add_argument("--elements", type=int, default=12, metavar="NE",
                   help="finite elements per beam (default 12)")
    p.add_argument("--damping", type=float, default=None, metavar="ZETA",
                   help="modal damping of the flexible modes (default: "
                   "experiment.damping_ratio, or the structure's with --ideal)")
    p.add_argument("--popsize", type=int, default=None,
                   help="population per free parameter, 2 to 200 (default 16; 4 with --fleet)")
    p.add_argument("--generations", type=int, default=None,
                   help="generations of the differential-evolution search, 1 to 1000 (default 15; "
                   "8 with --fleet)")
    p.add_argument("--ideal", action="store_true", help="search in the ideal setting (undamped "
                   "model, exact sensors, no friction or noise; flown as a 2 kHz sampled "
                   "stand-in of the continuous law, batched); the validation is always realistic")
    p.add_argument("--gains", metavar="G1,G2,G3", default=None,
                   help="skip the search: evaluate and validate these gains (problem units), "
                   "e.g. the paper's hand-tuned ones (default: search)")
    p.add_argument("--save", metavar="STEM", help="write STEM.npz (every evaluated point, its "
                   "objective, constraint violation and metrics, the winner, the validation "
                   "metrics) and STEM.csv (every evaluated point, SI units; default: none)")
    p.add_argument("--plot", metavar="FILE",
                   help="save the search and validation figure (default: none)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)


def run(args) -> int:
    """Tune, validate and report."""

    def progress(msg: str) -> None:
        print(f"[tune] {msg}", file=sys.stderr, flush=True)

    for old, new in (("umax", "--ref-umax"), ("umax_range", "--ref-umax-range")):
        if getattr(args, old) is not None:
            raise ValueError(f"--{old.replace('_', '-')}: in tune the reference's u_max is "
                             f"{new}; --umax means the actuator's torque limit (as in slewopt "
                             "simulate), which tune keeps at the problem's")
    result = tune(load(args), args.law, objective=args.objective,
                  max_overshoot=args.max_overshoot, max_settling=args.max_settling,
                  max_saturation=args.max_saturation, min_margin=args.min_margin,
                  no_constraints=args.no_constraints, g1_max=args.g1_max, g2_max=args.g2_max,
                  tune_g3=args.tune_g3, alpha=args.alpha, ref_umax=args.ref_umax,
                  tune_alpha=args.tune_alpha, tune_umax=args.tune_umax,
                  ref_umax_range=args.ref_umax_range, max_mu=args.max_mu, robust=args.robust,
                  worst_case=args.worst_case, fleet=args.fleet, quantile=args.quantile,
                  chance=args.chance, draws=args.draws, duration=args.duration,
                  seed=args.seed, modes=args.modes, elements=args.elements,
                  damping=args.damping, popsize=args.popsize, generations=args.generations,
                  ideal=args.ideal, gains=args.gains, reference=args.reference,
                  progress=progress)
    if args.save:
        result.save(args.save)
    if args.plot:
        result.plot(args.plot)
    print(dumps(result.to_dict()) if args.json else result.summary())
    return 0
