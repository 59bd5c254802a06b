#!/usr/bin/env python3
"""Gain tuning, law II on tamu1991 in the realistic loop: slewopt vs solve_ivp + Nelder-Mead.

The case is the one ``slewopt tune problems/tamu1991.toml --law II`` builds: ``plant_problem``
(the hardware's 5 % modal damping), 12 elements, 6 flexible modes, the 75 Hz loop of
``loop_config`` (encoder, encoder-derived rate filter, gauges at 750 Hz, disturbance torque),
bearing friction with stick-slip (``FrictionPlant``), law II's rigid torque-shaped reference.
The objective is the tuner's: settling time plus its penalty for violating the constraints
(overshoot <= 1 deg, settling <= 8 s), in the same process on both sides:

* slewopt: ``tune_gains`` (differential evolution, seed 0, whole generations flown as one
  batched ``simulate_loop``), then ``validate_design`` over N Monte Carlo plant draws;
* baseline: what a user would otherwise write, one gain set at a time, each 75 Hz control
  period integrated with ``scipy.integrate.solve_ivp`` (RK45) under the held, saturated torque,
  searched by ``scipy.optimize.minimize`` (Nelder-Mead from the paper's 3000, 800 ozf*in gains,
  with a penalty for leaving the stable region g1 >= 0, g2 >= 0). Its validation would be N more
  such runs; it is estimated from the measured time per run, not run.

Timings are printed, never asserted. Budgets are small (``--quick`` smaller still), so the
designs are what each method reaches within them, not converged optima.

Run: ``.venv/bin/python bench/bench_tune.py [--quick]``
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time
from pathlib import Path

import numpy as np
import scipy.optimize
import scipy.signal
from scipy.integrate import solve_ivp

from slewopt.design.search import Constraints, GainBox, TuningCase, evaluate_fixed, tune_gains
from slewopt.design.validate import validate_design
from slewopt.loop.experiment import loop_config, make_reference, plant_problem
from slewopt.loop.plant import FrictionPlant
from slewopt.loop.simulate import simulate_loop
from slewopt.model import build_model, truncate
from slewopt.problem import load_problem
from slewopt.problem.units import to_display

ROOT = Path(__file__).resolve().parents[1]
OZIN = 1.0 / to_display(1.0, "ozf*in")  # N m per ozf*in
PAPER_GAINS = np.array([3000.0 * OZIN, 800.0 * OZIN, 0.0])  # Junkins, Rahman & Bang (1991)
N_ELEMENTS, N_FLEXIBLE, SEED = 12, 6, 0
MAX_OVERSHOOT_DEG, MAX_SETTLING = 1.0, 8.0
PENALTY = 1e3  # tune_gains' default
RTOL, ATOL = 1e-6, 1e-9
AIM_SECONDS, AIM_DRAWS = 60.0, 1000

BUDGETS = {  # DE popsize per gain, DE generations, Nelder-Mead evaluations, validation draws
    "quick": {"popsize": 2, "maxiter": 1, "maxfev": 3, "draws": (16, 64)},
    "default": {"popsize": 8, "maxiter": 8, "maxfev": 15, "draws": (100, AIM_DRAWS)},
}


def penalized(cons: Constraints, settling: float, overshoot: float) -> tuple[float, float]:
    """``tune_gains``' penalized objective and the worst relative violation of one design."""
    viol = cons.violations({"settling_time": np.array([settling]),
                            "overshoot": np.array([overshoot])})
    worst = max(float(v[0]) for v in viol.values())
    return settling + PENALTY * max(worst, 0.0) * (1.0 + abs(settling)), worst


class Baseline:
    """The hand-written loop: solve_ivp over each control period, one gain set at a time.

    Reproduced: the same modal model (with its 5 % damping) and viscous bearing friction, law
    II's reference sampled at the control instants, zero-order hold at 75 Hz, saturation, the
    0.01 deg encoder, the rate from the encoder (backward difference and 2nd-order 10 Hz
    Butterworth, as on the hardware), the angle recorded at the 750 Hz gauge instants so the
    settling time is read on the same grid. Omitted: Coulomb friction and stick-slip (events),
    the random disturbance torque, the strain gauges and their noise (unused: g3 = 0).
    """

    def __init__(self, problem, modal, reference, config) -> None:
        e = problem.experiment
        self.k = modal.n_modes
        self.a = modal.Phi.T @ modal.model.slewed
        self.B = modal.B[:, 0]
        c_rate = np.concatenate([np.zeros(self.k), self.a])
        self.A = modal.A - e.friction_viscous * np.outer(self.B, c_rate)
        self.x0 = modal.rest_state(problem.maneuver.start)
        self.cfg = config
        ts = np.arange(config.n_samples) * config.dt
        self.ref = list(zip(*(np.asarray(v, float).tolist() for v in reference.at(ts)),
                            strict=True))
        b, a = scipy.signal.butter(2, e.rate_filter_cutoff, fs=e.sample_rate)
        self.fb = np.convolve(b, [1.0, -1.0]) * e.sample_rate
        self.fa = np.convolve(a, [1.0, 0.0])
        self.q = e.encoder_resolution
        self.m = problem.maneuver
        self.band = 0.02 * abs(self.m.final - self.m.start)
        self.runs = 0
        self.seconds = 0.0

    def simulate(self, g1: float, g2: float) -> np.ndarray:
        """Hub angle at every gauge instant of the run."""
        t_start = time.perf_counter()
        cfg, k, a, A, B = self.cfg, self.k, self.a, self.A, self.B
        x = self.x0.copy()
        theta = [float(a @ x[:k])]
        zi = scipy.signal.lfilter_zi(self.fb, self.fa) * (self.q * round(theta[0] / self.q))
        frac = np.arange(1, cfg.substeps + 1) / cfg.substeps
        for i in range(cfg.n_samples):
            th_m = self.q * round(float(a @ x[:k]) / self.q)
            rate_m, zi = scipy.signal.lfilter(self.fb, self.fa, [th_m], zi=zi)
            u_r, th_r, w_r, _ = self.ref[i]
            u = u_r - g1 * (th_m - th_r) - g2 * (float(rate_m[0]) - w_r)
            u = min(max(u, -cfg.u_max), cfg.u_max)
            t0 = i * cfg.dt
            t_eval = t0 + cfg.dt * frac
            t_eval[-1] = t0 + cfg.dt
            sol = solve_ivp(lambda _t, y, u=u: A @ y + B * u, (t0, t0 + cfg.dt), x,
                            t_eval=t_eval, rtol=RTOL, atol=ATOL)
            x = sol.y[:, -1]
            theta.extend((a @ sol.y[:k]).tolist())
        self.runs += 1
        self.seconds += time.perf_counter() - t_start
        return np.array(theta)

    def metrics(self, theta: np.ndarray) -> tuple[float, float]:
        """Settling time (the run's length if it never settles) and overshoot, as slewopt's."""
        t = np.arange(theta.size) * (self.cfg.dt / self.cfg.substeps)
        err = theta - self.m.final
        out = np.abs(err) > self.band
        if out[-1]:
            settle = self.cfg.duration
        elif not out.any():
            settle = 0.0
        else:
            settle = float(t[min(np.flatnonzero(out)[-1] + 1, t.size - 1)])
        direction = math.copysign(1.0, self.m.final - self.m.start)
        return settle, max(0.0, float(np.max(direction * err)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small budgets (about a minute)")
    mode = "quick" if ap.parse_args().quick else "default"
    bud = BUDGETS[mode]
    t_bench, cpu_bench = time.perf_counter(), time.process_time()
    load0 = os.getloadavg()[0]

    problem = plant_problem(load_problem(ROOT / "problems" / "tamu1991.toml"))
    modal = truncate(build_model(problem, N_ELEMENTS), N_FLEXIBLE)
    config = loop_config(problem, seed=SEED)
    e, m = problem.experiment, problem.maneuver
    plant = FrictionPlant(modal, e.friction_coulomb, e.friction_viscous)
    ref = make_reference(problem, modal, "II", config)
    case = TuningCase(plant, config, ref, modal.rest_state(m.start), m.start, m.final)
    umax = m.torque_limit
    box = GainBox(g1=(0.0, 10 * umax), g2=(0.0, 5 * umax))  # the CLI's default box
    cons = Constraints(max_overshoot=math.radians(MAX_OVERSHOOT_DEG), max_settling=MAX_SETTLING)
    base = Baseline(problem, modal, ref, config)

    def oz(g) -> str:
        return f"{g[0] / OZIN:6.0f}, {g[1] / OZIN:5.0f}"

    print(f"bench_tune ({mode}): {problem.name}, law II, realistic loop: {N_ELEMENTS} elements, "
          f"{N_FLEXIBLE} flexible modes, {problem.structure.damping_ratio:.0%} modal damping, "
          f"{config.sample_rate:g} Hz ZOH, {config.substeps} substeps, {config.duration:g} s")
    print(f"objective: settling time [s] + {PENALTY:g} x relative violation x (1 + settling) "
          f"(overshoot <= {MAX_OVERSHOOT_DEG:g} deg, settling <= {MAX_SETTLING:g} s)")
    print(f"baseline: solve_ivp RK45 (rtol {RTOL:g}, atol {ATOL:g}) per control period, one "
          "gain set at a time; ZOH, saturation, encoder, rate filter, viscous friction kept;")
    print("          OMITTED: Coulomb friction / stick-slip, disturbance torque, gauges and "
          "their noise (unused at g3 = 0)")
    print("gains below in ozf*in/rad, ozf*in*s/rad (g3 = 0)")

    # --- slewopt: tune (the tuner's batched evaluations are timed per generation) ---------
    stamps: list[float] = []
    t0, c0 = time.perf_counter(), time.process_time()
    res = tune_gains(case, box, objective="settling_time", constraints=cons, seed=SEED,
                     popsize=bud["popsize"], maxiter=bud["maxiter"],
                     progress=lambda _msg: stamps.append(time.perf_counter()))
    t_tune, cpu_tune = time.perf_counter() - t0, time.process_time() - c0
    n_batched = res.evaluated.shape[0]
    t_batched = stamps[-1] - t0
    t_single = t_tune - t_batched  # the winner is flown once more, alone
    per_gen = n_batched // len(stamps)

    # --- baseline: Nelder-Mead over solve_ivp runs from the paper's gains -----------------
    first: dict[str, np.ndarray] = {}
    best = {"f": math.inf, "g": PAPER_GAINS[:2].copy()}

    def objective(z: np.ndarray) -> float:
        g1, g2 = float(z[0]), float(z[1])
        if g1 < 0 or g2 < 0:  # outside the Lyapunov-stable region: refuse, do not fly
            return 1e6 * (1.0 + (max(-g1, 0.0) + max(-g2, 0.0)) / OZIN)
        theta = base.simulate(g1, g2)
        first.setdefault("theta", theta)
        settle, over = base.metrics(theta)
        f, _ = penalized(cons, settle, over)
        if f < best["f"]:
            best.update(f=f, g=np.array([g1, g2]), settle=settle, over=over)
        return f

    t0, c0 = time.perf_counter(), time.process_time()
    nm = scipy.optimize.minimize(objective, PAPER_GAINS[:2], method="Nelder-Mead",
                                 options={"maxfev": bud["maxfev"], "xatol": 1e-9, "fatol": 1e-9})
    t_nm, cpu_nm = time.perf_counter() - t0, time.process_time() - c0
    per_run = base.seconds / base.runs
    g_nm = np.array([*best["g"], 0.0])

    # --- like for like: slewopt on exactly the loop the baseline solves --------------------
    lin_cfg = dataclasses.replace(config, disturbance_sigma=0.0)
    lin_plant = FrictionPlant(modal, 0.0, e.friction_viscous)
    lin_batch = np.vstack([PAPER_GAINS, res.evaluated[: per_gen - 1]])
    t0 = time.perf_counter()
    hist = simulate_loop(lin_plant, ref, lin_batch, case.x0, lin_cfg, store_outputs=False)
    t_lin = time.perf_counter() - t0
    agree = float(np.max(np.abs(hist.theta[0] - first["theta"])))

    # --- every design flown on the realistic loop, each alone (row 0: same noise) ----------
    def realistic(g: np.ndarray) -> tuple[float, float, float]:
        r = evaluate_fixed(case, g, "settling_time", cons)
        s, o = r.metrics["settling_time"], r.metrics["overshoot"]
        return s, o, penalized(cons, s, o)[0]

    rows = {"slewopt": (res.metrics["settling_time"], res.metrics["overshoot"],
                        penalized(cons, res.metrics["settling_time"], res.metrics["overshoot"])[0]),
            "baseline": realistic(g_nm)}
    if mode == "default":
        rows["paper"] = realistic(PAPER_GAINS)
    s_pp, o_pp = base.metrics(first["theta"])
    own = {"paper": (s_pp, o_pp, penalized(cons, s_pp, o_pp)[0]),
           "baseline": (best["settle"], best["over"], best["f"])}
    i_win = int(np.flatnonzero(np.all(res.evaluated == res.gains, axis=1))[0])
    s_sel = float(res.evaluated_metrics["settling_time"][i_win])

    # --- validation of slewopt's design ----------------------------------------------------
    val_t: dict[int, float] = {}
    val_cpu: dict[int, float] = {}
    verdicts: dict[int, str] = {}
    for n in bud["draws"]:
        t0, c0 = time.perf_counter(), time.process_time()
        v = validate_design(problem, "II", res.gains, draws=n, seed=SEED, n_flexible=N_FLEXIBLE,
                            n_elements=N_ELEMENTS, constraints=cons)
        val_t[n], val_cpu[n] = time.perf_counter() - t0, time.process_time() - c0
        verdicts[n] = v.verdict
    n_val = bud["draws"][-1]
    ns = np.array(list(val_t))
    measured_aim = AIM_DRAWS in val_t
    slope, icpt = (np.polyfit(ns, np.array(list(val_t.values())), 1) if ns.size >= 2
                   else (0.0, 0.0))
    if measured_aim:
        t_val_aim = val_t[AIM_DRAWS]
        how = "measured"
    elif slope > 0 and icpt >= 0:
        t_val_aim = float(icpt + slope * AIM_DRAWS)
        how = f"ESTIMATE, linear fit of the {', '.join(str(n) for n in ns)}-draw runs"
    else:
        t_val_aim = val_t[n_val] * AIM_DRAWS / n_val
        how = (f"ESTIMATE, scaled in proportion from {n_val} draws: an upper bound, fixed costs "
               "scale too")

    # --- report ----------------------------------------------------------------------------
    rate_so = n_batched / t_batched
    rate_base = 1.0 / per_run
    rate_lin = lin_batch.shape[0] / t_lin
    print("\n1. evaluations per second (20 s slew each)")
    print(f"   slewopt, tuner's batches ({per_gen} per generation, realistic loop): "
          f"{rate_so:7.3f} /s  ({n_batched} in {t_batched:.1f} s)")
    print(f"   slewopt, one design alone (the winner's re-flight):            "
          f"{1 / t_single:7.3f} /s  ({t_single:.1f} s)")
    print(f"   baseline solve_ivp, one at a time (simplified loop):           "
          f"{rate_base:7.3f} /s  ({base.runs} runs, {per_run:.1f} s each)")
    print(f"   ratio slewopt batched / baseline: {rate_so / rate_base:.2f}  (slewopt also "
          "resolves every stick-slip event the baseline omits)")
    print(f"   like for like, slewopt on the baseline's loop (no Coulomb friction, no "
          f"disturbance), batch of {lin_batch.shape[0]}: {rate_lin:.3f} /s, ratio "
          f"{rate_lin / rate_base:.1f}; max |theta difference| at the paper's gains "
          f"{math.degrees(agree):.1e} deg")

    print("\n2. time to a tuned design (settling s / overshoot deg / penalized objective)")
    print(f"   {'design':<33} {'gains':>13} {'sims':>4} {'seconds':>7}  "
          f"{'on its own search loop':>24}  {'re-flown, realistic loop':>24}")

    def cell(v) -> str:
        return (f"{v[0]:6.3f} / {math.degrees(v[1]):4.2f} / {v[2]:8.3f}" if v is not None
                else f"{'-':>24}")

    print(f"   {'paper (hand-tuned)':<33} {oz(PAPER_GAINS):>13} {'':>4} {'':>7}  "
          f"{cell(own['paper'])}  {cell(rows.get('paper'))}")
    print(f"   {'slewopt tune_gains (DE, seed 0)':<33} {oz(res.gains):>13} {res.evaluations:>4} "
          f"{t_tune:7.1f}  {cell(rows['slewopt'])}  {cell(rows['slewopt'])}")
    print(f"   {'baseline Nelder-Mead + solve_ivp':<33} {oz(g_nm):>13} {base.runs:>4} "
          f"{t_nm:7.1f}  {cell(own['baseline'])}  {cell(rows['baseline'])}")
    print(f"   ratio of seconds baseline / slewopt: {t_nm / t_tune:.2f}; seconds per simulation: "
          f"baseline {t_nm / base.runs:.2f}, slewopt {t_tune / res.evaluations:.2f}; CPU "
          f"seconds: baseline {cpu_nm:.1f}, slewopt {cpu_tune:.1f}")
    print(f"   budgets: DE popsize {bud['popsize']}, {bud['maxiter']} generation(s) after the "
          f"initial population ({per_gen} per batch: scipy's Sobol init rounds up to a power of "
          f"2), plus the winner re-flown; Nelder-Mead maxfev {bud['maxfev']} ({nm.nfev} calls, "
          f"{base.runs} flown)")
    print(f"   slewopt's winner: constraints "
          f"{'met' if res.constraints_met else 'NOT met: ' + ', '.join(res.binding)}; settling "
          f"{s_sel:.3f} s when selected (row {i_win} of its batch, its own disturbance draw), "
          f"{res.metrics['settling_time']:.3f} s re-flown alone")
    cli_sims = 2 * 16 * (15 + 1) + 1
    print(f"   the CLI's default budget (popsize 16, 15 generations, {cli_sims} simulations) "
          f"at the batched rate: about {cli_sims / rate_so + t_single:.0f} s (estimate)")

    print(f"\n3. time to a validated design ({n_val} Monte Carlo draws)")
    t_so_val = t_tune + val_t[n_val]
    t_base_val = t_nm + n_val * per_run
    for n in bud["draws"]:
        print(f"   slewopt validate_design, {n} draws: {val_t[n]:.1f} s (CPU {val_cpu[n]:.1f} s), "
              f"verdict: {verdicts[n]}")
    print(f"   slewopt tune + validate:  {t_so_val:7.1f} s (measured)")
    print(f"   baseline NM + {n_val} runs:   {t_base_val:7.1f} s (ESTIMATE: {n_val} x "
          f"{per_run:.1f} s per run, not run; rebuilding each draw's model not counted)")
    print(f"   ratio baseline / slewopt: {t_base_val / t_so_val:.2f}")

    total_aim = t_tune + t_val_aim
    print(f"\naim: tuned and validated law II design ({AIM_DRAWS} draws) in under a minute on "
          "2 cores")
    print(f"   this run: tune {t_tune:.1f} s ({res.evaluations} simulations, the budget above) + "
          f"validation of {AIM_DRAWS} draws {t_val_aim:.1f} s ({how}) = {total_aim:.1f} s: "
          f"{'MET' if total_aim < AIM_SECONDS else 'NOT MET'}")
    cli_total = cli_sims / rate_so + t_single + t_val_aim
    print(f"   with the CLI's default search budget ({cli_sims} simulations, estimated from the "
          f"batched rate): about {cli_total:.0f} s: "
          f"{'met' if cli_total < AIM_SECONDS else 'not met'} (estimate)")
    wall, cpu = time.perf_counter() - t_bench, time.process_time() - cpu_bench
    print(f"\nbenchmark wall time {wall:.0f} s, process CPU time {cpu:.0f} s; 1-min load average "
          f"{load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end (2 cores: above 1, "
          "other processes compete and every timing above is inflated)")


if __name__ == "__main__":
    main()
