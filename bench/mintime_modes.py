#!/usr/bin/env python3
"""Minimum time and switch count of the default problem for 1..10 flexible modes, FE and exact.

Run: ``PYTHONPATH=src python bench/mintime_modes.py [PROBLEM] [--max-modes N | --modes 1,2,3]``.
Each row is one ``solve_min_time`` call (what ``slewopt mintime --modes N --model KIND`` runs),
with its own costate continuation and certificate.
"""

from __future__ import annotations

import argparse

from slewopt.model import modal_model
from slewopt.ocp import solve_min_time
from slewopt.problem import load_problem


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("problem", nargs="?", default="problems/tamu1991.toml")
    ap.add_argument("--max-modes", type=int, default=10)
    ap.add_argument("--modes", default=None,
                    help="comma-separated mode counts (default 1..--max-modes)")
    args = ap.parse_args()
    counts = ([int(k) for k in args.modes.split(",")] if args.modes
              else range(1, args.max_modes + 1))
    p = load_problem(args.problem)
    m = p.maneuver
    print(f"{'N':>2}  {'model':>5}  {'tf [s]':>16}  {'switches':>8}  {'certified':>9}  "
          f"{'argument':>10}  {'solve [s]':>9}")
    for n in counts:
        for kind in ("fe", "exact"):
            res = solve_min_time(modal_model(p, n, kind), m.start, m.angle, m.torque_limit)
            arg = res.certificate.argument if res.certificate is not None else "-"
            print(f"{n:>2}  {kind:>5}  {res.tf:16.12f}  {len(res.switch_times):>8}  "
                  f"{res.certified!s:>9}  {arg:>10}  {res.solve_seconds:9.2f}", flush=True)


if __name__ == "__main__":
    main()
