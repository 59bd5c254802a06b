"""``slewopt compare PROBLEM``: bang-bang against shaped torque on the flexible model."""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np

from slewopt.cli.common import add_problem_argument, dumps, load, table
from slewopt.model import DEFAULT_ELEMENTS, MODEL_KINDS, modal_model
from slewopt.ocp.solve import solve_min_time
from slewopt.problem.units import to_display
from slewopt.references.catalog import design_inertia_sweep, standard_profiles
from slewopt.references.compare import compare_profiles


def register(sub) -> None:
    """Add the ``compare`` subcommand."""
    p = sub.add_parser("compare", help="compare bang-bang, torque-shaped and input-shaped "
                       "profiles open loop on the flexible model")
    add_problem_argument(p)
    p.add_argument("--modes", type=int, default=10, metavar="N",
                   help="flexible modes of the plant (default 10)")
    p.add_argument("--elements", type=int, default=DEFAULT_ELEMENTS, metavar="NE",
                   help=f"finite elements per beam (default {DEFAULT_ELEMENTS})")
    p.add_argument("--model", choices=MODEL_KINDS, default="fe", help="modal model (default fe)")
    p.add_argument("--alpha", type=float, default=None,
                   help="shaping parameter of the torque-shaped and versine profiles "
                   "(default: the problem's)")
    p.add_argument("--level", type=float, default=None, metavar="E",
                   help="residual-energy level of the robustness band, in the problem's "
                   "torque unit times rad (default: 1e-3 of bang-bang's)")
    p.add_argument("--mintime-modes", type=int, default=2, metavar="K",
                   help="also compare the certified minimum-time slew of the rigid + K-mode "
                   "model, flown on the full plant (default 2; -1 to skip)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE", help="save a figure (PNG, PDF, SVG)")
    p.set_defaults(run=run)


def run(args) -> int:
    """Print the comparison table (text or JSON), optionally save the figure."""
    problem = load(args)
    if args.modes < 1:
        raise ValueError(f"--modes = {args.modes}: must be >= 1")
    modal = modal_model(problem, args.modes, args.model, args.elements)
    profiles = standard_profiles(problem, modal, alpha=args.alpha)
    if args.mintime_modes >= 0:
        k = min(args.mintime_modes, args.modes)
        m = problem.maneuver
        opt = solve_min_time(modal_model(problem, k, args.model, args.elements), m.start,
                             m.angle, m.torque_limit)
        if opt.certified:
            prof = dataclasses.replace(opt.profile(), name=f"minimum-time ({k} modes)")
            profiles.append(prof)
        else:
            print(f"slewopt compare: minimum-time ({k} modes) not certified, left out: "
                  f"{'; '.join(opt.reasons)}", file=sys.stderr)
    u = problem.units
    energy_unit = u.torque  # energy = torque x angle (rad)
    level = None if args.level is None else args.level / to_display(1.0, energy_unit)
    cmp = compare_profiles(modal, profiles, reference_tf=profiles[0].tf, level=level)
    has_moment = "root_moment" in modal.output_names
    rows_json = []
    for m in cmp.metrics:
        lo, hi = m.robustness.band
        rows_json.append({
            "name": m.name,
            "tf": m.tf,
            "time_penalty": m.time_penalty,
            "residual_energy": to_display(m.residual_energy, energy_unit),
            "peak_root_moment": to_display(m.peak_root_moment, u.torque) if has_moment else None,
            "peak_tip_deflection": to_display(m.peak_tip_deflection, u.length) if has_moment
            else None,
            "peak_torque": to_display(m.peak_torque, u.torque),
            "angle_error": to_display(m.angle_error, u.angle),
            "robustness_band": None if math.isnan(lo) else [lo, hi],
            "robustness_width": m.robustness.width,
        })
    ratios = np.linspace(0.9, 1.1, 21)
    sweep = design_inertia_sweep(problem, modal, ratios, alpha=args.alpha)
    if args.plot:
        cmp.plot(args.plot, sweep=sweep, angle_unit=u.angle, angle_scale=to_display(1.0, u.angle))
    if args.json:
        print(dumps({
            "problem": problem.name, "n_flexible": args.modes, "n_elements": args.elements,
            "units": {"tf": "s", "residual_energy": energy_unit, "peak_root_moment": u.torque,
                      "peak_tip_deflection": u.length, "peak_torque": u.torque,
                      "angle_error": u.angle, "robustness_band": "frequency factor"},
            "level": to_display(cmp.level, energy_unit),
            "profiles": rows_json,
            "design_inertia_sweep": {
                "ratio": ratios,
                "angle_error": {k: to_display(1.0, u.angle) * v
                                for k, v in sweep.angle_error.items()},
                "residual_energy": {k: to_display(1.0, energy_unit) * v
                                    for k, v in sweep.residual_energy.items()},
            },
        }))
        return 0
    print(f"{problem.name}: open-loop profiles on rigid + {args.modes} flexible modes "
          f"(designed with inertia {to_display(problem.design_inertia, u.inertia):.6g} "
          f"{u.inertia}, plant {to_display(problem.structure.total_inertia, u.inertia):.6g})")
    rows = []
    for r in rows_json:
        band = r["robustness_band"]
        rows.append([
            r["name"], f"{r['tf']:.4f}", f"{100 * r['time_penalty']:.1f}",
            f"{r['residual_energy']:.3e}",
            "-" if r["peak_root_moment"] is None else f"{r['peak_root_moment']:.2f}",
            "-" if r["peak_tip_deflection"] is None else f"{r['peak_tip_deflection']:.3f}",
            f"{r['angle_error']:+.3f}",
            "none" if band is None else f"{band[0]:.3f}-{band[1]:.3f}",
        ])
    print(table(["profile", "tf [s]", "+t %", f"E(tf) [{energy_unit}]",
                 f"|M0| [{u.torque}]", f"|y_tip| [{u.length}]", f"err [{u.angle}]",
                 "band"], rows))
    print(f"band: frequency factors around 1 where E(tf) < {to_display(cmp.level, energy_unit):.3g}"
          f" {energy_unit}; peaks over [0, tf + {cmp.after:.2f} s]")
    return 0
