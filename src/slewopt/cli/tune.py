"""``slewopt tune PROBLEM --law I|II``: gains inside the stable region, validated by Monte Carlo."""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np

from slewopt._io import atomic_write
from slewopt.cli.common import add_problem_argument, dumps, load
from slewopt.design.robust import corner_factors, perturbed_problem
from slewopt.design.search import (
    OBJECTIVES,
    Constraints,
    GainBox,
    ShapeFamily,
    TuningCase,
    evaluate_fixed,
    tune_gains,
)
from slewopt.design.validate import validate_design
from slewopt.loop.experiment import loop_config, make_reference, plant_problem
from slewopt.loop.plant import FrictionPlant
from slewopt.model import build_model, truncate
from slewopt.problem.units import to_display


def register(sub) -> None:
    """Add the ``tune`` subcommand."""
    p = sub.add_parser("tune", help="search g1, g2 (g3) inside the Lyapunov-stable region, "
                       "then validate over plant errors")
    add_problem_argument(p)
    p.add_argument("--law", choices=("I", "II"), required=True)
    p.add_argument("--objective", choices=sorted(OBJECTIVES), default=None,
                   help="what to minimize (default: the problem's [tuning] objective, else "
                   "settling_time)")
    p.add_argument("--max-overshoot", type=float, default=None, metavar="DEG",
                   help="overshoot bound in the problem's angle unit, deg for tamu1991 "
                   "(default: the problem's [tuning], else none)")
    p.add_argument("--max-settling", type=float, default=None, metavar="S",
                   help="settling-time bound (default: the problem's [tuning], else none)")
    p.add_argument("--max-saturation", type=float, default=None, metavar="S",
                   help="bound on the time at the torque limit (default: [tuning], else none)")
    p.add_argument("--min-margin", type=float, default=None,
                   help="required 1 - spectral radius of the sampled loop (default: [tuning], "
                   "else 1e-3)")
    p.add_argument("--no-constraints", action="store_true",
                   help="ignore the problem file's [tuning] constraints")
    p.add_argument("--g1-max", type=float, default=None,
                   help="upper bound of g1 in the problem's torque unit per rad "
                   "(default: 10x the torque limit per rad)")
    p.add_argument("--g2-max", type=float, default=None,
                   help="upper bound of g2, torque unit per rad/s (default: 5x the torque limit)")
    p.add_argument("--tune-g3", action="store_true", help="also search g3 in [-3.5, 4]")
    p.add_argument("--alpha", type=float, default=None,
                   help="law II: the reference's alpha (default: the problem's)")
    p.add_argument("--umax", type=float, default=None, metavar="U",
                   help="law II: the reference's u_max in the problem's torque unit (default: "
                   "the torque limit); the actuator keeps the problem's torque limit")
    p.add_argument("--tune-alpha", action="store_true",
                   help="law II: also search alpha in [0, 0.24]")
    p.add_argument("--tune-umax", action="store_true",
                   help="law II: also search the reference's u_max in --umax-range")
    p.add_argument("--umax-range", default=None, metavar="LO,HI",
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
    p.add_argument("--draws", type=int, default=100, metavar="N")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="length of every run [s] (default: experiment.duration); the "
                   "residual vibration energy is measured at its end")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--modes", type=int, default=6, metavar="N")
    p.add_argument("--elements", type=int, default=12, metavar="NE")
    p.add_argument("--damping", type=float, default=None, metavar="ZETA",
                   help="modal damping of the flexible modes (default: "
                   "experiment.damping_ratio, or the structure's with --ideal)")
    p.add_argument("--popsize", type=int, default=16,
                   help="population per free gain (default 16)")
    p.add_argument("--generations", type=int, default=15)
    p.add_argument("--ideal", action="store_true", help="search in the ideal setting (undamped "
                   "model, exact sensors, no friction or noise; flown as a 2 kHz sampled "
                   "stand-in of the continuous law, batched); the validation is always realistic")
    p.add_argument("--gains", metavar="G1,G2,G3", default=None,
                   help="skip the search: evaluate and validate these gains (problem units), "
                   "e.g. the paper's hand-tuned ones")
    p.add_argument("--save", metavar="STEM", help="write STEM.npz (every evaluated point, its "
                   "objective, constraint violation and metrics, the winner, the validation "
                   "metrics) and STEM.csv (every evaluated point, SI units)")
    p.add_argument("--plot", metavar="FILE", help="save the search and validation figure")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)


def _pair(text: str, name: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{name} = {text!r}: must be two numbers LO,HI") from None
    return lo, hi


def _with_damping(problem, damping):
    if damping is None:
        return problem
    if not 0 <= damping < 1:
        raise ValueError(f"--damping = {damping}: must be in [0, 1)")
    return dataclasses.replace(problem, structure=dataclasses.replace(
        problem.structure, damping_ratio=damping))


def _shape_options(args, problem, k: float):
    """Law II's nominal (alpha, u_ref) and the search box of the shape."""
    m = problem.maneuver
    limit = m.torque_limit
    shape_flags = {"--alpha": args.alpha is not None, "--umax": args.umax is not None,
                   "--tune-alpha": args.tune_alpha, "--tune-umax": args.tune_umax,
                   "--umax-range": args.umax_range is not None, "--max-mu": args.max_mu is not None}
    if args.law != "II":
        used = [f for f, on in shape_flags.items() if on]
        if used:
            raise ValueError(f"{', '.join(used)}: only for --law II (law I has no reference "
                             "torque shape)")
        return None, None, None
    alpha = m.alpha if args.alpha is None else args.alpha
    if not 0 <= alpha < 0.25:
        raise ValueError(f"--alpha = {alpha!r}: must be in [0, 0.25)")
    u_ref = limit if args.umax is None else args.umax * k
    if not 0 < u_ref <= limit * (1 + 1e-12):
        raise ValueError(f"--umax = {args.umax!r}: must be in (0, torque_limit = "
                         f"{limit / k:g}] (the reference never asks more than the actuator)")
    rng = None
    if args.tune_umax:
        lo, hi = (0.5 * limit, limit) if args.umax_range is None else (
            v * k for v in _pair(args.umax_range, "--umax-range"))
        if not 0 < lo < hi <= limit * (1 + 1e-12):
            raise ValueError(f"--umax-range = {args.umax_range!r}: need 0 < LO < HI <= "
                             f"torque_limit = {limit / k:g}")
        rng = (lo, hi)
    elif args.umax_range is not None:
        raise ValueError("--umax-range: only with --tune-umax")
    return alpha, u_ref, rng


def _constraints(args, problem) -> Constraints:
    """Command-line bounds, else the problem file's ``[tuning]`` ones (unless
    ``--no-constraints``). Command-line angles are in the problem's angle unit (deg for
    tamu1991; the displacement unit for translation problems), per second for ``--max-mu``."""
    t = problem.tuning
    k_ang = 1.0 / to_display(1.0, problem.units.angle)

    def pick(flag, from_file, scale=1.0):
        if flag is not None:
            return float(flag) * scale
        return None if args.no_constraints else from_file

    if args.law != "II" and args.max_mu is None:
        max_mu = None  # a file bound on mu means nothing for law I
    else:
        max_mu = pick(args.max_mu, t.max_mu, k_ang)
    if args.min_margin is not None:
        if not 0 <= args.min_margin < 1:
            raise ValueError(f"--min-margin = {args.min_margin!r}: must be in [0, 1) (1 - the "
                             "sampled loop's spectral radius)")
        margin = args.min_margin
    else:
        margin = 1e-3 if args.no_constraints else t.min_stability_margin
    return Constraints(
        max_overshoot=pick(args.max_overshoot, t.max_overshoot, k_ang),
        max_settling=pick(args.max_settling, t.max_settling),
        max_saturation=pick(args.max_saturation, t.max_saturation),
        min_stability_margin=margin, max_mu=max_mu, worst_case=args.worst_case)


def _case(problem, args, alpha, u_ref, *, ideal: bool, robust: bool,
          model_problem=None) -> TuningCase:
    """The nominal plant, loop and reference a candidate is flown on (and the corners).

    ``model_problem``: the problem whose structure is the paper's model (Eqs 5), on which mu
    of Eq 22 is computed, as for Fig 7 (default: the plant)."""
    modal = truncate(build_model(problem, args.elements), args.modes)
    config = loop_config(problem, ideal=ideal, seed=args.seed, duration=args.duration)
    e = problem.experiment
    plant = FrictionPlant(modal, 0.0 if ideal else e.friction_coulomb,
                          0.0 if ideal else e.friction_viscous)
    m = problem.maneuver
    ref = make_reference(problem, modal, args.law, config, alpha=alpha, u_max=u_ref)
    shape = None
    if args.law == "II":
        jb = problem.beam_inertia
        paper = None if model_problem is None else truncate(
            build_model(model_problem, args.elements), args.modes)
        shape = ShapeFamily(m.angle, problem.design_inertia, m.start, jb, alpha, u_ref,
                            model=paper)
    corners: tuple[FrictionPlant, ...] = ()
    if robust:
        plants = []
        for f in corner_factors(problem):
            p = perturbed_problem(problem, f)
            cm = truncate(build_model(p, args.elements), args.modes)
            pe = p.experiment
            plants.append(FrictionPlant(cm, 0.0 if ideal else pe.friction_coulomb,
                                        0.0 if ideal else pe.friction_viscous))
        corners = tuple(plants)
    return TuningCase(plant, config, ref, modal.rest_state(m.start), m.start, m.final,
                      shape=shape, robust_plants=corners)


def _save(stem: str, res, val) -> None:
    names, table = res.table()
    arrays = {"evaluated_gains": res.evaluated, "evaluated_objective": res.evaluated_objective,
              "evaluated_violation": res.evaluated_violation, "winner": res.gains,
              "draw_factors": val.factors,
              **{f"evaluated_{k}": v for k, v in res.evaluated_metrics.items()},
              **{f"validation_{k}": v for k, v in val.metrics.items()}}
    if res.shape is not None:
        arrays["winner_shape"] = res.shape

    def write_npz(tmp) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    def write_csv(tmp) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write("# every evaluated point of slewopt tune, SI units (gains N m/rad, "
                     "N m s/rad, -; angles rad; times s; energies J; torques N m)\n")
            np.savetxt(fh, table, delimiter=",", header=",".join(names), comments="",
                       fmt="%.10g")

    atomic_write(f"{stem}.npz", write_npz)
    atomic_write(f"{stem}.csv", write_csv)


def run(args) -> int:
    """Tune, validate and report."""
    base = load(args)
    problem = _with_damping(plant_problem(base, ideal=args.ideal), args.damping)
    realistic = _with_damping(plant_problem(base), args.damping)
    u = problem.units
    k = 1.0 / to_display(1.0, u.torque)
    umax = problem.maneuver.torque_limit
    alpha, u_ref, u_rng = _shape_options(args, problem, k)
    if args.worst_case and not args.robust:
        raise ValueError("--worst-case: only with --robust")
    if args.gains is not None:
        search_only = [f for f, on in (("--tune-alpha", args.tune_alpha),
                                       ("--tune-umax", args.tune_umax),
                                       ("--tune-g3", args.tune_g3),
                                       ("--g1-max", args.g1_max is not None),
                                       ("--g2-max", args.g2_max is not None)) if on]
        if search_only:
            raise ValueError(f"{', '.join(search_only)}: search options, not for --gains "
                             "(which evaluates and validates the given design)")
    for flag, value in (("--g1-max", args.g1_max), ("--g2-max", args.g2_max),
                        ("--duration", args.duration)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ValueError(f"{flag} = {value!r}: must be a finite number > 0")
    g1_max = args.g1_max * k if args.g1_max is not None else 10 * umax
    g2_max = args.g2_max * k if args.g2_max is not None else 5 * umax
    box = GainBox(g1=(0.0, g1_max), g2=(0.0, g2_max), g3=(-3.5, 4.0) if args.tune_g3 else None,
                  alpha=(0.0, 0.24) if args.tune_alpha else None, u_ref=u_rng)
    cons = _constraints(args, problem)
    args.objective = args.objective or problem.tuning.objective
    case = _case(problem, args, alpha, u_ref, ideal=args.ideal, robust=args.robust,
                 model_problem=base)

    def progress(msg: str) -> None:
        print(f"[tune] {msg}", file=sys.stderr, flush=True)

    if args.gains is not None:
        from slewopt.cli.simulate import parse_gains
        from slewopt.loop.laws import Gains

        given = Gains(*parse_gains(args.gains, args.law, u.torque))
        res = evaluate_fixed(case, given.as_array(), args.objective, cons)
    else:
        res = tune_gains(case, box, objective=args.objective, constraints=cons,
                         seed=args.seed, popsize=args.popsize, maxiter=args.generations,
                         progress=progress)
    progress(f"validating over {args.draws} plant draws")
    a_win, u_win = (None, None) if res.shape is None else (float(res.shape[0]),
                                                           float(res.shape[1]))
    val = validate_design(realistic, args.law, res.gains, draws=args.draws, seed=args.seed,
                          n_flexible=args.modes, n_elements=args.elements,
                          constraints=dataclasses.replace(cons, min_stability_margin=None,
                                                          max_mu=None, worst_case=False),
                          alpha=a_win, u_ref=u_win, duration=args.duration)
    d = _report(problem, args, res, val, u, 1 + len(case.robust_plants),
                realistic.structure.damping_ratio)
    if args.save:
        _save(args.save, res, val)
    if args.plot:
        from slewopt.design.plots import plot_search

        plot_search(res, val, args.plot, gain_scale=to_display(1.0, u.torque),
                    gain_unit=u.torque)
    if args.json:
        print(dumps(d))
        return 0
    _print(problem, args, res, val, d, u)
    return 0


def _report(problem, args, res, val, u, n_plants: int = 1,
            val_damping: float | None = None) -> dict:
    gs = to_display(1.0, u.torque)

    def ang(v: float) -> float:  # deg for rotation problems (the key names say so)
        return to_display(v, u.angle)

    def gains_of(g) -> list[float]:
        return [float(g[0]) * gs, float(g[1]) * gs, float(g[2])]

    summary = val.summary()
    settle = summary["settling_time"]["p95"]
    em = res.evaluated_metrics
    metrics = {"overshoot_deg": ang(res.metrics["overshoot"]),
               "settling_time_s": res.metrics["settling_time"],
               "stability_margin": res.metrics["stability_margin"],
               "residual_energy": to_display(res.metrics["residual_energy"], u.torque)}
    for key in ("maneuver_time", "robust_settling_time"):
        if key in res.metrics:
            metrics[f"{key}_s"] = res.metrics[key]
    if "mu_max" in res.metrics:
        metrics["mu_max_deg_s"] = ang(res.metrics["mu_max"])
    if "robust_overshoot" in res.metrics:
        metrics["robust_overshoot_deg"] = ang(res.metrics["robust_overshoot"])

    def front(first: str, second: str, scale: float, name: str) -> list[dict]:
        return [{"gains": gains_of(res.evaluated[i]),
                 **({"alpha": float(em["alpha"][i]), "u_max": float(em["u_ref"][i]) * gs}
                    if "alpha" in em else {}),
                 f"{first}_s": float(em[first][i]), name: float(em[second][i]) * scale}
                for i in res.pareto(first, second)]

    d = {
        "problem": problem.name, "law": args.law, "gains": gains_of(res.gains),
        "alpha": None if res.shape is None else float(res.shape[0]),
        "u_max": None if res.shape is None else float(res.shape[1]) * gs,
        "objective": {"name": args.objective, "value": res.value},
        "constraints_met": res.constraints_met, "binding": list(res.binding),
        "metrics": metrics,
        "validation": {
            "draws": val.draws,
            "p95_overshoot_deg": ang(summary["overshoot"]["p95"]),
            "p95_settling_time_s": None if not np.isfinite(settle) else settle,
            "median_residual_angle_deg": ang(summary["residual_angle"]["median"]),
            "p95_residual_energy": to_display(summary["residual_energy"]["p95"], u.torque),
            "fraction_meeting": val.fraction_meeting, "verdict": val.verdict},
        "evaluations": res.evaluations, "simulations": res.evaluations * n_plants,
        "seconds": res.seconds,
        "plant_damping_ratio": problem.structure.damping_ratio,
        "validation_damping_ratio": val_damping,
        "pareto": front("settling_time", "residual_energy", gs, "residual_energy"),
    }
    if "robust_settling_time" in em:
        d["pareto_robust"] = front("settling_time", "robust_settling_time", 1.0,
                                   "robust_settling_time_s")
    return d


def _print(problem, args, res, val, d, u) -> None:
    what = "given gains" if args.gains else f"tuned for {args.objective}"
    sims = (f"{res.evaluations} simulations" if d["simulations"] == res.evaluations else
            f"{res.evaluations} candidates on {d['simulations'] // res.evaluations} plants, "
            f"{d['simulations']} simulations")
    print(f"{problem.name}: law {args.law} {what} ({sims}, {res.seconds:.1f} s)")
    g = d["gains"]
    print(f"  gains          {g[0]:.1f}, {g[1]:.1f}, {g[2]:.2f} "
          f"({u.torque}/rad, {u.torque}*s/rad, -)")
    mt = d["metrics"]
    if d["alpha"] is not None:
        print(f"  reference      alpha {d['alpha']:.4f}, u_max {d['u_max']:.1f} {u.torque}, "
              f"t_f {mt['maneuver_time_s']:.3f} s, max mu {mt['mu_max_deg_s']:.3f} deg/s")
    print(f"  nominal        overshoot {mt['overshoot_deg']:.2f} deg, settling "
          f"{mt['settling_time_s']:.2f} s, sampled-loop margin {mt['stability_margin']:.4f}")
    dur = args.duration if args.duration is not None else problem.experiment.duration
    print(f"  vibration      residual energy at {dur:g} s {mt['residual_energy']:.3e} {u.torque}"
          f", p95 over the draws {d['validation']['p95_residual_energy']:.3e}")
    if "robust_settling_time_s" in mt:
        print(f"  worst corner   overshoot {mt['robust_overshoot_deg']:.2f} deg, settling "
              f"{mt['robust_settling_time_s']:.2f} s (of {1 + len(corner_factors(problem))} "
              "plants)")
    status = "met" if res.constraints_met else "NOT met: " + ", ".join(res.binding)
    print(f"  constraints    {status}")
    v = d["validation"]
    p95s = "inf" if v["p95_settling_time_s"] is None else f"{v['p95_settling_time_s']:.2f}"
    print(f"  validation     {val.draws} draws: p95 overshoot {v['p95_overshoot_deg']:.2f} deg, "
          f"p95 settling {p95s} s; {val.verdict}")
