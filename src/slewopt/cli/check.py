"""``slewopt check PROBLEM``: validate a problem file and print its derived quantities."""

from __future__ import annotations

import math

from slewopt.cli.commands import HELP
from slewopt.cli.common import add_problem_argument, dumps, load
from slewopt.problem.spec import HubBeamStructure, Problem
from slewopt.problem.units import to_display


def register(sub) -> None:
    """Add the ``check`` subcommand."""
    p = sub.add_parser("check", help=HELP["check"])
    add_problem_argument(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)


def derived_quantities(problem: Problem) -> dict:
    """Derived quantities of a problem in the problem file's own units."""
    u = problem.units
    s = problem.structure
    out: dict = {"name": problem.name, "kind": "hub-beams" if isinstance(s, HubBeamStructure)
                 else "lumped"}
    inertia = {"unit": u.inertia, "total": to_display(s.total_inertia, u.inertia),
               "design": to_display(problem.design_inertia, u.inertia)}
    if isinstance(s, HubBeamStructure):
        b = s.beams
        inertia.update(hub=to_display(s.hub_inertia, u.inertia),
                       appendages=to_display(s.appendage_inertia, u.inertia),
                       per_beam=to_display(b.inertia_about_hub, u.inertia))
        out["beams"] = {
            "count": b.count,
            "length": to_display(b.length, u.length),
            "length_unit": u.length,
            "mass_each": to_display(b.mass, u.mass),
            "tip_mass_each": to_display(b.tip_mass, u.mass),
            "mass_unit": u.mass,
        }
    out["inertia"] = inertia
    m = problem.maneuver
    out["maneuver"] = {
        "angle": to_display(m.angle, u.angle),
        "angle_unit": u.angle,
        "torque_limit": to_display(m.torque_limit, u.torque),
        "torque_unit": u.torque,
        "alpha": m.alpha,
        "rigid_bang_bang_time_s": 2.0 * math.sqrt(problem.design_inertia * abs(m.angle)
                                                  / m.torque_limit),
    }
    return out


def run(args) -> int:
    """Print the derived quantities (text or JSON)."""
    problem = load(args)
    rate = problem.maneuver.torque_rate_limit
    if rate is not None:  # what mintime would refuse
        from slewopt.jobs.mintime import check_rate_limit  # the solver stack: only here

        check_rate_limit(problem, rate, None)
    d = derived_quantities(problem)
    if args.json:
        print(dumps(d))
        return 0
    inertia, man = d["inertia"], d["maneuver"]
    iu = inertia["unit"]
    print(f"{args.problem}: valid {d['kind']} problem '{d['name']}'")
    if "hub" in inertia:
        b = d["beams"]
        print(f"  beams           {b['count']} x {b['length']:.4g} {b['length_unit']}, "
              f"mass {b['mass_each']:.5g} {b['mass_unit']} each, tip mass "
              f"{b['tip_mass_each']:.5g} {b['mass_unit']}")
        print(f"  hub inertia     {inertia['hub']:.6g} {iu}")
        print(f"  appendages      {inertia['appendages']:.6g} {iu}  "
              f"({inertia['per_beam']:.6g} per beam with its tip mass)")
    print(f"  total inertia   {inertia['total']:.6g} {iu}")
    print(f"  design inertia  {inertia['design']:.6g} {iu}  "
          f"({100 * (inertia['design'] / inertia['total'] - 1):+.2f} % of the plant's)")
    print(f"  maneuver        {man['angle']:.6g} {man['angle_unit']} with |u| <= "
          f"{man['torque_limit']:.6g} {man['torque_unit']}, alpha = {man['alpha']:g}; "
          f"rigid bang-bang time (design inertia) {man['rigid_bang_bang_time_s']:.4f} s")
    return 0
