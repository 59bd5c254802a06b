# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Tuning g1, g2 (and g3) inside the Lyapunov-stable region
#
# Law II's gains are searched by differential evolution inside the stable region of Eq 11
# (g1, g2 >= 0, g3 > -4), every generation flown as one batch of the realistic 75 Hz loop with
# common random numbers, under constraints on overshoot and settling time. The winner is then
# validated over Monte Carlo plant draws.

# %%
import os
from pathlib import Path

import numpy as np

from slewopt.design.plots import plot_search
from slewopt.design.sampled import sampled_loop_stability
from slewopt.design.search import Constraints, GainBox, TuningCase, tune_gains
from slewopt.design.validate import validate_design
from slewopt.loop.experiment import loop_config, make_reference, plant_problem
from slewopt.loop.laws import check_stable_region
from slewopt.loop.plant import FrictionPlant
from slewopt.model import build_model, truncate
from slewopt.problem import load_problem
from slewopt.problem.units import to_display

# SLEWOPT_NOTEBOOK_QUICK=1 (what the test suite sets) shrinks every setting to seconds.
QUICK = os.environ.get("SLEWOPT_NOTEBOOK_QUICK") == "1"
ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "problems").is_dir())
OUT = Path(os.environ.get("SLEWOPT_NOTEBOOK_OUT", "notebook_output"))
OUT.mkdir(parents=True, exist_ok=True)
PROBLEM = ROOT / "problems" / "tamu1991.toml"

problem = plant_problem(load_problem(PROBLEM))  # the realistic plant (hardware damping)
u, m, e = problem.units, problem.maneuver, problem.experiment
k = to_display(1.0, u.torque)
MODES, ELEMENTS = (3, 8) if QUICK else (6, 12)
modal = truncate(build_model(problem, ELEMENTS), MODES)
config = loop_config(problem, duration=12.0 if QUICK else 16.0)
case = TuningCase(FrictionPlant(modal, e.friction_coulomb, e.friction_viscous), config,
                  make_reference(problem, modal, "II", config), modal.rest_state(m.start),
                  m.start, m.final)

# %% [markdown]
# ## The stable region and the search

# %%
box = GainBox(g1=(0.0, 10 * m.torque_limit), g2=(0.0, 5 * m.torque_limit))
cons = Constraints(max_overshoot=np.radians(3.0), max_settling=8.0, min_stability_margin=1e-3)
res = tune_gains(case, box, objective="settling_time", constraints=cons, seed=0,
                 popsize=4 if QUICK else 16, maxiter=2 if QUICK else 30)
g = res.gains
check_stable_region(*g)  # raises if the winner left the region of Eq 11
stab = sampled_loop_stability(modal, g, config.sample_rate, config.sensors.rate)
print(f"winner: g1 = {g[0] * k:.1f} {u.torque}/rad, g2 = {g[1] * k:.1f} {u.torque}*s/rad, "
      f"settling {res.metrics['settling_time']:.2f} s, overshoot "
      f"{np.degrees(res.metrics['overshoot']):.2f} deg ({res.evaluations} simulations)")
print(f"sampled-loop spectral radius {stab.spectral_radius:.5f} "
      f"({'stable' if stab.stable else 'UNSTABLE'})")

# %% [markdown]
# ## The Pareto front: settling time against residual vibration

# %%
front = res.pareto("settling_time", "residual_energy")
t_s = res.evaluated_metrics["settling_time"][front]
vib = res.evaluated_metrics["residual_energy"][front] * k
for a, b in zip(t_s, vib, strict=True):
    print(f"  settling {a:6.2f} s   residual vibration {b:.3e} {u.torque}")

# %% [markdown]
# ## Monte Carlo validation over the problem's uncertainty

# %%
val = validate_design(problem, "II", g, draws=8 if QUICK else 200, seed=0, n_flexible=MODES,
                      n_elements=ELEMENTS, constraints=Constraints(max_overshoot=np.radians(3.0),
                                                                   max_settling=8.0),
                      duration=config.duration)
print(f"{val.draws} draws: p95 overshoot {np.degrees(val.percentile('overshoot', 95)):.2f} deg, "
      f"p95 settling {val.percentile('settling_time', 95):.2f} s; {val.verdict}")
plot_search(res, val, OUT / "tune.png", gain_scale=k, gain_unit=u.torque)
print("figure:", OUT / "tune.png")
