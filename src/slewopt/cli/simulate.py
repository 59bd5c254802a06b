"""``slewopt simulate PROBLEM --law I|II|exact``: fly the slew in closed loop."""

from __future__ import annotations

import dataclasses

import numpy as np

from slewopt.cli.common import add_problem_argument, dumps, load, table
from slewopt.design.sampled import critical_damping, sampled_loop_stability
from slewopt.loop.continuous import closed_loop_matrix
from slewopt.loop.experiment import LAWS, plant_problem, run_problem
from slewopt.loop.laws import Gains
from slewopt.model import DEFAULT_ELEMENTS, build_model, truncate
from slewopt.problem.units import to_display

PAPER_GAINS = {"I": (600.0, 800.0, 0.0), "II": (3000.0, 800.0, 0.0), "exact": (3000.0, 800.0, 0.0)}


def register(sub) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser("simulate", help="closed-loop slew with law I, II or Eq 20")
    add_problem_argument(p)
    p.add_argument("--law", choices=LAWS, required=True)
    p.add_argument("--gains", metavar="G1,G2,G3", default=None,
                   help="gains in the problem's torque unit per rad, per rad/s, and "
                   "dimensionless (default: the paper's, 600,800,0 for law I and 3000,800,0 "
                   "for II, in the problem's torque unit)")
    p.add_argument("--alpha", type=float, default=None, help="torque-shaping parameter")
    p.add_argument("--umax", type=float, default=None,
                   help="torque limit in the problem's torque unit (default: the problem's)")
    p.add_argument("--ideal", action="store_true",
                   help="the exact continuous law on the undamped model: no sampling, sensors, "
                   "friction, noise or disturbance (torque saturation stays)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--modes", type=int, default=10, metavar="N")
    p.add_argument("--elements", type=int, default=DEFAULT_ELEMENTS, metavar="NE")
    p.add_argument("--duration", type=float, default=None, help="seconds (default: problem's)")
    p.add_argument("--band", type=float, default=0.02, help="settling band, fraction of slew")
    p.add_argument("--damping", type=float, default=None, metavar="ZETA",
                   help="modal damping of the flexible modes (default: "
                   "experiment.damping_ratio, or the structure's with --ideal)")
    p.add_argument("--plant", choices=("linear", "nonlinear"), default="linear",
                   help="nonlinear: the large-slew model with its higher-order (centrifugal, "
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
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="save the histories (PNG, PDF, SVG)")
    p.set_defaults(run=run)


def parse_gains(text: str | None, law: str, torque_unit: str) -> tuple[float, float, float]:
    """Gains in display units -> SI."""
    if text is None:
        vals = PAPER_GAINS[law]
    else:
        try:
            vals = tuple(float(v) for v in text.split(","))
        except ValueError:
            raise ValueError(f"--gains = {text!r}: must be three numbers G1,G2,G3") from None
        if len(vals) != 3:
            raise ValueError(f"--gains = {text!r}: must be three numbers G1,G2,G3")
    k = 1.0 / to_display(1.0, torque_unit)
    return vals[0] * k, vals[1] * k, vals[2]


def parse_impulses(texts: list[str], torque_unit: str) -> list[tuple[float, float]]:
    """``--impulse T,J`` values (s, torque unit * s) -> SI pairs."""
    out = []
    for text in texts:
        try:
            t, j = (float(v) for v in text.split(","))
        except ValueError:
            raise ValueError(f"--impulse = {text!r}: must be two numbers T,J") from None
        out.append((t, j / to_display(1.0, torque_unit)))
    return out


def run(args) -> int:
    """Simulate and print the metrics (text or JSON)."""
    problem = plant_problem(load(args), ideal=args.ideal)
    if args.damping is not None:
        if not 0 <= args.damping < 1:
            raise ValueError(f"--damping = {args.damping}: must be in [0, 1)")
        problem = dataclasses.replace(problem, structure=dataclasses.replace(
            problem.structure, damping_ratio=args.damping))
    u = problem.units
    g = (0.0, 0.0, 0.0) if args.open_loop else parse_gains(args.gains, args.law, u.torque)
    gains = Gains(*g, allow_unstable=args.allow_unstable)
    u_max = None if args.umax is None else args.umax / to_display(1.0, u.torque)
    extra = {"impulses": parse_impulses(args.impulse, u.torque), "friction": not args.no_friction,
             "open_loop": args.open_loop}
    if args.plant == "nonlinear" and (args.impulse or args.no_friction or args.open_loop):
        raise ValueError("--open-loop, --no-friction and --impulse: with --plant linear only")
    if args.plant == "nonlinear":
        from slewopt.loop.nonlinear import run_problem_nonlinear

        result = run_problem_nonlinear(problem, args.law, gains, n_elements=args.elements,
                                       n_flexible=args.modes, hot=True, ideal=args.ideal,
                                       alpha=args.alpha, u_max=u_max, seed=args.seed,
                                       duration=args.duration, band_fraction=args.band)
        modal = result.modal
    else:
        modal = truncate(build_model(problem, args.elements), args.modes)
        result = run_problem(problem, modal, args.law, gains, ideal=args.ideal,
                             alpha=args.alpha, u_max=u_max, seed=args.seed,
                             duration=args.duration, band_fraction=args.band, **extra)
    met = result.metrics.member(0)
    cfg = result.config
    continuous = args.ideal and args.plant == "linear"  # the nonlinear ideal run is sampled
    if args.open_loop:
        loop = {"open_loop": True}
    elif continuous:
        poles = np.linalg.eigvals(closed_loop_matrix(modal, gains))
        flex = poles[np.abs(poles) > 1e-9]  # without g1 the rigid angle is a free integrator
        loop = {"continuous": True, "max_real_part": float(np.max(flex.real)) if flex.size
                else 0.0, "stable": bool(flex.size == 0 or np.max(flex.real) < 0)}
    else:
        stab = sampled_loop_stability(modal, gains.as_array(), cfg.sample_rate,
                                      cfg.sensors.rate)
        needed = None if stab.stable else critical_damping(modal, gains.as_array(),
                                                           cfg.sample_rate, cfg.sensors.rate)
        loop = {"sample_rate_hz": cfg.sample_rate, "spectral_radius": stab.spectral_radius,
                "worst_frequency_hz": stab.worst_frequency_hz, "stable": stab.stable,
                "damping_needed": needed}
    deg = np.degrees
    d = {
        "problem": problem.name, "law": args.law, "ideal": args.ideal, "seed": args.seed,
        "plant": args.plant,
        "gains": [to_display(g[0], u.torque), to_display(g[1], u.torque), g[2]],
        "n_flexible": modal.n_modes - 1,
        "overshoot_deg": deg(met["overshoot"]),
        "settling_time_s": None if not np.isfinite(met["settling_time"]) else met[
            "settling_time"],
        "residual_angle_deg": deg(met["residual_angle"]),
        "peak_torque": to_display(met["peak_torque"], u.torque),
        "saturation_time_s": met["saturation_time"],
        "residual_energy": to_display(met["residual_energy"], u.torque),
        "peak_root_moment": to_display(met["peak_root_moment"], u.torque)
        if np.isfinite(met["peak_root_moment"]) else None,
        "peak_tip_deflection": to_display(met["peak_tip_deflection"], u.length)
        if np.isfinite(met["peak_tip_deflection"]) else None,
        ("saturation_switches" if continuous else "bearing_events"): result.history.events,
        ("open_loop" if args.open_loop else "continuous_loop" if continuous
         else "sampled_loop"): loop,
        "units": {"peak_torque": u.torque, "residual_energy": u.torque,
                  "peak_root_moment": u.torque, "peak_tip_deflection": u.length},
    }
    if args.plot:
        result.plot(args.plot, units=u)
    if args.json:
        print(dumps(d))
        return 0
    setting = ("ideal (2 kHz sampled stand-in, no friction or noise)" if args.plant == "nonlinear"
               else "ideal (exact continuous loop, no friction or noise)") if args.ideal else (
        f"realistic ({cfg.sample_rate:g} Hz loop, encoder, rate filter, gauges, "
        f"{'no friction' if args.no_friction else 'friction'}, disturbances"
        f"{f' + {len(args.impulse)} impulses' if args.impulse else ''}, seed {args.seed})")
    print(f"{problem.name}: law {args.law}, gains {d['gains'][0]:g}, {d['gains'][1]:g}, "
          f"{d['gains'][2]:g}; {setting}; {args.plant} plant, rigid + {modal.n_modes - 1} "
          f"modes, damping "
          f"{problem.structure.damping_ratio:g}")
    st = "never within the run" if d["settling_time_s"] is None else f"{d['settling_time_s']:.2f}"
    rows = [["overshoot [deg]", f"{d['overshoot_deg']:.3f}"],
            [f"settling time ({100 * args.band:g} %) [s]", st],
            ["residual angle [deg]", f"{d['residual_angle_deg']:+.4f}"],
            [f"peak torque [{u.torque}]", f"{d['peak_torque']:.1f}"],
            ["time in saturation [s]", f"{d['saturation_time_s']:.3f}"],
            [f"residual vibration energy [{u.torque}]", f"{d['residual_energy']:.3e}"]]
    if d["peak_root_moment"] is not None:
        rows.append([f"peak root moment [{u.torque}]", f"{d['peak_root_moment']:.1f}"])
        rows.append([f"peak tip deflection [{u.length}]", f"{d['peak_tip_deflection']:.3f}"])
    if args.open_loop:
        rows.append(["loop", "open (no feedback)"])
    elif continuous:
        rows.append(["continuous loop: largest pole real part [1/s]",
                     f"{loop['max_real_part']:.4g}" + ("" if loop["stable"] else " UNSTABLE")])
    else:
        rows.append(["sampled-loop spectral radius", f"{stab.spectral_radius:.5f}" + (
            "" if stab.stable else f" UNSTABLE near {stab.worst_frequency_hz:.1f} Hz")])
        if not stab.stable:
            rows.append(["modal damping the loop needs",
                         "none suffices (<= 0.5)" if needed is None else f">= {needed:.4f}"])
    print(table(["metric", "value"], rows))
    return 0
