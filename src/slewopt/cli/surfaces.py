"""``slewopt surfaces PROBLEM``: the paper's Figs 5, 6 (and 7, with ``--mu-gains``) over
(alpha, u_max)."""

from __future__ import annotations

import numpy as np

from slewopt.cli.common import add_problem_argument, dumps, load
from slewopt.design.sweeps import mu_surface
from slewopt.model import DEFAULT_ELEMENTS, build_model, truncate
from slewopt.problem.units import to_display
from slewopt.references.response import final_states
from slewopt.references.surfaces import profile_surfaces
from slewopt.references.torque_shaped import TorqueShapedProfile
from slewopt.references.versine import VersineProfile

FAMILIES = {"torque-shaped": TorqueShapedProfile, "versine": VersineProfile}


def register(sub) -> None:
    """Add the ``surfaces`` subcommand."""
    p = sub.add_parser("surfaces", help="maneuver time (Fig 5) and residual energy (Fig 6) "
                       "over alpha and u_max")
    add_problem_argument(p)
    p.add_argument("--modes", type=int, default=6, metavar="N",
                   help="flexible modes (default 6, as the paper)")
    p.add_argument("--elements", type=int, default=DEFAULT_ELEMENTS, metavar="NE")
    p.add_argument("--grid", type=int, default=50, metavar="N", help="points per axis (50)")
    p.add_argument("--alpha-max", type=float, default=0.24, help="largest alpha (0.24)")
    p.add_argument("--umax-range", type=float, nargs=2, default=(0.25, 2.5),
                   metavar=("LO", "HI"), help="u_max range as multiples of the problem's")
    p.add_argument("--family", choices=sorted(FAMILIES), default="torque-shaped")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="save Figs 5 and 6 (PNG, PDF, SVG)")
    p.add_argument("--mu-gains", metavar="G1,G2,G3", default=None,
                   help="also compute Fig 7, max mu of Eq 22 along each reference, for these "
                   "law II gains (problem units, g2 > 0), e.g. 3000,800,0")
    p.add_argument("--mu-rate", type=float, default=1000.0, metavar="HZ",
                   help="samples per second along each reference for Fig 7 (1000)")
    p.add_argument("--plot-mu", metavar="FILE", help="save Fig 7 (needs --mu-gains)")
    p.set_defaults(run=run)


def run(args) -> int:
    """Compute the surfaces; print a summary (text or JSON), optionally save the figure."""
    problem = load(args)
    if args.grid < 2:
        raise ValueError(f"--grid = {args.grid}: must be >= 2")
    if not 0 < args.alpha_max < 0.25:
        raise ValueError(f"--alpha-max = {args.alpha_max}: must be in (0, 0.25)")
    lo, hi = args.umax_range
    if not 0 < lo < hi:
        raise ValueError(f"--umax-range = {lo} {hi}: need 0 < LO < HI")
    if args.plot_mu and not args.mu_gains:
        raise ValueError("--plot-mu: needs --mu-gains (Fig 7 depends on the gains)")
    m = problem.maneuver
    modal = truncate(build_model(problem, args.elements), args.modes)
    inertia = problem.design_inertia
    make = FAMILIES[args.family]
    alpha = np.linspace(0.0, args.alpha_max, args.grid)
    u_max = np.linspace(lo, hi, args.grid) * m.torque_limit
    surf = profile_surfaces(modal, lambda a, u: make(m.angle, u, inertia, a, m.start),
                            alpha, u_max, family=args.family)
    un = problem.units
    e_unit = un.torque
    e_scale = to_display(1.0, e_unit)
    # the paper's headline: alpha = 0.1 against alpha = 0 at the problem's u_max
    pair = [make(m.angle, m.torque_limit, inertia, a, m.start) for a in (0.0, 0.1)]
    e0, e1 = modal.energy(final_states(modal, pair))
    # ... and along the whole u_max axis (the ratio swings with where the modes' lobes fall)
    line = [make(m.angle, u, inertia, a, m.start) for a in (0.0, 0.1) for u in u_max]
    e_line = modal.energy(final_states(modal, line)).reshape(2, -1)
    ratios = e_line[0] / e_line[1]
    if args.plot:
        surf.plot(args.plot, torque_unit=un.torque, torque_scale=to_display(1.0, un.torque),
                  energy_unit=e_unit, energy_scale=e_scale)
    mu = None
    if args.mu_gains:
        from slewopt.cli.simulate import parse_gains

        g = np.array(parse_gains(args.mu_gains, "II", un.torque))
        if not g[1] > 0:
            raise ValueError(f"--mu-gains = {args.mu_gains!r}: g2 must be > 0 (Eq 22)")
        jb = problem.beam_inertia
        mu = mu_surface(modal, lambda a, u: make(m.angle, u, inertia, a, m.start), alpha,
                        u_max, g, jb, rate=args.mu_rate)
        mu_line = mu_surface(modal, lambda a, u: make(m.angle, u, inertia, a, m.start),
                             alpha[[0, -1]], np.array([m.torque_limit]), g, jb,
                             rate=args.mu_rate).mu_max[:, 0]
        if args.plot_mu:
            mu.plot(args.plot_mu, torque_unit=un.torque, torque_scale=to_display(1.0, un.torque))
    summary = {
        "problem": problem.name, "family": args.family, "n_flexible": args.modes,
        "alpha": alpha, "u_max": u_max * to_display(1.0, un.torque),
        "units": {"u_max": un.torque, "tf": "s", "residual_energy": e_unit},
        "tf": surf.tf, "residual_energy": surf.residual_energy * e_scale,
        "ratio_alpha0_over_alpha01": float(e0 / e1),
        "ratio_alpha0_over_alpha01_along_umax": ratios,
    }
    if mu is not None:
        summary["mu_max_deg_s"] = np.degrees(mu.mu_max)
        summary["mu_gains"] = [float(v) for v in args.mu_gains.split(",")]
        summary["mu_max_at_torque_limit_deg_s"] = {"alpha_0": float(np.degrees(mu_line[0])),
                                                   "alpha_max": float(np.degrees(mu_line[1]))}
    if args.json:
        print(dumps(summary))
        return 0
    print(f"{problem.name}: {args.family} surfaces on a {args.grid} x {args.grid} grid, "
          f"rigid + {args.modes} flexible modes")
    print(f"  alpha in [0, {args.alpha_max:g}], u_max in [{u_max[0] * e_scale:.4g}, "
          f"{u_max[-1] * e_scale:.4g}] {un.torque}")
    print(f"  t_f from {surf.tf.min():.3f} to {surf.tf.max():.3f} s; residual energy from "
          f"{surf.residual_energy.min() * e_scale:.3e} to "
          f"{surf.residual_energy.max() * e_scale:.3e} {e_unit}")
    print(f"  at u_max = {m.torque_limit * e_scale:.4g} {un.torque}: E(t_f) = {e0 * e_scale:.3e}"
          f" {e_unit} at alpha = 0, {e1 * e_scale:.3e} at alpha = 0.1: ratio {e0 / e1:.1f}")
    q = np.percentile(ratios, [10, 50, 90])
    print(f"  E(alpha = 0) / E(alpha = 0.1) along the u_max axis: median {q[1]:.3g}, "
          f"10-90 % range {q[0]:.3g} to {q[2]:.3g}")
    if mu is not None:
        md = np.degrees(mu.mu_max)
        col = np.degrees(mu_line)
        print(f"  Fig 7, gains {args.mu_gains}: max mu from {md.min():.3g} to {md.max():.3g} "
              f"deg/s; at u_max = {m.torque_limit * e_scale:.4g} {un.torque}: {col[0]:.3g} "
              f"deg/s at alpha = 0, {col[1]:.3g} at alpha = {alpha[-1]:g}")
    return 0
