#!/usr/bin/env python3
"""The cost of a fleet search (``slewopt tune --fleet K``) on tamu1991, law II, realistic loop.

Times, in one process: drawing and building the fleet of K plants (finite elements, modes and
sampled-loop maps of each), one generation of P candidates flown on the K draws (P x K runs
plus the P nominal ones, with the per-draw sampled-loop margins), and the validation of one
design over N fresh draws; then prints what the default budget of ``--fleet`` costs at that
rate (population 4 per free parameter, 8 generations plus the initial one and the winner's
re-evaluation). Timings are printed, never asserted; they scale with the load of the machine.

Run: ``.venv/bin/python bench/bench_fleet.py [--quick]`` (quick: K = 16, P = 8, N = 100).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from slewopt.design.search import evaluate
from slewopt.design.validate import validate_design
from slewopt.jobs.inputs import as_problem, with_damping
from slewopt.jobs.tuning_parts import tuning_case

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="K = 16, P = 8, N = 100")
    args = ap.parse_args()
    k, p, n = (16, 8, 100) if args.quick else (64, 16, 1000)
    base = as_problem(os.path.join(ROOT, "problems", "tamu1991.toml"))
    prob = with_damping(base, None)
    t0 = time.perf_counter()
    case = tuning_case(prob, "II", 6, 12, 0, None, prob.maneuver.alpha,
                       prob.maneuver.torque_limit, ideal=False, robust=False,
                       model_problem=base, fleet=k)
    t_build = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    lim = prob.maneuver.torque_limit
    gains = np.column_stack([rng.uniform(0.3, 1.0, p) * 10 * lim * 0.8,
                             rng.uniform(0.2, 1.0, p) * 5 * lim * 0.5, np.zeros(p)])
    t0 = time.perf_counter()
    evaluate(case, gains)
    t_gen = time.perf_counter() - t0
    per_run = t_gen / (p * (k + 1))
    t0 = time.perf_counter()
    validate_design(prob, "II", gains[0], draws=n, seed=0)
    t_val = time.perf_counter() - t0
    print(f"fleet of {k} plants built in {t_build:.1f} s")
    print(f"one generation: {p} candidates x ({k} draws + nominal) = {p * (k + 1)} runs in "
          f"{t_gen:.1f} s ({1e3 * per_run:.1f} ms per run)")
    print(f"validation over {n} fresh draws: {t_val:.1f} s ({1e3 * t_val / n:.1f} ms per run)")
    for free, what in ((2, "gains"), (4, "gains, alpha and u_max")):
        cands = 4 * free
        cand_runs = (9 * cands + 1) * (k + 1)
        est = t_build + cand_runs * per_run + t_val
        print(f"default --fleet {k} budget, law II {what}: {cands} candidates x 9 generations "
              f"+ winner = {cand_runs} runs, estimated {est:.0f} s with the validation")


if __name__ == "__main__":
    main()
