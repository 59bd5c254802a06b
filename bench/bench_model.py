#!/usr/bin/env python3
"""Time building the hub-beam model and its modes for 10, 40 and 160 elements.

Baseline, run in the same process: the loop a user would otherwise write, assembling the
textbook element matrices one element at a time and solving the full generalized eigenproblem
(eigenvalues and mode shapes) with scipy. slewopt does more per call (all outputs, energy parts,
parameter derivatives, HOT matrices, an exact rigid mode), so a ratio near 1 is the aim.
Prints wall times and the ratio baseline / slewopt (higher is better for slewopt).

Run: ``.venv/bin/python bench/bench_model.py``
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import scipy.linalg

from slewopt.model import build_model, modal_analysis
from slewopt.problem import load_problem

ROOT = Path(__file__).resolve().parents[1]


def baseline(structure, ne: int) -> np.ndarray:
    """Element-by-element assembly with the textbook matrices and a dense eigen-solve."""
    b = structure.beams
    lo, l, EI, rho, m = b.root_radius, b.tip_radius, b.EI, b.mass_per_length, b.tip_mass
    h = (l - lo) / ne
    n = 1 + 2 * ne
    M = np.zeros((n, n))
    K = np.zeros((n, n))
    Ke = EI / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h**2, -6 * h, 2 * h**2],
                               [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h**2, -6 * h, 4 * h**2]])
    Me = rho * h / 420 * np.array([[156, 22 * h, 54, -13 * h],
                                   [22 * h, 4 * h**2, 13 * h, -3 * h**2],
                                   [54, 13 * h, 156, -22 * h],
                                   [-13 * h, -3 * h**2, -22 * h, 4 * h**2]])
    for e in range(ne):
        xa = lo + e * h
        dofs = [2 * e - 1, 2 * e, 2 * e + 1, 2 * e + 2]
        # coupling int rho x N dx, by Simpson-exact 3-point Gauss on the element
        c = np.zeros(4)
        for xi, w in zip((0.1127016654, 0.5, 0.8872983346), (5 / 18, 8 / 18, 5 / 18),
                         strict=True):
            N = np.array([1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3),
                          3 * xi**2 - 2 * xi**3, h * (-(xi**2) + xi**3)])
            c += rho * h * w * (xa + h * xi) * N
        for i in range(4):
            if dofs[i] < 1:
                continue
            M[0, dofs[i]] += 4 * c[i]
            M[dofs[i], 0] += 4 * c[i]
            for j in range(4):
                if dofs[j] < 1:
                    continue
                M[dofs[i], dofs[j]] += 4 * Me[i, j]
                K[dofs[i], dofs[j]] += 4 * Ke[i, j]
    M[0, 0] += structure.hub_inertia + 4 * (rho * (l**3 - lo**3) / 3 + m * l**2)
    M[0, n - 2] += 4 * m * l
    M[n - 2, 0] += 4 * m * l
    M[n - 2, n - 2] += 4 * m
    lam, _modes = scipy.linalg.eigh(K, M)  # frequencies and mode shapes, as slewopt
    return np.sqrt(np.clip(lam, 0, None))


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    problem = load_problem(ROOT / "problems" / "tamu1991.toml")
    print(f"{'elements':>8}  {'slewopt [ms]':>12}  {'baseline [ms]':>13}  {'ratio':>6}  "
          f"{'max |f - f_base|/f':>18}")
    for ne in (10, 40, 160):
        repeat = 20 if ne < 160 else 5
        t_new = best_of(lambda ne=ne: modal_analysis(build_model(problem, ne)), repeat)
        t_base = best_of(lambda ne=ne: baseline(problem.structure, ne), repeat)
        w_new = modal_analysis(build_model(problem, ne)).omega[1:]
        w_base = baseline(problem.structure, ne)[1:]
        agree = np.max(np.abs(w_new - w_base) / w_base)
        print(f"{ne:>8}  {1e3 * t_new:>12.2f}  {1e3 * t_base:>13.2f}  {t_base / t_new:>6.2f}  "
              f"{agree:>18.1e}")


if __name__ == "__main__":
    main()
