#!/usr/bin/env python3
"""Closed-loop simulation speed: one 20 s slew and a batch of 1000 gain sets, 10 modes, 75 Hz.

slewopt: `simulate_loop` (exact zero-order-hold steps, batched over gain sets). Baseline, in the
same process: `scipy.integrate.solve_ivp` (RK45, rtol 1e-9) over each 75 Hz sample with the held
torque, the loop a user would otherwise write; for the batch it is timed on a few gain sets and
extrapolated. The plant is the default problem with 5 % modal damping (stable at 75 Hz with
these gains), law II, ideal sensors and no friction so both sides solve the same linear loop.

Then the realistic loop of the experiment (``tamu1991``: bearing stick-slip, encoder, rate
filter, 750 Hz gauge substeps, gauge noise and disturbances; 6 modes, 12 elements), what the gain
search and the Monte Carlo validation fly: one search generation (32 gain sets, one plant), a
200-draw validation (one plant per draw), and the event location itself against the reference
locator (a fresh matrix exponential per trial time) on the events of that generation.

Run: ``.venv/bin/python bench/bench_loop.py``
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import slewopt.loop.simulate as sim
from slewopt.design.validate import validate_design
from slewopt.loop.experiment import loop_config, make_reference, plant_problem
from slewopt.loop.plant import FrictionPlant
from slewopt.loop.simulate import LoopConfig, simulate_loop
from slewopt.model import build_model, truncate
from slewopt.problem import load_problem

ROOT = Path(__file__).resolve().parents[1]
OZIN = 0.27801385095378125 * 0.0254


def baseline(modal, ref_at, gains, x0, cfg) -> np.ndarray:
    k = modal.n_modes
    a = modal.Phi.T @ modal.model.slewed
    x = x0.copy()
    theta = [x[:k] @ a]
    for i in range(cfg.n_samples):
        u_r, th_r, w_r, _ = ref_at[i]
        u = u_r - gains[0] * (x[:k] @ a - th_r) - gains[1] * (x[k:] @ a - w_r)
        u = float(np.clip(u, -cfg.u_max, cfg.u_max))
        sol = solve_ivp(lambda _t, y, u=u: modal.A @ y + modal.B[:, 0] * u, (0, cfg.dt), x,
                        rtol=1e-9, atol=1e-12)
        x = sol.y[:, -1]
        theta.append(x[:k] @ a)
    return np.array(theta)


def linear_loop(p) -> None:
    """The frictionless loop against solve_ivp."""
    p = dataclasses.replace(p, structure=dataclasses.replace(p.structure, damping_ratio=0.05))
    modal = truncate(build_model(p, 20), 10)
    cfg = LoopConfig(sample_rate=75.0, substeps=1, duration=20.0, u_max=p.maneuver.torque_limit)
    ref = make_reference(p, modal, "II", cfg)
    plant = FrictionPlant(modal)
    g = np.array([3000 * OZIN, 800 * OZIN, 0.0])
    x0 = modal.rest_state(0.0)

    t0 = time.perf_counter()
    one = simulate_loop(plant, ref, g, x0, cfg, store_outputs=False)
    t_one = time.perf_counter() - t0
    ts = np.arange(cfg.n_samples) * cfg.dt
    ref_at = list(zip(*(np.asarray(v) for v in ref.at(ts)), strict=True))
    t0 = time.perf_counter()
    th_b = baseline(modal, ref_at, g, x0, cfg)
    t_base = time.perf_counter() - t0
    agree = np.max(np.abs(one.theta[0, :: cfg.substeps] - th_b))
    print(f"one 20 s slew: slewopt {t_one:.3f} s, solve_ivp {t_base:.2f} s, ratio "
          f"{t_base / t_one:.0f}; max |theta difference| {np.degrees(agree):.1e} deg")

    rng = np.random.default_rng(0)
    batch = np.column_stack([rng.uniform(300, 6000, 1000) * OZIN,
                             rng.uniform(300, 1500, 1000) * OZIN, np.zeros(1000)])
    t0 = time.perf_counter()
    simulate_loop(plant, ref, batch, x0, cfg, store_outputs=False)
    t_batch = time.perf_counter() - t0
    t0 = time.perf_counter()
    for row in batch[:3]:
        baseline(modal, ref_at, row, x0, cfg)
    t_base_batch = (time.perf_counter() - t0) / 3 * 1000
    print(f"1000 gain sets: slewopt {t_batch:.2f} s, solve_ivp {t_base_batch:.0f} s "
          f"(extrapolated from 3), ratio {t_base_batch / t_batch:.0f}")


def realistic_loop(p) -> None:
    """The experiment's loop, as the search and the validation fly it."""
    problem = plant_problem(p)
    modal = truncate(build_model(problem, 12), 6)
    cfg = loop_config(problem, seed=0)
    e = problem.experiment
    plant = FrictionPlant(modal, e.friction_coulomb, e.friction_viscous)
    ref = make_reference(problem, modal, "II", cfg)
    umax = problem.maneuver.torque_limit
    rng = np.random.default_rng(1)
    gains = np.column_stack([rng.uniform(0, 10 * umax, 32), rng.uniform(0, 5 * umax, 32),
                             np.zeros(32)])
    calls: list[tuple] = []
    fast = sim.resolve_one

    def recording(*args, **kwargs):
        calls.append(args)
        return fast(*args, **kwargs)

    sim.resolve_one = recording
    try:
        t0 = time.perf_counter()
        h = simulate_loop(plant, ref, gains, modal.rest_state(0.0), cfg, store_outputs=False)
        t_gen = time.perf_counter() - t0
    finally:
        sim.resolve_one = fast
    print(f"realistic loop, one search generation (32 gain sets, 20 s, {cfg.substeps} substeps "
          f"per {cfg.sample_rate:g} Hz period): {t_gen:.2f} s, {h.events} bearing phase changes")

    sample = calls[:: max(1, len(calls) // 300)]
    t0 = time.perf_counter()
    for args in sample:
        fast(*args)
    t_fast = (time.perf_counter() - t0) / len(sample)
    hs = cfg.dt / cfg.substeps
    t0 = time.perf_counter()
    for args in sample:
        x0, mode, w = args[2], args[3], args[4]
        sim.resolve_events(plant, x0, mode, w, hs, cfg.max_events, 0.0)
    t_ref = (time.perf_counter() - t0) / len(sample)
    print(f"event location: {1e6 * t_fast:.0f} us per substep with events, reference (expm per "
          f"trial time) {1e6 * t_ref:.0f} us, ratio {t_ref / t_fast:.1f}")

    g = np.array([2762.7 * OZIN, 898.1 * OZIN, 0.0])
    t0 = time.perf_counter()
    validate_design(problem, "II", g, draws=200, seed=0)
    print(f"Monte Carlo validation, 200 draws (models built, flown in one batch): "
          f"{time.perf_counter() - t0:.2f} s")


def main() -> None:
    p = load_problem(ROOT / "problems" / "tamu1991.toml")
    linear_loop(p)
    realistic_loop(p)


if __name__ == "__main__":
    main()
