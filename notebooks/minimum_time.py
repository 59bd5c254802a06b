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
# The true minimum-time rest-to-rest slew under `|u| <= u_max` is bang-bang. slewopt solves a
# direct collocation of the free-final-time problem, reads the switching structure, refines the
# switch times by Newton's method on the exact terminal map and certifies the answer against
# Pontryagin's conditions. Here: solve it for a growing number of flexible modes, look at the
# switches, and fly each answer on a richer plant to compare the models.

# %%
import os
from pathlib import Path

from slewopt.model import build_model, truncate
from slewopt.ocp import solve_min_time
from slewopt.problem import load_problem
from slewopt.problem.units import to_display
from slewopt.references import TorqueShapedProfile
from slewopt.references.response import open_loop_response

# SLEWOPT_NOTEBOOK_QUICK=1 (what the test suite sets) shrinks every setting to seconds.
QUICK = os.environ.get("SLEWOPT_NOTEBOOK_QUICK") == "1"
ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "problems").is_dir())
OUT = Path(os.environ.get("SLEWOPT_NOTEBOOK_OUT", "notebook_output"))
OUT.mkdir(parents=True, exist_ok=True)
PROBLEM = ROOT / "problems" / "tamu1991.toml"

problem = load_problem(PROBLEM)
m = problem.maneuver
model = build_model(problem, 10 if QUICK else 20)
MODES = (1,) if QUICK else (1, 2, 3)

# %% [markdown]
# ## Solve and certify
#
# Each solve prints whether the Pontryagin certificate holds (switching function zero at every
# switch with the right sign in between, H = 0, the terminal state re-simulated by an
# independent integrator).

# %%
results = {}
for k in MODES:
    res = solve_min_time(truncate(model, k), m.start, m.angle, m.torque_limit)
    results[k] = res
    status = "certified optimal" if res.certified else f"NOT certified: {res.reasons}"
    print(f"{k} mode(s): tf = {res.tf:.9f} s ({status}), {len(res.switch_times)} switches, "
          f"terminal error {res.terminal_error:.1e}")
    if not res.certified:
        raise RuntimeError(f"not certified: {res.reasons}")

# %% [markdown]
# ## The switches
#
# The 2n + 1 switches cluster around mid-maneuver: a few tens of milliseconds of extra
# switching cancel the vibration of the modes kept.

# %%
for k, res in results.items():
    mid = res.tf / 2
    print(f"{k} mode(s): switches - tf/2 [ms]:",
          ", ".join(f"{1e3 * (s - mid):+.2f}" for s in res.switch_times))
    print(f"   {100 * (res.tf / res.tf_rigid - 1):.4f} % above the rigid bang-bang "
          f"time {res.tf_rigid:.6f} s")
tf_shaped = TorqueShapedProfile(m.angle, m.torque_limit, problem.structure.total_inertia,
                                m.alpha).tf
print(f"torque-shaped (alpha = {m.alpha:g}) on the same inertia: {tf_shaped:.4f} s")
results[MODES[-1]].plot(OUT / "minimum_time.png")

# %% [markdown]
# ## Compare the models
#
# A minimum-time slew is exact for the modes it was computed with. Flown open loop on a plant
# with more modes, it leaves the unmodeled ones ringing: the energy left at t_f tells how much.

# %%
plant = truncate(model, 6)
unit = problem.units.torque
print(f"residual energy at t_f on rigid + 6 modes [{unit}]:")
for k, res in results.items():
    r = open_loop_response(plant, res.profile())
    print(f"  minimum-time for {k} mode(s): {to_display(r.residual_energy, unit):.3e}")
shaped = TorqueShapedProfile(m.angle, m.torque_limit, problem.structure.total_inertia, m.alpha)
print(f"  torque-shaped alpha {m.alpha:g}:      "
      f"{to_display(open_loop_response(plant, shaped).residual_energy, unit):.3e}")
