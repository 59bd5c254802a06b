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
# `slewopt.compare` (the `slewopt compare` command) designs every profile with the problem's
# design inertia and torque limit: rigid bang-bang, the paper's torque-shaped family (Eqs 12-16),
# versine, the ZV / ZVD / ZVDD / EI input shapers and the certified minimum-time slew; it applies
# each open loop to the flexible plant and evaluates the response exactly (matrix exponentials,
# no ODE integrator): maneuver time, residual energy, peak loads, the robustness band (plant
# frequency factors over which the residual energy stays small) and the design-inertia error.
#
# Open it with `jupyter lab notebooks/compare_profiles.py` (the `notebooks` extra).

# %%
# %matplotlib inline
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import slewopt

# SLEWOPT_NOTEBOOK_QUICK=1 (what the test suite sets) shrinks every setting to seconds.
QUICK = os.environ.get("SLEWOPT_NOTEBOOK_QUICK") == "1"
ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "problems").is_dir())
problem = slewopt.load_problem(ROOT / "problems" / "tamu1991.toml")
cmp = slewopt.compare(problem, modes=3 if QUICK else 10, elements=8 if QUICK else 20,
                      robustness_points=11 if QUICK else 201, mintime_modes=1 if QUICK else 2)

# %% [markdown]
# ## The table (in the problem's units)
#
# `summary()` is the table the command prints; `table()` (or `to_pandas()` with pandas) has the
# same numbers as columns.

# %%
print(cmp.summary())
rows = cmp.table()
bang = rows["name"].index("bang-bang")
best = int(np.argmin(rows["residual_energy"]))
ratio = rows["residual_energy"][bang] / rows["residual_energy"][best]
extra = 100 * rows["time_penalty"][best]
print(f"\n{rows['name'][best]} leaves {ratio:.3g} times less residual energy than bang-bang, "
      f"for {extra:.1f} % more time")

# %% [markdown]
# ## Torques, loads and robustness
#
# The robustness panel shows the residual energy as the plant's frequencies are off by a factor;
# the band is where it stays below the comparison's level (the dashed line).

# %%
fig = cmp.plot()
fig

# %% [markdown]
# ## Time against residual vibration
#
# Every profile's price in time (over the rigid bang-bang) against what it leaves ringing.

# %%
fig, ax = plt.subplots(figsize=(7.5, 4), layout="constrained")
unit = cmp.units["residual_energy"]
for i, name in enumerate(rows["name"]):
    x, y = 100 * rows["time_penalty"][i], rows["residual_energy"][i]
    ax.semilogy(x, y, "osD^vP*Xh"[i % 9], color=f"C{i % 10}", ms=8, alpha=0.85, label=name)
ax.set_xlabel("maneuver time over the rigid bang-bang [%]")
ax.set_ylabel(f"residual energy E(tf) [{unit}]")
ax.set_title("open loop on the flexible plant: time against what is left ringing", fontsize=10)
ax.grid(True, which="both", alpha=0.3)
ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
plt.show()
