#!/usr/bin/env python3
"""Time Fig 7 (max mu of Eq 22 over a 50 x 50 (alpha, u_max) grid) against the per-point path.

slewopt: the whole grid in closed form (`slewopt.design.sweeps.mu_max_batch`: on every torque
piece each mode's response is a polynomial plus a damped sinusoid, summed over the modes block by
block as small matrix products). Baseline: the per-point evaluation slewopt used before, one
exact open-loop response (matrix exponentials, `tracking_deltas`) per grid point, run on the
whole grid (or on ``--sample N`` random points, extrapolated) in the same process. Prints both
times, the ratio and the largest relative difference on the points both computed.

Run: ``.venv/bin/python bench/bench_fig7.py [--sample N]``
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from slewopt.design.sweeps import mu_surface
from slewopt.model import build_model, truncate
from slewopt.problem import load_problem
from slewopt.problem.units import to_display
from slewopt.references import TorqueShapedProfile

ROOT = Path(__file__).resolve().parents[1]
GRID = 50


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sample", type=int, default=0, metavar="N",
                    help="run the per-point baseline on N random grid points only (0: all)")
    args = ap.parse_args()
    p = load_problem(ROOT / "problems" / "tamu1991.toml")
    m = p.maneuver
    modal = truncate(build_model(p, 20), 6)
    alpha = np.linspace(0.0, 0.24, GRID)
    u_max = np.linspace(0.25, 2.5, GRID) * m.torque_limit
    k = 1.0 / to_display(1.0, "ozf*in")
    gains = np.array([3000.0 * k, 800.0 * k, 0.0])  # the law II experiment's

    def make(a, u):
        return TorqueShapedProfile(m.angle, u, p.design_inertia, a, m.start)

    t0 = time.perf_counter()
    fast = mu_surface(modal, make, alpha, u_max, gains, p.beam_inertia).mu_max
    t_new = time.perf_counter() - t0

    if args.sample:
        rng = np.random.default_rng(0)
        picks = rng.integers(0, GRID, size=(args.sample, 2))
    else:
        picks = np.array([(i, j) for i in range(GRID) for j in range(GRID)])
    t0 = time.perf_counter()
    slow = np.array([mu_surface(modal, make, alpha[[i]], u_max[[j]], gains, p.beam_inertia,
                                method="per-point").mu_max[0, 0] for i, j in picks])
    t_base = (time.perf_counter() - t0) * GRID * GRID / len(picks)
    agree = np.max(np.abs(fast[picks[:, 0], picks[:, 1]] / slow - 1))
    how = "all points" if not args.sample else f"extrapolated from {len(picks)} points"
    print(f"Fig 7, 50 x 50 grid, rigid + 6 modes, gains 3000,800,0 ozf*in: closed form "
          f"{t_new:.2f} s, per-point {t_base:.1f} s ({how}), ratio {t_base / t_new:.0f}")
    print(f"max |mu_closed / mu_per_point - 1| over {len(picks)} points: {agree:.1e}; "
          f"max mu from {np.degrees(fast.min()):.3g} to {np.degrees(fast.max()):.3g} deg/s")


if __name__ == "__main__":
    main()
