"""The minimum-time job for a rigid-body problem (``kind = "rigid-body"``): three-axis
reorientation, rest to rest (``slewopt mintime problems/betts_reorientation.toml``).

:func:`slewopt.min_time` hands a rigid-body problem here; the pipeline is
:func:`slewopt.ocp.rigid_body.solve_rigid_min_time`.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable

import numpy as np

from slewopt.jobs.checks import check_int
from slewopt.ocp.rigid_body import RigidBodySlew, solve_rigid_min_time
from slewopt.problem.load import load_problem
from slewopt.problem.spec import RigidBodyProblem
from slewopt.problem.units import to_display
from slewopt.results import JobResult

__all__ = ["MAX_RIGID_MESH", "RigidMinTime", "as_rigid_body", "rigid_min_time"]

MAX_RIGID_MESH = 2000
"""Most collocation intervals ``mesh`` may ask for a rigid-body problem."""


def as_rigid_body(problem: RigidBodyProblem | str | os.PathLike) -> RigidBodyProblem:
    """``problem`` itself, or the rigid-body problem file it names (else a one-line error)."""
    prob = load_problem(problem) if isinstance(problem, str | os.PathLike) else problem
    if not isinstance(prob, RigidBodyProblem):
        raise ValueError(f"problem = {getattr(prob, 'name', prob)!r}: not a rigid-body problem "
                         "(kind = 'rigid-body')")
    return prob


class RigidMinTime(JobResult):
    """A minimum-time rigid-body reorientation and its evidence (``slewopt.min_time`` on a
    rigid-body problem).

    ``live`` is the :class:`~slewopt.ocp.rigid_body.RigidMinTimeResult`; ``to_dict()`` holds
    the times [s], the switch times per axis [s], the verification numbers (rad, rad/s), every
    start and the distinct local optima; ``arrays`` hold the re-simulated ``t`` [s], ``x``
    (quaternion, scalar first, and body rates [rad/s]), ``u`` [N m], ``sigma`` (switching
    functions), and the arcs' ``durations`` [s] and ``signs``.
    """

    kind = "rigid_min_time"

    def summary(self) -> str:
        """The text ``slewopt mintime`` prints for a rigid-body problem."""
        d = self.data
        status = "verified" if d["verified"] else "NOT verified"
        axis = ", ".join(f"{a:.6g}" for a in d["axis"])
        lines = [f"{d['problem']}: minimum-time rigid-body reorientation, {d['angle_deg']:.6g} "
                 f"deg about [{axis}] (body axes), rest to rest: {status}",
                 f"  tf            {d['tf']:.10f} s  (switch-time refinement, RK4 error "
                 f"estimate {d['tf_error_estimate']:.1e} s; collocation {d['tf_collocation']:.6f}"
                 f" s on {d['mesh']} intervals)",
                 f"  eigenaxis     {d['tf_eigenaxis']:.10f} s  (bang-bang about the Euler "
                 f"axis; the optimum is {d['shorter_percent']:.3f} % shorter)"]
        for i, times in enumerate(d["switch_times"]):
            shown = ", ".join(f"{t:.9f}" for t in times) or "none"
            lines.append(f"  axis {i + 1} switches {len(times)}: {shown} s")
        lines.append(f"  re-simulated  terminal attitude error {d['terminal_angle_error']:.1e} "
                     f"rad, rate {d['terminal_rate_error']:.1e} rad/s, | |q| - 1 | "
                     f"{d['norm_error']:.1e} (DOP853, rtol 1e-12)")
        agree = ("every switching function has the torque's sign on every arc"
                 if d["sign_agreement"] else "a switching function has the WRONG sign")
        lines.append(f"  first order   {agree}; |sigma| at the switches "
                     f"{d['sigma_at_switches']:.1e} (relative), max |H| {d['hamiltonian']:.1e}")
        for c in d["candidates"]:
            if c["status"] == "ok":
                what = (f"collocation {c['tf_collocation']:.6f} s -> {c['tf']:.10f} s, "
                        f"switches {tuple(c['switches'])}")
            else:
                what = f"failed: {c['status']}"
            lines.append(f"  start {c['label']:<12s} {what}")
        optima = ", ".join(f"{t:.10f}" for t in d["local_optima"])
        lines.append(f"  local optima  {len(d['local_optima'])}: {optima} s")
        lines += [f"  reason: {r}" for r in d["reasons"]]
        lines.append(f"  solved in {d['solve_seconds']:.2f} s ({d['cpu_seconds']:.2f} s CPU)")
        return "\n".join(lines)

    def table(self) -> dict[str, np.ndarray]:
        """The re-simulated histories: time [s] and the three torques [N m]."""
        u = self.arrays["u"]
        return {"t": self.arrays["t"], "u1": u[:, 0], "u2": u[:, 1], "u3": u[:, 2]}

    def figure(self, file=None):
        """Torques, rates, quaternion and switching functions."""
        unit = self.data["units"]["torque_limit"]
        return self.live.plot(file, torque_unit=unit, torque_scale=to_display(1.0, unit))


def rigid_min_time(problem: RigidBodyProblem | str | os.PathLike, *, mesh: int | None = None,
                   starts: int | None = None, seed: int = 0,
                   progress: Callable[[str], None] | None = None) -> RigidMinTime:
    """Minimum-time rest-to-rest reorientation of a rigid-body problem.

    Parameters
    ----------
    problem : RigidBodyProblem or path
        The problem, or its TOML file.
    mesh : int, optional
        Collocation intervals, in [10, MAX_RIGID_MESH] (default 60).
    starts : int, optional
        Starting guesses, in [1, 50] (default 4): the eigenaxis rotation both ways round, then
        perturbed ones.
    seed : int
        Seed of the perturbed guesses.
    progress : callable, optional
        Called with a line per stage.

    Returns
    -------
    RigidMinTime
        The slew, ``verified`` or with the reasons it is not.
    """
    prob = as_rigid_body(problem)
    mesh = 60 if mesh is None else check_int(mesh, "--mesh", 10, MAX_RIGID_MESH)
    starts = 4 if starts is None else check_int(starts, "--starts", 1, 50)
    seed = check_int(seed, "--seed", 0)
    slew = RigidBodySlew(prob.inertia, prob.torque_limit, prob.start, prob.target)
    cpu = time.process_time()
    res = solve_rigid_min_time(slew, mesh=mesh, starts=starts, seed=seed, progress=progress)
    cpu = time.process_time() - cpu
    u = prob.units
    data = {
        "problem": prob.name, "angle_deg": math.degrees(slew.angle), "axis": slew.axis,
        "inertia": [[to_display(x, u.inertia) for x in row] for row in prob.inertia],
        "torque_limit": [to_display(x, u.torque) for x in prob.torque_limit],
        "tf": res.tf, "tf_collocation": res.tf_collocation,
        "tf_error_estimate": res.tf_error_estimate, "tf_eigenaxis": res.tf_eigenaxis,
        "shorter_percent": 100.0 * (1.0 - res.tf / res.tf_eigenaxis),
        "switch_times": [list(s) for s in res.switch_times],
        "terminal_angle_error": res.terminal_angle_error,
        "terminal_rate_error": res.terminal_rate_error, "norm_error": res.norm_error,
        "hamiltonian": res.hamiltonian, "sign_agreement": res.sign_agreement,
        "sigma_at_switches": res.sigma_at_switches, "verified": res.verified,
        "tolerance": res.tolerance, "reasons": list(res.reasons),
        "candidates": [{"label": c.label, "tf_collocation": c.tf_collocation, "tf": c.tf,
                        "switches": list(c.switches), "status": c.status}
                       for c in res.candidates],
        "local_optima": list(res.local_optima), "mesh": res.mesh, "starts": starts,
        "seed": seed, "refine_steps": res.refine_steps, "solve_seconds": res.solve_seconds,
        "cpu_seconds": cpu,
        "units": {"tf": "s", "tf_collocation": "s", "tf_error_estimate": "s",
                  "tf_eigenaxis": "s", "switch_times": "s", "terminal_angle_error": "rad",
                  "terminal_rate_error": "rad/s", "inertia": u.inertia,
                  "torque_limit": u.torque, "local_optima": "s"},
    }
    arrays = {"t": res.t, "x": res.x, "u": res.u, "sigma": res.sigma,
              "durations": res.durations, "signs": res.signs}
    return RigidMinTime(data, arrays, res)
