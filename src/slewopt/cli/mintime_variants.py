"""The rate-limited and robust variants of ``slewopt mintime`` (exact switch times, certified)."""

from __future__ import annotations

import math
import sys

from slewopt.cli.common import dumps
from slewopt.ocp.ratelimit import solve_rate_limited
from slewopt.ocp.robust import solve_robust
from slewopt.problem.units import to_display


def add_arguments(p) -> None:
    """``--robust`` and ``--robust-models`` on ``mintime``."""
    p.add_argument("--robust", action="store_true",
                   help="robust minimum time: the terminal state and its derivative with respect "
                   "to every modeled frequency both zero")
    p.add_argument("--robust-models", default=None, metavar="F1,F2,...|uncertainty",
                   help="also bring to rest the plants whose flexible frequencies are the "
                   "nominal ones times each factor (a stiffness off by the factor squared); "
                   "'uncertainty' takes the stiffness corners of the problem's [uncertainty] "
                   "(factors sqrt(1 -+ stiffness)); mass and inertia corners change the rigid "
                   "mode, which no single torque brings to rest on every plant")


def wants_variant(args, problem) -> bool:
    """Whether the run needs the rate-limited or the robust solver."""
    return (args.rate_limit is not None or problem.maneuver.torque_rate_limit is not None
            or args.robust or args.robust_models is not None)


def _factors(spec: str | None, problem) -> tuple[float, ...]:
    if spec is None:
        return ()
    if spec.strip() == "uncertainty":
        s = problem.uncertainty.stiffness
        if not s > 0:
            raise ValueError("--robust-models uncertainty: the problem's [uncertainty] "
                             "stiffness is 0 (give factors, e.g. --robust-models 0.95,1.05)")
        return (math.sqrt(1 - s), math.sqrt(1 + s))
    try:
        out = tuple(float(x) for x in spec.split(",") if x.strip())
    except ValueError:
        raise ValueError(f"--robust-models = {spec!r}: expected comma-separated frequency "
                         "factors (e.g. 0.95,1.05) or 'uncertainty'") from None
    if not out:
        raise ValueError(f"--robust-models = {spec!r}: give at least one factor")
    return out


def run_variant(args, problem, modal, rate: float | None) -> int:
    """Solve and print the rate-limited or the robust problem."""
    m = problem.maneuver
    unit = problem.units.torque
    per = to_display(1.0, unit)
    robust = args.robust or args.robust_models is not None
    if rate is None and not robust:
        rate = m.torque_rate_limit
    if robust and rate is not None:
        src = "--rate-limit" if args.rate_limit is not None else "maneuver.torque_rate_limit"
        raise ValueError(f"--robust/--robust-models with {src}: the robust rate-limited problem "
                         "is not supported; drop one of them")
    for flag in ("plot", "save"):
        if getattr(args, flag):
            raise ValueError(f"--{flag}: not available for the rate-limited or robust mintime "
                             "(use --json; `slewopt frontier --plot` draws the rate-limited "
                             "frontier)")
    kind = "lumped" if type(problem.structure).__name__ == "LumpedStructure" else "fe"

    def progress(msg: str) -> None:
        print(f"[mintime] {msg}", file=sys.stderr, flush=True)

    if rate is not None:
        res = solve_rate_limited(modal, m.start, m.angle, m.torque_limit, rate,
                                 progress=progress)
        if args.json:
            d = res.summary()
            d.update(problem=problem.name, model=kind, rate_limit_display=res.rate * per,
                     rate_unit=f"{unit}/s")
            print(dumps(d))
            return 0
        status = f"certified optimal ({res.method})" if res.certified else "NOT certified"
        print(f"{problem.name}: minimum-time slew, rigid + {args.modes} flexible modes, "
              f"|du/dt| <= {res.rate * per:.6g} {unit}/s: {status}")
        print(f"  tf            {res.tf:.12f} s")
        print(f"  rigid tf      {res.tf_rigid:.12f} s  (the rigid body's rate-limited time, "
              f"closed form; +{100 * (res.tf / res.tf_rigid - 1):.4f} %)")
        print(f"  lower bound   {res.lower_bound:.12f} s  (proven; relative gap "
              f"{res.relative_gap:.1e})")
        print(f"  arcs          {len(res.arcs)} ({res.n_holds} on |u| = u_max), "
              f"{len(res.switch_times)} switches: "
              + ", ".join(f"{s:.9f}" for s in res.switch_times))
        print(f"  max |u|       {to_display(res.max_torque, unit):.6g} {unit}")
        print(f"  terminal error {res.terminal_error:.2e} (independent DOP853 re-simulation)")
        for r in res.reasons:
            print(f"  reason: {r}")
        print(f"  solved in {res.solve_seconds:.2f} s")
        return 0
    factors = _factors(args.robust_models, problem)
    res = solve_robust(modal, m.start, m.angle, m.torque_limit, derivative=args.robust,
                       factors=factors, alpha=m.alpha, progress=progress)
    if args.json:
        d = res.summary()
        d.update(problem=problem.name, model=kind, alpha=m.alpha)
        print(dumps(d))
        return 0
    what = []
    if args.robust:
        what.append("zero frequency derivative")
    if factors:
        what.append("plants x " + ", ".join(f"{f:.6g}" for f in factors))
    status = "certified optimal (Pontryagin)" if res.certified else "NOT certified"
    print(f"{problem.name}: robust minimum-time slew ({'; '.join(what)}), rigid + {args.modes} "
          f"flexible modes: {status}")

    def band(b) -> str:
        return "none" if math.isnan(b[0]) else f"{b[0]:.4f}-{b[1]:.4f}"

    print(f"  tf            {res.tf:.12f} s  (+{100 * (res.tf / res.tf_rigid - 1):.3f} % on the "
          f"rigid bang-bang {res.tf_rigid:.6f} s)")
    print(f"  switches      {len(res.switch_times)}: "
          + ", ".join(f"{s:.9f}" for s in res.switch_times))
    print(f"  terminal error {res.terminal_error:.2e} (independent DOP853 re-simulation)")
    print(f"  band          {band(res.band)}  robust, tf {res.tf:.6f} s")
    print(f"                {band(res.band_nominal)}  minimum time (not robust), tf "
          f"{res.tf_nominal:.6f} s" + ("" if res.nominal_certified else " (NOT certified)"))
    print(f"                {band(res.band_shaped)}  torque-shaped, alpha = {m.alpha:g}, tf "
          f"{res.tf_shaped:.6f} s")
    print(f"  band: frequency factors around 1 where the residual energy on the rigid + "
          f"{args.modes}-mode model stays below {res.level:.3g} J (1e-3 of the rigid "
          f"bang-bang's), as `compare` reports")
    for r in res.reasons:
        print(f"  reason: {r}")
    print(f"  solved in {res.solve_seconds:.2f} s")
    return 0
