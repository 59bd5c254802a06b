#!/usr/bin/env python3
"""Minimum time and switch count of the default problem for 1..10, 20, 30 and 40 flexible modes.

Run: ``PYTHONPATH=src python bench/mintime_modes.py [PROBLEM] [--modes 1,2,3] [--models fe,exact]``.
Each row is one ``solve_min_time`` call (what ``slewopt mintime --modes N --model KIND`` runs),
with its own costate continuation and certificate. The finite-element rows use
``max(20, 2 N)`` elements per beam, so that the highest mode kept is resolved (its frequency
error against the exact model, ``fe err``, is printed: 0.3 % at N = 10 on 20 elements, 3 % at
N = 20 on 20, 0.3 % on 40). ``solve`` is wall time, ``cpu`` the process's CPU time (the machine
may be shared: the load average is printed before and after).
"""

from __future__ import annotations

import argparse
import os
import time

from slewopt.model import modal_model
from slewopt.ocp import solve_min_time
from slewopt.problem import load_problem

DEFAULT_MODES = "1,2,3,4,5,6,7,8,9,10,20,30,40"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("problem", nargs="?", default="problems/tamu1991.toml")
    ap.add_argument("--modes", default=DEFAULT_MODES,
                    help=f"comma-separated mode counts (default {DEFAULT_MODES})")
    ap.add_argument("--models", default="fe,exact", help="comma-separated: fe, exact")
    args = ap.parse_args()
    counts = [int(k) for k in args.modes.split(",")]
    kinds = args.models.split(",")
    p = load_problem(args.problem)
    m = p.maneuver
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{'N':>2}  {'model':>5}  {'el.':>3}  {'fe err':>7}  {'tf [s]':>16}  "
          f"{'switches':>8}  {'certified':>9}  {'argument':>10}  {'solve [s]':>9}  "
          f"{'cpu [s]':>7}")
    for n in counts:
        exact = modal_model(p, n, "exact")
        for kind in kinds:
            ne = max(20, 2 * n) if kind == "fe" else 0
            modal = modal_model(p, n, "fe", ne) if kind == "fe" else exact
            err = f"{modal.omega[-1] / exact.omega[-1] - 1:7.1e}" if kind == "fe" else "      -"
            c0 = time.process_time()
            res = solve_min_time(modal, m.start, m.angle, m.torque_limit)
            cpu = time.process_time() - c0
            arg = res.certificate.argument if res.certificate is not None else "-"
            print(f"{n:>2}  {kind:>5}  {ne or '-':>3}  {err}  {res.tf:16.12f}  "
                  f"{len(res.switch_times):>8}  {res.certified!s:>9}  {arg:>10}  "
                  f"{res.solve_seconds:9.2f}  {cpu:7.2f}", flush=True)
            if not res.certified:
                print(f"    not certified: {'; '.join(res.reasons)}", flush=True)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
