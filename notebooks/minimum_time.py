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
# # Minimum-time slews of the paper's structure
#
# The true minimum-time rest-to-rest slew under `|u| <= u_max` is bang-bang. `slewopt.min_time`
# (the `slewopt mintime` command) finds its switches by a costate continuation over the number
# of flexible modes, refines them by Newton's method on the exact terminal map and certifies the
# answer against Pontryagin's conditions. Here: solve it for a growing number of modes, look at
# the switches, and fly each answer on a richer plant to compare the models.
#
# Open this notebook with `jupyter lab notebooks/minimum_time.py` (the `notebooks` extra:
# `pip install -e ".[notebooks]"`; jupytext opens the percent script as a notebook).

# %%
# %matplotlib inline
import os
from pathlib import Path

import matplotlib.pyplot as plt

import slewopt
from slewopt.model import build_model, truncate
from slewopt.problem.units import to_display
from slewopt.references import TorqueShapedProfile
from slewopt.references.response import open_loop_response

# SLEWOPT_NOTEBOOK_QUICK=1 (what the test suite sets) shrinks every setting to seconds.
QUICK = os.environ.get("SLEWOPT_NOTEBOOK_QUICK") == "1"
ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "problems").is_dir())
problem = slewopt.load_problem(ROOT / "problems" / "tamu1991.toml")
m = problem.maneuver
ELEMENTS = 10 if QUICK else 20
MODES = (1, 2) if QUICK else (1, 2, 3, 4, 6, 8, 10)

# %% [markdown]
# ## Solve and certify
#
# Each result's `summary()` is what the command prints: the certificate (switching function zero
# at every switch with the right sign in between, H = 0, the terminal state re-propagated by an
# independent method), the switch times and the time against the rigid bang-bang.

# %%
results = {k: slewopt.min_time(problem, modes=k, elements=ELEMENTS) for k in MODES}
for k, res in results.items():
    if not res.certified:
        raise RuntimeError(f"{k} modes not certified: {res.data['reasons']}")
print(results[MODES[-1]].summary())

# %% [markdown]
# ## Convergence in the number of modes
#
# The minimum time grows by less and less as modes are added; the switches number 2n + 1 for n
# flexible modes and cluster around mid-maneuver.

# %%
print(f"{'modes':>5}  {'tf [s]':>15}  {'+ over rigid':>12}  switches")
for k, res in results.items():
    d = res.data
    print(f"{k:5d}  {d['tf']:15.12f}  {100 * (d['tf'] / d['tf_rigid'] - 1):11.5f} %  "
          f"{len(d['switch_times'])}")
tf_shaped = results[MODES[-1]].data["tf_torque_shaped"]
print(f"torque-shaped (alpha = {m.alpha:g}) on the same inertia: {tf_shaped:.4f} s")

# %%
fig = results[MODES[-1]].plot()  # control and switches, switching function, angle, tip
fig

# %% [markdown]
# ## Compare the models
#
# A minimum-time slew is exact for the modes it was computed with. Flown open loop on a plant
# with more modes, it leaves the unmodeled ones ringing: the energy left at t_f tells how much.

# %%
plant = truncate(build_model(problem, ELEMENTS), 6 if QUICK else 12)
unit = problem.units.torque
energy = {}
for k, res in results.items():
    energy[k] = to_display(open_loop_response(plant, res.result.profile()).residual_energy, unit)
shaped = TorqueShapedProfile(m.angle, m.torque_limit, problem.structure.total_inertia, m.alpha)
e_shaped = to_display(open_loop_response(plant, shaped).residual_energy, unit)
print(f"residual energy at t_f on rigid + {plant.n_modes - 1} modes [{unit}]:")
for k, e in energy.items():
    print(f"  minimum-time for {k:2d} mode(s): {e:.3e}")
print(f"  torque-shaped alpha {m.alpha:g}:     {e_shaped:.3e}")

fig, ax = plt.subplots(figsize=(5.5, 3.5), layout="constrained")
ax.semilogy(list(energy), list(energy.values()), "o-", label="minimum time for n modes")
ax.axhline(e_shaped, color="C1", ls="--", label=f"torque-shaped, alpha = {m.alpha:g}")
ax.set_xticks(list(energy))
ax.set_xlabel("flexible modes n the slew is computed with")
ax.set_ylabel(f"residual energy on {plant.n_modes - 1} modes [{unit}]")
ax.grid(True, which="both", alpha=0.3)
ax.legend()
plt.show()
