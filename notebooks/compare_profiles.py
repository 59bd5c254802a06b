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
# # Bang-bang against shaped torque
#
# Every profile is designed with the problem's design inertia and torque limit, applied open
# loop to the flexible plant and evaluated exactly (matrix exponentials, no ODE integrator):
# the table of maneuver time, residual energy and peak loads, the robustness band (plant
# frequency factors over which the residual energy stays small), and the figures.

# %%
import os
from pathlib import Path

import numpy as np

from slewopt.model import build_model, truncate
from slewopt.problem import load_problem
from slewopt.problem.units import to_display
from slewopt.references.catalog import design_inertia_sweep, standard_profiles
from slewopt.references.compare import compare_profiles

# SLEWOPT_NOTEBOOK_QUICK=1 (what the test suite sets) shrinks every setting to seconds.
QUICK = os.environ.get("SLEWOPT_NOTEBOOK_QUICK") == "1"
ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "problems").is_dir())
OUT = Path(os.environ.get("SLEWOPT_NOTEBOOK_OUT", "notebook_output"))
OUT.mkdir(parents=True, exist_ok=True)
PROBLEM = ROOT / "problems" / "tamu1991.toml"

problem = load_problem(PROBLEM)
u = problem.units
modal = truncate(build_model(problem, 8 if QUICK else 20), 3 if QUICK else 10)
profiles = standard_profiles(problem, modal)
factors = np.linspace(0.5, 1.5, 11 if QUICK else 201)  # plant frequency factors of the band
cmp = compare_profiles(modal, profiles, reference_tf=profiles[0].tf, factors=factors)

# %% [markdown]
# ## The table (in the problem's units)

# %%
print(f"{'profile':>16}  {'tf [s]':>7}  {'+t %':>5}  {'E(tf) [' + u.torque + ']':>16}  "
      f"{'|M0| [' + u.torque + ']':>14}  band")
for row in cmp.metrics:
    lo, hi = row.robustness.band
    band = "none" if np.isnan(lo) else f"{lo:.3f}-{hi:.3f}"
    print(f"{row.name:>16}  {row.tf:7.4f}  {100 * row.time_penalty:5.1f}  "
          f"{to_display(row.residual_energy, u.torque):16.3e}  "
          f"{to_display(row.peak_root_moment, u.torque):14.2f}  {band}")
best = min(cmp.metrics, key=lambda r: r.residual_energy)
bang = cmp.metrics[0]
print(f"\n{best.name} leaves {bang.residual_energy / best.residual_energy:.3g} times less "
      f"residual energy than bang-bang, for {100 * best.time_penalty:.1f} % more time")
if not best.residual_energy < bang.residual_energy:
    raise RuntimeError("no profile beats bang-bang's residual energy")

# %% [markdown]
# ## The robustness band and the design-inertia error
#
# The band is where E(t_f) stays below the comparison's level as the plant's frequencies are
# off by a factor; the sweep redesigns every profile with a wrong inertia.

# %%
sweep = design_inertia_sweep(problem, modal, np.linspace(0.9, 1.1, 3 if QUICK else 21))
cmp.plot(OUT / "compare_profiles.png", sweep=sweep, angle_unit=u.angle,
         angle_scale=to_display(1.0, u.angle))
print("figure:", OUT / "compare_profiles.png")
