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
# `slewopt.tune` (the `slewopt tune` command) searches law II's gains by differential evolution
# inside the stable region of Eq 11 (g1, g2 >= 0, g3 > -4), every generation flown as one batch
# of the realistic 75 Hz loop (encoder, rate filter, gauges, stick-slip friction, disturbances)
# with common random numbers, under constraints on overshoot and settling time and the sampled
# loop's stability margin. The winner is then validated over fresh Monte Carlo plant draws of
# the problem's `[uncertainty]`, and `slewopt.validate` flies any design, the paper's included,
# over the same draws.
#
# Open it with `jupyter lab notebooks/tune_gains.py` (the `notebooks` extra).

# %%
# %matplotlib inline
import os
from pathlib import Path

import slewopt

# SLEWOPT_NOTEBOOK_QUICK=1 (what the test suite sets) shrinks every setting to seconds.
QUICK = os.environ.get("SLEWOPT_NOTEBOOK_QUICK") == "1"
ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "problems").is_dir())
problem = slewopt.load_problem(ROOT / "problems" / "tamu1991.toml")
SMALL = dict(modes=3, elements=8, draws=8) if QUICK else dict(modes=6, elements=12, draws=200)

# %% [markdown]
# ## The search
#
# The summary is what the command prints: the winner's gains in the problem's units, its
# nominal metrics, the sampled loop's spectral radius, and the validation over fresh draws.

# %%
design = slewopt.tune(problem, law="II", max_overshoot=3.0, max_settling=8.0,
                      popsize=4 if QUICK else 16, generations=2 if QUICK else 30, **SMALL)
print(design.summary())

# %% [markdown]
# ## The Pareto front and the validation
#
# Left: every candidate the search flew (settling time against residual vibration), the front
# and the winner. Right: the validation's histograms over the fresh plant draws.

# %%
fig = design.plot()
fig

# %% [markdown]
# ## The paper's gains over the same draws
#
# The experiment's design (g1 = 3000, g2 = 800 ozf*in per rad and rad/s; alpha = 0.2), flown
# over the same plant draws and checked against the same constraints.

# %%
paper = slewopt.validate(problem, "3000,800,0", law="II", max_overshoot=3.0, max_settling=8.0,
                         **SMALL)
print(paper.summary())
fig = paper.plot()
fig
