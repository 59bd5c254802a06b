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

__all__ = ["MAX_RIGID_MESH", "RIGID_LAWS", "SETTLING_BAND", "RigidMinTime", "RigidSimulation",
           "as_rigid_body", "rigid_min_time", "rigid_simulate"]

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


# --------------------------------------------------------------------------------------------
# closed loop: the attitude laws of Eqs 3-4 on a rigid-body problem

RIGID_LAWS = ("eq4", "quaternion")
"""Laws ``slewopt simulate`` flies on a rigid-body problem: Eq 4 (Rodrigues parameters) and the
Euler-parameter (quaternion) law of :class:`~slewopt.attitude.laws.QuaternionLaw`."""

SETTLING_BAND = 0.02
"""The attitude error counts as settled below this fraction of the initial error."""


class RigidSimulation(JobResult):
    """A closed-loop reorientation flown by Eq 4's law (or the quaternion law) on a rigid-body
    problem (``slewopt simulate PROBLEM --law eq4``).

    ``live`` is the :class:`~slewopt.attitude.simulation.AttitudeSimulation` of the attitude
    error ``target^* (x) beta`` (flown to the identity); ``arrays`` hold ``t`` [s], the error
    ``quaternion``, ``w`` [rad/s], ``u`` [N m], the Lyapunov function ``U`` and its rate.
    """

    kind = "rigid_simulation"

    def summary(self) -> str:
        """The text ``slewopt simulate`` prints for a rigid-body problem."""
        d = self.data
        unit = d["units"]["torque_limit"]
        settle = ("not within the run" if d["settling_time"] is None
                  else f"{d['settling_time']:.4f} s")
        over = [i + 1 for i, (p, m) in enumerate(zip(d["peak_torque"], d["torque_limit"],
                                                     strict=True)) if p > m]
        lines = [f"{d['problem']}: closed loop, {d['law_name']}, {d['angle_deg']:.6g} deg slew, "
                 f"{d['duration']:g} s",
                 f"  gains         A = {d['A']:.6g} {unit}, k = "
                 f"({', '.join(f'{k:.6g}' for k in d['k'])}) {unit}*s/rad",
                 f"  final error   {d['final_error_deg']:.3e} deg, max |w(tf)| "
                 f"{d['final_rate_deg_s']:.3e} deg/s",
                 f"  settling      {settle} (error below {100 * SETTLING_BAND:g} % of the "
                 "initial)",
                 f"  peak torque   ({', '.join(f'{p:.6g}' for p in d['peak_torque'])}) {unit} "
                 f"against the limits ({', '.join(f'{m:.6g}' for m in d['torque_limit'])})"
                 + (f": EXCEEDED on axis {', '.join(map(str, over))} (the law is unsaturated; "
                    "lower the gains)" if over else ""),
                 f"  Lyapunov      U non-increasing: {d['lyapunov_non_increasing']} (largest "
                 f"rise between samples {d['lyapunov_max_rise']:.1e}, relative); dU/dt = "
                 f"-k.w^2 to {d['lyapunov_rate_error']:.1e}"]
        return "\n".join(lines)

    def table(self) -> dict[str, np.ndarray]:
        """Time [s], torques [N m] and the Lyapunov function."""
        u = self.arrays["u"]
        return {"t": self.arrays["t"], "u1": u[:, 0], "u2": u[:, 1], "u3": u[:, 2],
                "U": self.arrays["U"]}

    def figure(self, file=None):
        """Attitude error, rates, torques and the Lyapunov function."""
        import matplotlib.pyplot as plt

        unit = self.data["units"]["torque_limit"]
        a = self.arrays
        fig, ax = plt.subplots(4, 1, figsize=(7, 9), sharex=True)
        ax[0].plot(a["t"], np.degrees(self.live.error_angle))
        ax[0].set_ylabel("error [deg]")
        for i in range(3):
            ax[1].plot(a["t"], np.degrees(a["w"][:, i]), label=f"w{i + 1}")
            ax[2].plot(a["t"], a["u"][:, i] * to_display(1.0, unit), label=f"u{i + 1}")
        ax[1].set_ylabel("rate [deg/s]")
        ax[2].set_ylabel(f"torque [{unit}]")
        ax[3].plot(a["t"], a["U"])
        ax[3].set_ylabel("U")
        ax[3].set_xlabel("t [s]")
        for x in ax:
            x.grid(alpha=0.3)
        ax[1].legend(fontsize=7)
        ax[2].legend(fontsize=7)
        fig.suptitle(f"{self.data['problem']}: {self.data['law_name']}")
        fig.tight_layout()
        if file is not None:
            fig.savefig(file)
        return fig


def _rigid_gains(prob: RigidBodyProblem, gains, g0: float) -> tuple[float, np.ndarray]:
    """``(A, k)`` in SI from ``"A,k"`` / ``"A,k1,k2,k3"`` in the problem's torque unit (k per
    rad/s), or the default: ``A`` such that the initial attitude torque (``A g0``, with ``g0``
    the law's restoring term per unit ``A`` at the start) is the smallest torque limit, and
    each axis's linearization ``I_i theta'' + k_i theta' + A theta / 2 = 0`` critically
    damped."""
    I = np.diag(prob.inertia)
    if gains is None:
        A = float(np.min(prob.torque_limit)) / g0
        return A, 2.0 * np.sqrt(I * A / 2.0)
    try:
        vals = [float(v) for v in (gains.split(",") if isinstance(gains, str) else gains)]
    except (TypeError, ValueError):
        vals = []
    if len(vals) not in (2, 4) or not all(math.isfinite(v) and v > 0 for v in vals):
        raise ValueError(f"--gains = {gains!r}: must be A,k or A,k1,k2,k3: positive finite "
                         f"numbers (A in {prob.units.torque}, k in {prob.units.torque}*s/rad)")
    k = 1.0 / to_display(1.0, prob.units.torque)
    ks = np.array(vals[1:] * (3 if len(vals) == 2 else 1)) * k
    return vals[0] * k, ks


def rigid_simulate(problem: RigidBodyProblem | str | os.PathLike, law: str = "eq4", *,
                   gains: str | list[float] | None = None,
                   duration: float | None = None) -> RigidSimulation:
    """Fly the reorientation with Eq 4's law (or the quaternion law) in closed loop.

    The law regulates the attitude error ``target^* (x) beta`` (whose kinematics are those of
    ``beta``) to the identity; it is the paper's unsaturated law, so the peak torques are
    reported against the problem's limits, not clipped.

    Parameters
    ----------
    problem : RigidBodyProblem or path
        A rigid-body problem in principal axes.
    law : str
        ``"eq4"`` (Rodrigues parameters; not from 180 deg, where they are infinite) or
        ``"quaternion"`` (shortest-path Euler-parameter law).
    gains : str or sequence of float, optional
        ``A,k`` or ``A,k1,k2,k3`` (A in the problem's torque unit, k in torque unit s/rad);
        default: ``A`` making the initial attitude torque the smallest torque limit, and
        ``k_i`` critically damping each axis's linearization.
    duration : float, optional
        Length of the run [s], > 0 (default: six periods ``2 pi / w_n`` of the slowest axis's
        linearization, at least ten eigenaxis bang-bang times).

    Returns
    -------
    RigidSimulation
    """
    from slewopt.attitude import (
        QuaternionLaw,
        RigidBody,
        RodriguesLaw,
        quaternion_to_rodrigues,
        simulate_attitude,
    )
    from slewopt.ocp.rigid_body import eigenaxis_time, quaternion_error

    prob = as_rigid_body(problem)
    if law not in RIGID_LAWS:
        raise ValueError(f"--law = {law!r}: a rigid-body problem flies one of "
                         f"{', '.join(RIGID_LAWS)}")
    if not prob.principal:
        raise ValueError(f"{prob.name}: body.inertia is not diagonal; the attitude laws are "
                         "simulated in principal axes only")
    slew = RigidBodySlew(prob.inertia, prob.torque_limit, prob.start, prob.target)
    t_eig = eigenaxis_time(slew)
    if duration is not None and not (isinstance(duration, int | float)
                                     and math.isfinite(duration) and duration > 0):
        raise ValueError(f"--duration = {duration!r}: must be a finite number > 0 [s]")
    t0 = np.array(prob.target)
    s = prob.start
    err0 = np.array([t0 @ s, t0[0] * s[1] - s[0] * t0[1] - (t0[2] * s[3] - t0[3] * s[2]),
                     t0[0] * s[2] - s[0] * t0[2] - (t0[3] * s[1] - t0[1] * s[3]),
                     t0[0] * s[3] - s[0] * t0[3] - (t0[1] * s[2] - t0[2] * s[1])])
    if law == "eq4":
        if abs(err0[0]) < 1e-9:
            raise ValueError(f"{prob.name}: the slew is 180 deg, where the Rodrigues parameters "
                             "of Eq 4 are infinite; fly --law quaternion")
        attitude0 = quaternion_to_rodrigues(err0)
        q2 = float(attitude0 @ attitude0)
        A, ks = _rigid_gains(prob, gains, math.sqrt(q2) * (1.0 + q2))
        ctrl: RodriguesLaw | QuaternionLaw = RodriguesLaw(A=A, k=tuple(ks))
        name = "Eq 4 (Rodrigues parameters)"
    else:
        attitude0 = err0
        A, ks = _rigid_gains(prob, gains, float(np.linalg.norm(err0[1:])))
        ctrl = QuaternionLaw(A=A, k=tuple(ks))
        name = "quaternion law (shortest path)"
    if duration is None:  # six periods of the slowest axis's linearization, >= 10 t_eig
        wn = math.sqrt(A / (2.0 * float(np.max(np.diag(prob.inertia)))))
        duration = max(10.0 * t_eig, 6.0 * 2.0 * math.pi / wn)
    sim = simulate_attitude(RigidBody(tuple(np.diag(prob.inertia))), ctrl, attitude0,
                            np.zeros(3), float(duration), n_points=2001)
    err = sim.error_angle
    band = SETTLING_BAND * err[0]
    outside = np.flatnonzero(err > band)
    settle = None if outside.size and outside[-1] == err.size - 1 else \
        float(sim.t[outside[-1] + 1]) if outside.size else 0.0
    U = sim.U
    rise = float(np.max(np.diff(U)) / U[0]) if U[0] > 0 else 0.0
    rate_err = float(np.max(np.abs(sim.dUdt - sim.dUdt_analytic)) /
                     max(float(np.max(np.abs(sim.dUdt_analytic))), 1e-300))
    unit = prob.units.torque
    data = {
        "problem": prob.name, "law": law, "law_name": name,
        "angle_deg": math.degrees(slew.angle), "duration": float(duration),
        "A": to_display(A, unit), "k": [to_display(k, unit) for k in ks],
        "final_error_deg": math.degrees(quaternion_error([1, 0, 0, 0], sim.quaternion[-1])),
        "final_rate_deg_s": math.degrees(float(np.max(np.abs(sim.w[-1])))),
        "settling_time": settle, "tf_eigenaxis": t_eig,
        "peak_torque": [to_display(float(np.max(np.abs(sim.u[:, i]))), unit) for i in range(3)],
        "torque_limit": [to_display(x, unit) for x in prob.torque_limit],
        "lyapunov_non_increasing": bool(rise <= 1e-9), "lyapunov_max_rise": max(rise, 0.0),
        "lyapunov_rate_error": rate_err,
        "units": {"A": unit, "k": f"{unit}*s/rad", "peak_torque": unit, "torque_limit": unit,
                  "settling_time": "s", "duration": "s", "tf_eigenaxis": "s"},
    }
    arrays = {"t": sim.t, "quaternion": sim.quaternion, "w": sim.w, "u": sim.u, "U": U,
              "dUdt": sim.dUdt}
    return RigidSimulation(data, arrays, sim)
