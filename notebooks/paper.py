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
# # The paper, reproduced
#
# `slewopt paper --out DIR` (or `slewopt.paper.reproduce` as below) computes Figs 4-10 of
# Junkins, Rahman & Bang (1991) in the problem's units and a table of the paper's quantitative
# claims, each with the paper's value, slewopt's, the tolerance and a verdict derived from the
# numbers; where the paper is silent, the values slewopt assumed and where they are documented.

# %%
# %matplotlib inline
import dataclasses
import os
import tempfile
from pathlib import Path

from IPython.display import Image, display

import slewopt
from slewopt.paper import PaperConfig, claims_table, reproduce

# SLEWOPT_NOTEBOOK_QUICK=1 (what the test suite sets) shrinks every setting to seconds.
QUICK = os.environ.get("SLEWOPT_NOTEBOOK_QUICK") == "1"
ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "problems").is_dir())
OUT = Path(os.environ.get("SLEWOPT_NOTEBOOK_OUT") or tempfile.mkdtemp(prefix="slewopt-paper-"))
problem = slewopt.load_problem(ROOT / "problems" / "tamu1991.toml")
cfg = PaperConfig.quick_run()
if QUICK:  # seconds: a coarse grid, few modes, PNG only
    cfg = dataclasses.replace(cfg, grid=6, elements=8, loop_modes=3, surface_modes=3,
                              saturation_grid=2, three_d=False, formats=("png",))
result = reproduce(problem, OUT / "paper", cfg, progress=False)
print("written to", OUT / "paper")

# %% [markdown]
# ## The claims table

# %%
print(claims_table(result.claims))
for c in result.claims:
    if c.verdict != "reproduced":
        print(f"- {c.key}: {c.reason}")

# %% [markdown]
# ## What slewopt assumed where the paper is silent

# %%
for a in result.assumptions:
    print(f"- {a.what}: {a.value} ({a.where})")
print("files:", ", ".join(f.name for f in result.files))

# %% [markdown]
# ## The figures
#
# Fig 4 (the torque-shaped family), Figs 5-7 (the surfaces), Fig 8 (the disturbed simulations)
# and Figs 9-10 (the experiment's slews), as written to the output folder.

# %%
for f in sorted(result.files):
    if f.suffix == ".png" and f.stem in ("fig4", "fig5_7", "fig8", "fig9", "fig10"):
        print(f.name)
        display(Image(filename=str(f)))
