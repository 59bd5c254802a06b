"""``slewopt frontier PROBLEM``: minimum time against the torque-rate limit, beside shaping."""

from __future__ import annotations

import sys

from slewopt.cli.common import add_problem_argument, dumps, load, table
from slewopt.jobs.checks import fit_modes
from slewopt.jobs.timescales import time_scales
from slewopt.model import DEFAULT_ELEMENTS, build_model, truncate
from slewopt.ocp.frontier import plot_frontier, shaped_family, solve_frontier
from slewopt.problem.units import to_display

DEFAULT_ALPHAS = (0.24, 0.2, 0.15, 0.1, 0.05, 0.02)


def register(sub) -> None:
    """Add the ``frontier`` subcommand."""
    p = sub.add_parser("frontier", help="certified minimum time against the torque-rate limit, "
                       "with the torque-shaped and versine families on the same axes")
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
    args.modes = fit_modes(problem, args.modes, 2, args.elements)
    m = problem.maneuver
    unit = problem.units.torque
    per = to_display(1.0, unit)  # SI torque -> problem unit
    rates = None
    if args.rates is not None:
        try:
            given = [float(x) for x in args.rates.split(",") if x.strip()]
        except ValueError:
            raise ValueError(f"--rates = {args.rates!r}: expected comma-separated numbers "
                             f"[{unit}/s]") from None
        bad = [x for x in given if not x > 0 or x == float("inf")]
        if not given or bad:
            raise ValueError(f"--rates = {args.rates!r}: every rate must be a finite number > 0 "
                             f"[{unit}/s]")
        rates = [x / per for x in given]
    modal = truncate(build_model(problem, args.elements), args.modes)
    trouble = time_scales(modal, m.angle, m.torque_limit).problem()
    if trouble:
        raise ValueError(trouble)
    inertia = 1.0 / float(modal.Phi[:, 0] @ modal.model.slewed) ** 2
    if rates is None:
        fam = shaped_family(m.angle, m.torque_limit, inertia, DEFAULT_ALPHAS)
        rates = [p.max_rate for p in fam if p.name == "torque-shaped"]

    def progress(msg: str) -> None:
        print(f"[frontier] {msg}", file=sys.stderr, flush=True)

    done = [0]

    def on_point(res) -> None:
        done[0] += 1
        progress(f"rate {done[0]}/{len(rates)}: {res.rate * per:.6g} {unit}/s -> tf = "
                 f"{res.tf:.9f} s ({'certified' if res.certified else 'NOT certified'})")

    fr = solve_frontier(modal, m.start, m.angle, m.torque_limit, rates, on_point=on_point,
                        alphas=sorted(DEFAULT_ALPHAS))
    if args.plot:
        plot_frontier(fr, args.plot, rate_unit=f"{unit}/s", rate_scale=per,
                      title=f"{problem.name}: minimum time against torque rate, rigid + "
                      f"{args.modes} modes (labels: alpha)")
    if args.json:
        print(dumps({
            "problem": problem.name, "n_flexible": args.modes, "model": _model_name(problem),
            "rate_unit": f"{unit}/s", "tf_bang_bang": fr.tf_bang_bang,
            "points": [{"rate": p.rate * per, "tf": p.tf, "certified": p.certified,
                        "method": p.method, "tf_rigid": p.tf_rigid, "n_holds": p.n_holds,
                        "n_switches": len(p.switch_times), "relative_gap": p.relative_gap,
                        "terminal_error": p.terminal_error, "solve_seconds": p.solve_seconds,
                        "reasons": list(p.reasons)} for p in fr.points],
            "profiles": [{"name": p.name, "alpha": p.alpha, "tf": p.tf,
                          "max_rate": p.max_rate * per} for p in fr.profiles],
        }))
        return 0
    print(f"{problem.name}: minimum time against the torque-rate limit, rigid + {args.modes} "
          f"flexible modes (|u| <= {to_display(m.torque_limit, unit):g} {unit}, u = 0 at both "
          f"ends)")
    rows = [[f"{p.rate * per:.6g}", f"{p.tf:.9f}", f"{p.tf_rigid:.9f}",
             f"{100 * (p.tf / fr.tf_bang_bang - 1):.2f}", str(p.n_holds),
             str(len(p.switch_times)), p.method if p.certified else "NOT certified",
             f"{p.relative_gap:.1e}"] for p in fr.points]
    print(table([f"rate [{unit}/s]", "tf [s]", "rigid [s]", "+t %", "holds", "switches",
                 "certified by", "gap"], rows))
    print(f"+t: against the rigid bang-bang time {fr.tf_bang_bang:.6f} s; rigid: the rigid "
          f"body's rate-limited time (closed form, a lower bound); gap: (tf - proven lower "
          f"bound) / tf")
    by_rate = {round(p.rate, 9): p for p in fr.points}
    rows = []
    for s in fr.profiles:
        f = by_rate.get(round(s.max_rate, 9))
        rows.append([s.name, f"{s.alpha:g}", f"{s.tf:.6f}", f"{s.max_rate * per:.6g}",
                     f"{f.tf:.6f}" if f else "", f"{100 * (s.tf / f.tf - 1):.1f}" if f else ""])
    print(table(["profile", "alpha", "tf [s]", f"max rate [{unit}/s]", "frontier tf [s]",
                 "shaping costs %"], rows))
    for p in fr.points:
        for r in p.reasons:
            print(f"  rate {p.rate * per:.6g}: {r}")
    return 0


def _model_name(problem) -> str:
    return "lumped" if getattr(problem.structure, "kind", "") == "lumped" or \
        type(problem.structure).__name__ == "LumpedStructure" else "fe"
