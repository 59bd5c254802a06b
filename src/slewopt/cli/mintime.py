"""``slewopt mintime PROBLEM``: the true minimum-time rest-to-rest slew."""

from __future__ import annotations

import sys

from slewopt.cli import mintime_variants
from slewopt.cli.common import add_problem_argument, dumps, load
from slewopt.model import DEFAULT_ELEMENTS, MODEL_KINDS, modal_model
from slewopt.ocp.solve import TRANSCRIPTIONS, solve_min_time
from slewopt.problem.units import to_display
from slewopt.references.torque_shaped import TorqueShapedProfile


def register(sub) -> None:
    """Add the ``mintime`` subcommand."""
    p = sub.add_parser("mintime", help="minimum-time slew by collocation, exact switch times "
                       "and a Pontryagin certificate")
    add_problem_argument(p)
    p.add_argument("--modes", type=int, default=2, metavar="N",
                   help="flexible modes (default 2)")
    p.add_argument("--elements", type=int, default=DEFAULT_ELEMENTS, metavar="NE")
    p.add_argument("--model", choices=MODEL_KINDS, default="fe",
                   help="modal model: finite elements (fe, default) or the exact "
                   "characteristic-equation modes (exact); lumped problems are exact either way")
    p.add_argument("--method", choices=("auto", "costate", "collocation"), default="auto",
                   help="costate continuation (falling back to collocation: auto, default), "
                   "costate only, or the collocation pipeline")
    p.add_argument("--transcription", choices=sorted(TRANSCRIPTIONS), default="trapezoidal")
    p.add_argument("--mesh", type=int, default=None, metavar="N",
                   help="collocation intervals (default: scaled to the highest mode)")
    p.add_argument("--rate-limit", type=float, default=None, metavar="R",
                   help="torque-rate limit |du/dt| <= R, in the problem's torque unit per s "
                   "(default: the file's maneuver.torque_rate_limit, if any); solved to exact "
                   "switch times and certified")
    mintime_variants.add_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="save a figure (PNG, PDF, SVG)")
    p.add_argument("--save", metavar="STEM", help="write STEM.json (summary) and STEM.npz "
                   "(histories)")
    p.set_defaults(run=run)


def d_model(res) -> str:
    """The model's name as the JSON reports it."""
    return res.summary()["model"]


def run(args) -> int:
    """Solve and print the result (text or JSON)."""
    problem = load(args)
    if args.modes < 0:
        raise ValueError(f"--modes = {args.modes}: must be >= 0")
    m = problem.maneuver
    u = problem.units
    modal = modal_model(problem, args.modes, args.model, args.elements)
    rate = None if args.rate_limit is None else args.rate_limit / to_display(1.0, u.torque)
    if rate is not None and not rate > 0:
        raise ValueError(f"--rate-limit = {args.rate_limit}: must be > 0")

    if mintime_variants.wants_variant(args, problem):
        return mintime_variants.run_variant(args, problem, modal, rate)

    def progress(msg: str) -> None:
        print(f"[mintime] {msg}", file=sys.stderr, flush=True)

    res = solve_min_time(modal, m.start, m.angle, m.torque_limit,
                         transcription=TRANSCRIPTIONS[args.transcription](), mesh=args.mesh,
                         rate_limit=rate, progress=progress,
                         method="collocation" if rate is not None else args.method)
    plant_inertia = problem.structure.total_inertia
    tf_shaped = TorqueShapedProfile(m.angle, m.torque_limit, plant_inertia, m.alpha).tf
    if args.plot:
        res.plot(args.plot)
    if args.save:
        res.save(f"{args.save}.json", f"{args.save}.npz")
    if args.json:
        d = res.summary()
        d.update(problem=problem.name, tf_torque_shaped=tf_shaped, alpha=m.alpha)
        print(dumps(d))
        return 0
    cert = res.certificate
    status = f"certified optimal ({cert.argument})" if res.certified else "NOT certified"
    print(f"{problem.name}: minimum-time slew, rigid + {args.modes} flexible modes "
          f"({d_model(res)} model): {status}")
    print(f"  tf            {res.tf:.12f} s")
    print(f"  rigid tf      {res.tf_rigid:.12f} s  (bang-bang on the plant's rigid inertia, "
          f"+{100 * (res.tf / res.tf_rigid - 1):.4f} %)")
    print(f"  torque-shaped {tf_shaped:.12f} s  (alpha = {m.alpha:g}, plant inertia)")
    if res.switch_times:
        times = ", ".join(f"{s:.9f}" for s in res.switch_times)
        print(f"  switches      {len(res.switch_times)}: {times}")
        print(f"  terminal error {res.terminal_error:.2e} (independent {cert.integrator} "
              f"propagation)")
    for r in res.reasons:
        print(f"  reason: {r}")
    if not res.certified:
        for r in res.tried:
            print(f"  tried: {r}")
    how = ("costate continuation" if res.collocation is None else
           f"collocation {res.collocation.transcription}, {res.collocation.n_intervals} intervals")
    print(f"  solved in {res.solve_seconds:.2f} s ({how}, seed: {res.seed})")
    return 0
