"""``slewopt modes PROBLEM``: natural frequencies, discretized against exact."""

from __future__ import annotations

import numpy as np

from slewopt.cli.check import derived_quantities
from slewopt.cli.commands import HELP
from slewopt.cli.common import add_problem_argument, dumps, load, table
from slewopt.jobs.checks import check_elements, fit_modes
from slewopt.model import DEFAULT_ELEMENTS, build_model
from slewopt.model.frequencies import compare_frequencies


def register(sub) -> None:
    """Add the ``modes`` subcommand."""
    p = sub.add_parser("modes", help=HELP["modes"])
    add_problem_argument(p)
    p.add_argument("--modes", type=int, default=None, metavar="N",
                   help="number of flexible modes (default 6, or all a lumped model has when "
                   "fewer)")
    p.add_argument("--elements", type=int, default=DEFAULT_ELEMENTS, metavar="NE",
                   help=f"finite elements per beam (default {DEFAULT_ELEMENTS})")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)


def run(args) -> int:
    """Print the frequency table (text or JSON)."""
    problem = load(args)
    elements = check_elements(args.elements)
    args.modes = fit_modes(problem, args.modes, 6, elements, lowest=1)
    model = build_model(problem, elements)
    cmp = compare_frequencies(problem.structure, model, args.modes)
    hz = 1.0 / (2 * np.pi)
    d = derived_quantities(problem)
    if args.json:
        print(dumps({
            "problem": problem.name,
            "n_elements": cmp.n_elements,
            "frequencies_hz": cmp.coupled * hz,
            "exact_frequencies_hz": cmp.coupled_exact * hz,
            "relative_error": cmp.coupled_error,
            "clamped_frequencies_hz": cmp.clamped_exact * hz,
            "clamped_discretized_hz": cmp.clamped * hz,
            "clamped_relative_error": cmp.clamped_error,
            "inertia": d["inertia"],
        }))
        return 0
    rows = [
        [str(k + 1), f"{cmp.coupled[k] * hz:.5f}", f"{cmp.coupled_exact[k] * hz:.5f}",
         f"{cmp.coupled_error[k]:.2e}", f"{cmp.clamped[k] * hz:.5f}",
         f"{cmp.clamped_exact[k] * hz:.5f}", f"{cmp.clamped_error[k]:.2e}"]
        for k in range(args.modes)
    ]
    what = (f"{cmp.n_elements} Hermite-cubic elements per beam" if cmp.n_elements
            else "lumped model (exact as given)")
    print(f"{problem.name}: flexible natural frequencies [Hz], {what}")
    print(table(["mode", "coupled", "exact", "rel.err", "clamped", "exact", "rel.err"], rows))
    iu = d["inertia"]["unit"]
    parts = ", ".join(f"{k} {d['inertia'][k]:.6g}" for k in ("hub", "appendages", "total")
                      if k in d["inertia"])
    print(f"inertia [{iu}]: {parts}")
    return 0
