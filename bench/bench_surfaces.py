#!/usr/bin/env python3
"""Time the 50 x 50 Fig 5/6 surfaces against a per-point ODE loop, in the same process.

slewopt: every grid point's exact residual state from batched matrix exponentials
(`slewopt.references.surfaces`). Baseline: what a user would otherwise write, one
`scipy.integrate.solve_ivp` (DOP853, rtol 1e-10) per grid point on the same modal model, run on a
random sample of grid points and extrapolated to the full grid (the full loop takes minutes).
Prints both times, the ratio, and the agreement on the sampled points.

Run: ``.venv/bin/python bench/bench_surfaces.py``
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from slewopt.model import build_model, truncate
from slewopt.problem import load_problem
from slewopt.references import TorqueShapedProfile
from slewopt.references.surfaces import profile_surfaces

ROOT = Path(__file__).resolve().parents[1]
GRID, SAMPLE = 50, 20


def ode_residual(modal, prof) -> float:
    x = modal.rest_state(prof.start)
    for seg in prof.segments():  # restart at every breakpoint, as a careful user would
        sol = solve_ivp(lambda t, y, seg=seg: modal.A @ y + modal.B[:, 0] * seg(t),
                        (seg.t0, seg.t1), x, method="DOP853", rtol=1e-10, atol=1e-13)
        x = sol.y[:, -1]
    return float(modal.energy(x))


def main() -> None:
    p = load_problem(ROOT / "problems" / "tamu1991.toml")
    m = p.maneuver
    modal = truncate(build_model(p, 20), 6)
    alpha = np.linspace(0.0, 0.24, GRID)
    u_max = np.linspace(0.25, 2.5, GRID) * m.torque_limit

    def make(a, u):
        return TorqueShapedProfile(m.angle, u, p.design_inertia, a)

    t0 = time.perf_counter()
    surf = profile_surfaces(modal, make, alpha, u_max)
    t_new = time.perf_counter() - t0

    rng = np.random.default_rng(0)
    picks = rng.integers(0, GRID, size=(SAMPLE, 2))
    t0 = time.perf_counter()
    ref = [ode_residual(modal, make(alpha[i], u_max[j])) for i, j in picks]
    t_base = (time.perf_counter() - t0) * GRID * GRID / SAMPLE
    got = surf.residual_energy[picks[:, 0], picks[:, 1]]
    scale = np.max(surf.residual_energy)
    agree = np.max(np.abs(got - np.array(ref))) / scale
    print(f"50 x 50 surfaces, rigid + 6 modes: slewopt {t_new:.2f} s, "
          f"solve_ivp loop {t_base:.1f} s (extrapolated from {SAMPLE} points), "
          f"ratio {t_base / t_new:.1f}")
    print(f"max |E_slewopt - E_ode| / max E on the sampled points: {agree:.1e}")


if __name__ == "__main__":
    main()
