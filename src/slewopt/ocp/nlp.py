"""The collocation NLP shared by every transcription strategy.

The :class:`Transcription` base builds the scaled NLP from a strategy's layout, solves it with
IPOPT, recovers the costate estimates and estimates the local error of each interval; its result
is a :class:`CollocationSolution`. The method is described in :mod:`slewopt.ocp.transcription`,
the strategies are in :mod:`slewopt.ocp.collocation`.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import casadi as ca
import numpy as np
import scipy.sparse as sps

from slewopt.ocp.mesh import (
    MeshLayout,
    all_taus,
    as_mesh,
    control_free,
    ctrl_of_state_point,
    fpoint_of_point,
    lagrange_matrix,
    node_points,
)
from slewopt.ocp.problem import MinTimeOCP, OCPSolveError
from slewopt.ocp.system import LinearSystem, initial_guess, linear_system, omega_max

__all__ = ["CollocationSolution", "SolveStats", "Transcription"]

_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

HEARTBEAT_SECONDS = 15.0
"""Seconds between the progress lines of a running IPOPT solve (``progress`` given)."""


class _Heartbeat(ca.Callback):
    """IPOPT's iteration callback: it records the iteration and ``tf`` (for the progress lines
    of :meth:`state`) and stops IPOPT (status ``User_Requested_Stop``) at the first iteration
    after ``budget`` seconds have passed since ``t0`` (the start of the NLP's construction)."""

    def __init__(self, nx: int, ng: int, tf_scale: float, say: Callable[[str], None],
                 budget: float, label: str, t0: float) -> None:
        ca.Callback.__init__(self)
        self.nx, self.ng, self.tf_scale, self.say = nx, ng, tf_scale, say
        self.budget, self.label = budget, label
        self.iterations = 0
        self.tf = math.nan
        self.stopped = False
        self.t0 = t0
        self.construct("heartbeat", {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        self.iterations += 1
        self.tf = float(arg[0][-1]) * self.tf_scale
        if time.perf_counter() - self.t0 > self.budget:
            self.stopped = True
            return [1]
        return [0]

    def state(self) -> str:
        """How far IPOPT has got (a progress line)."""
        now = time.perf_counter()
        tf = f", tf = {self.tf:.9g} s" if self.iterations else ""
        return (f"{self.label}: IPOPT at iteration {self.iterations}{tf}, "
                f"{now - self.t0:.0f} s of the {self.budget:.0f} s budget"
                + (" (over it: it stops at the end of this iteration)"
                   if now - self.t0 > self.budget else ""))


@contextlib.contextmanager
def _ticking(say: Callable[[str], None] | None, state: list[Callable[[], str]]):
    """A thread that calls ``say(state[0]())`` every :data:`HEARTBEAT_SECONDS` inside the block
    (the NLP's construction, then IPOPT's run: CasADi releases the GIL while IPOPT runs, so the
    lines come also inside a long iteration). Nothing without ``say``."""
    if say is None:
        yield
        return
    done = threading.Event()

    def run() -> None:
        while not done.wait(HEARTBEAT_SECONDS):
            say(state[0]())

    th = threading.Thread(target=run, daemon=True, name="ipopt-heartbeat")
    th.start()
    try:
        yield
    finally:
        done.set()


# --------------------------------------------------------------------------------------------
# Solution


@dataclass(frozen=True)
class SolveStats:
    """Solver statistics.

    Attributes
    ----------
    iterations : int
        IPOPT iterations.
    status : str
        IPOPT return status.
    solve_seconds : float
        Wall time of the IPOPT solve.
    build_seconds : float
        Wall time to build the NLP.
    n_variables, n_constraints : int
        NLP size.
    max_violation : float
        Largest scaled constraint violation at the solution.
    """

    iterations: int
    status: str
    solve_seconds: float
    build_seconds: float
    n_variables: int
    n_constraints: int
    max_violation: float


@dataclass(frozen=True, eq=False)
class CollocationSolution:
    """A converged transcription of a :class:`MinTimeOCP`.

    Attributes
    ----------
    tf : float
        Minimum time found.
    t : ndarray, shape (n_points,)
        Times of the points where the state is known (mesh nodes, plus midpoints or collocation
        points), ascending.
    x : ndarray, shape (n_points, n_states)
        Nominal plant states there.
    u : ndarray, shape (n_points,)
        Control (torque) there. Radau has no control at ``t = 0``: the value of the first
        collocation point is repeated.
    costate : ndarray, shape (n_points, n_aug)
        Costate estimates (:mod:`slewopt.ocp.transcription` docstring) of the augmented
        state ``states``.
    mesh : ndarray, shape (n_intervals + 1,)
        Mesh nodes as fractions of ``tf``.
    transcription : str
        Name of the transcription.
    stats : SolveStats
        Solver statistics.
    success : bool
        True when IPOPT met its tight tolerance (``Solve_Succeeded``); False when it stopped at
        the acceptable level (the solution still satisfies the constraints to 1e-6).
    states : ndarray, shape (n_points, n_aug)
        Augmented state: the nominal plant, then each robust model, then ``u`` when rate-limited.
    control : ndarray, shape (n_points,)
        The NLP control at the points: ``u``, or ``v = du/dt`` when rate-limited.
    switching : ndarray, shape (n_points,)
        ``dH/dcontrol = lambda^T dF/dcontrol``; the optimal control is ``-bound sign(switching)``
        where it is not zero (``lambda^T B`` for a linear plant without rate limit).
    x_robust : tuple of ndarray
        States of the robust models at the points.
    """

    tf: float
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    costate: np.ndarray
    mesh: np.ndarray
    transcription: str
    stats: SolveStats
    success: bool
    states: np.ndarray
    control: np.ndarray
    switching: np.ndarray
    x_robust: tuple[np.ndarray, ...] = ()

    @property
    def n_intervals(self) -> int:
        """Number of mesh intervals."""
        return self.mesh.size - 1

    @property
    def tau(self) -> np.ndarray:
        """Point times as fractions of ``tf``."""
        return self.t / self.tf

    def output(self, ocp: MinTimeOCP, name: str) -> np.ndarray:
        """Named plant output ``y(t)`` at the points (nominal plant)."""
        plant = ocp.plant
        if plant.outputs is None:
            raise ValueError("the plant has no named outputs")
        if name not in plant.output_names:
            raise KeyError(f"no output {name!r}; outputs are: {', '.join(plant.output_names)}")
        j = plant.output_names.index(name)
        f = plant.outputs.map(self.t.size)
        return np.array(f(self.x.T, self.u[None, :]), dtype=float)[j]


def _guess_from_solution(
    sol: CollocationSolution, system: LinearSystem
) -> tuple[float, Callable[[np.ndarray], np.ndarray], Callable[[np.ndarray], np.ndarray]]:
    if sol.states.shape[1] != system.nx:
        raise ValueError("guess: the solution is of a different problem (state size)")
    tau = sol.tau

    def X_of_tau(tq: np.ndarray) -> np.ndarray:
        return np.array([np.interp(tq, tau, sol.states[:, i]) for i in range(system.nx)])

    def w_of_tau(tq: np.ndarray) -> np.ndarray:
        return np.interp(tq, tau, sol.control)

    return sol.tf, X_of_tau, w_of_tau


# --------------------------------------------------------------------------------------------
# The transcription base


@dataclass(frozen=True, kw_only=True)
class Transcription(ABC):
    """Common interface and NLP machinery of the transcriptions.

    Parameters
    ----------
    max_iter : int
        IPOPT iteration limit.
    tol : float
        IPOPT tolerance (on the scaled NLP).
    acceptable_tol : float
        IPOPT's acceptable tolerance (a solve stopping there is accepted, ``success=False``).
    feasibility_tol : float
        Largest scaled constraint violation accepted at a returned solution.
    regularization : float
        Weight of ``sum (w_{q+1} - w_q)^2`` on the scaled control (0: pure minimum time).
    tf_guess : float or None
        Overrides the rigid bang-bang guess of ``tf``.
    ipopt_options : mapping
        Extra IPOPT options (override the defaults).
    """

    max_iter: int = 3000
    tol: float = 1e-10
    acceptable_tol: float = 1e-7
    feasibility_tol: float = 1e-6
    regularization: float = 0.0
    tf_guess: float | None = None
    ipopt_options: Mapping[str, Any] = field(default_factory=dict)

    name: ClassVar[str] = "transcription"

    @abstractmethod
    def _layout(self, mesh: np.ndarray) -> MeshLayout:
        """Layout of the unknowns on ``mesh``."""

    # ---- public API -------------------------------------------------------------------------

    def transcribe(
        self,
        ocp: MinTimeOCP,
        mesh: int | Sequence[float] | np.ndarray,
        guess: CollocationSolution | None = None,
        *,
        progress: Callable[[str], None] | None = None,
        time_budget: float | None = None,
    ) -> CollocationSolution:
        """Transcribe ``ocp`` on ``mesh`` and solve it with IPOPT.

        Parameters
        ----------
        ocp : MinTimeOCP
            The problem.
        mesh : int or array_like
            Number of uniform intervals, or the nodes as increasing fractions of ``tf`` from 0
            to 1.
        guess : CollocationSolution, optional
            A solution of the same problem (any mesh, any transcription) to start from; the
            rigid bang-bang maneuver otherwise.
        progress : callable, optional
            Receives a line every :data:`HEARTBEAT_SECONDS` while IPOPT runs (iteration,
            current ``tf``, time used).
        time_budget : float, optional
            Wall seconds the construction and IPOPT may take; IPOPT is stopped at its first
            iteration past the budget and the solve fails with a message that says so
            (:class:`OCPSolveError` status ``"Time_Budget_Exceeded"``).

        Returns
        -------
        CollocationSolution

        Raises
        ------
        OCPSolveError
            When the bounds are provably contradictory or IPOPT fails or is stopped at the
            time budget.
        """
        t_build = time.perf_counter()
        state = [lambda: f"{self.name} collocation: building the NLP, "
                         f"{time.perf_counter() - t_build:.0f} s"]
        with _ticking(progress, state):
            return self._transcribe(ocp, mesh, guess, progress, time_budget, state, t_build)

    def _transcribe(self, ocp, mesh, guess, progress, time_budget, state, t_build):
        """:meth:`transcribe`'s body (``state[0]``: what the progress thread says)."""
        _check_bounds(ocp)
        mesh = as_mesh(mesh)
        system = linear_system(ocp)
        lay = self._layout(mesh)
        if guess is not None:
            tf0, X_of_tau, w_of_tau = _guess_from_solution(guess, system)
            tf0 = min(max(tf0, ocp.tf_min), ocp.tf_max)
        else:
            tf0, X_of_tau, w_of_tau = initial_guess(ocp, system, self.tf_guess)
        nx, P, Q = system.nx, lay.tau_x.size, lay.tau_u.size
        Xg = X_of_tau(lay.tau_x)
        wg = np.clip(w_of_tau(lay.tau_u), -system.w_bound, system.w_bound)
        S = _state_scales(Xg, system)
        Sw, Ts = system.w_bound, tf0

        V = ca.SX.sym("V", nx * P + Q + 1)
        Xt = ca.reshape(V[: nx * P], nx, P)
        X = ca.diag(ca.DM(S)) @ Xt
        W = Sw * V[nx * P: nx * P + Q].T
        tf = Ts * V[-1]
        Fm, Xall, Wall = _derivatives(system, lay, X, W, tf)
        invS = ca.DM(1.0 / S)
        defect = ca.diag(invS) @ (X @ _sp(lay.Mx) - tf * (Fm @ _sp(lay.Mf)))
        g_parts: list[tuple[str, ca.SX, np.ndarray, np.ndarray]] = []
        m = lay.Mx.shape[1]
        g_parts.append(("dynamics defects", ca.vec(defect), np.zeros(nx * m), np.zeros(nx * m)))
        first, last = int(lay.nodes[0]), int(lay.nodes[-1])
        g_parts.append(("terminal state", (X[:, last] - system.Xf) * invS, np.zeros(nx),
                        np.zeros(nx)))
        if system.G is not None:
            free = control_free(lay)
            keep = [i for i in range(Xall.size2()) if i not in free]
            Gm = system.G.map(len(keep))(Xall[:, keep], Wall[:, keep])
            for j, grp in enumerate(system.path_groups):
                g_parts.append((grp, Gm[j, :].T, -np.ones(len(keep)), np.ones(len(keep))))
        g = ca.vertcat(*(p[1] for p in g_parts))
        lbg = np.concatenate([p[2] for p in g_parts])
        ubg = np.concatenate([p[3] for p in g_parts])
        J = V[-1]
        if self.regularization > 0 and Q > 1:
            wt = V[nx * P: nx * P + Q]
            J = J + self.regularization * ca.sumsqr(wt[1:] - wt[:-1])
        lbx = np.concatenate([np.tile(system.lbX / S, P), -np.ones(Q),
                              [ocp.tf_min / Ts]])
        ubx = np.concatenate([np.tile(system.ubX / S, P), np.ones(Q),
                              [ocp.tf_max / Ts if math.isfinite(ocp.tf_max) else np.inf]])
        # the initial state is given: fixed variables (IPOPT makes them parameters)
        lbx[first * nx:(first + 1) * nx] = ubx[first * nx:(first + 1) * nx] = system.X0 / S
        v0 = np.concatenate([(Xg / S[:, None]).T.ravel(), wg / Sw, [tf0 / Ts]])
        v0 = np.clip(v0, lbx, ubx)
        opts = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.tol": self.tol,
            "ipopt.acceptable_tol": self.acceptable_tol,
            "ipopt.acceptable_constr_viol_tol": self.feasibility_tol * 1e-2,
            "ipopt.max_iter": int(self.max_iter),
            "ipopt.mu_strategy": "adaptive",
        }
        opts.update({(k if k.startswith("ipopt.") or k in ("print_time",) else f"ipopt.{k}"): v
                     for k, v in self.ipopt_options.items()})
        beat = None
        if progress is not None or time_budget is not None:
            beat = _Heartbeat(V.numel(), g.numel(), Ts, progress or (lambda _msg: None),
                              math.inf if time_budget is None else float(time_budget),
                              f"{self.name} collocation", t_build)
            opts["iteration_callback"] = beat
            if time_budget is not None:  # IPOPT's own clock as well (checked where it can)
                opts["ipopt.max_wall_time"] = max(
                    1e-3, float(time_budget) - (time.perf_counter() - t_build))
        solver = ca.nlpsol("ocp", "ipopt", {"x": V, "f": J, "g": g}, opts)
        build_s = time.perf_counter() - t_build
        if progress is not None:
            progress(f"{self.name} collocation: NLP of {V.numel()} variables and {g.numel()} "
                     f"constraints built in {build_s:.1f} s; IPOPT running")
        t0 = time.perf_counter()
        if beat is not None:
            state[0] = beat.state
        res = solver(x0=v0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)  # transcribe's thread ticks
        solve_s = time.perf_counter() - t0
        st = solver.stats()
        status = str(st.get("return_status", "unknown"))
        if beat is not None and (beat.stopped or status == "Maximum_WallTime_Exceeded"):
            raise OCPSolveError(
                f"{self.name} transcription ({mesh.size - 1} intervals) stopped at its time "
                f"budget of {beat.budget:.0f} s after {beat.iterations} IPOPT iterations "
                f"(tf = {beat.tf:.9g} s, not converged)", status="Time_Budget_Exceeded")
        iters = int(st.get("iter_count", -1))
        gv = np.array(res["g"], dtype=float).ravel()
        viol = np.maximum(np.maximum(lbg - gv, gv - ubg), 0.0)
        viol[~np.isfinite(gv)] = np.inf
        vx = np.array(res["x"], dtype=float).ravel()
        violations: dict[str, float] = {}
        a = 0
        for name, expr, _, _ in g_parts:
            nrow = expr.size1()
            violations[name] = max(violations.get(name, 0.0),
                                   float(np.max(viol[a:a + nrow], initial=0.0)))
            a += nrow
        max_viol = max(violations.values(), default=0.0)
        tf_val = float(vx[-1] * Ts)
        if status not in _SUCCESS or max_viol > self.feasibility_tol or not np.isfinite(tf_val):
            raise _failure(status, violations, tf_val, ocp, self.name, mesh.size - 1,
                           self.feasibility_tol)
        lam = np.array(res["lam_g"], dtype=float).ravel()
        stats = SolveStats(iters, status, solve_s, build_s, V.numel(), g.numel(), max_viol)
        return self._assemble(ocp, system, lay, mesh, vx, lam, S, Sw, Ts, stats,
                              status == "Solve_Succeeded")

    def interval_errors(self, ocp: MinTimeOCP, solution: CollocationSolution) -> np.ndarray:
        """Scaled local error of each interval of ``solution`` (:mod:`~slewopt.ocp.transcription`).

        Returns
        -------
        ndarray, shape (n_intervals,)
            ``max_i |x_i(t_{k+1}) - X_{k+1,i}| / s_i`` with ``x`` the plant integrated over the
            interval from the collocated ``X_k`` with the transcription's control interpolant
            and ``s_i`` the magnitude of state ``i`` over the maneuver.
        """
        system = linear_system(ocp)
        lay = self._layout(solution.mesh)
        if not self.matches(solution):
            raise ValueError(f"interval_errors: the solution is not a {self.name} solution of "
                             "this layout; transcribe it again with guess=solution")
        if solution.states.shape[1] != system.nx:
            raise ValueError("interval_errors: the solution is of a different problem")
        return _interval_errors(system, lay, solution)

    def matches(self, solution: CollocationSolution) -> bool:
        """Whether ``solution`` has this transcription's points on its mesh."""
        if solution.transcription != self.name:
            return False
        tau = np.sort(all_taus(self._layout(solution.mesh)))
        return tau.size == solution.t.size and bool(np.allclose(tau, solution.tau, atol=1e-12))

    # ---- assembly ---------------------------------------------------------------------------

    def _assemble(self, ocp: MinTimeOCP, system: LinearSystem, lay: MeshLayout, mesh: np.ndarray,
                  vx: np.ndarray, lam: np.ndarray, S: np.ndarray, Sw: float, Ts: float,
                  stats: SolveStats, success: bool) -> CollocationSolution:
        nx, P, Q = system.nx, lay.tau_x.size, lay.tau_u.size
        X = (vx[: nx * P].reshape(P, nx) * S).T
        W = vx[nx * P: nx * P + Q] * Sw
        tf = float(vx[-1] * Ts)
        m = lay.Mx.shape[1]
        nu = (lam[: nx * m].reshape(m, nx) * (Ts / S)).T  # (nx, m), unscaled, objective tf
        # states and controls at every output point, Jacobians there
        _, Xall, Wall = _derivatives(system, lay, ca.DM(X), ca.DM(W[None, :]), tf)
        Xall, Wall = np.array(Xall, dtype=float), np.array(Wall, dtype=float).ravel()
        npts = Xall.shape[1]
        Xs, ws = ca.SX.sym("X", nx), ca.SX.sym("w")
        Fx = system.F(Xs, ws)
        jac = ca.Function("jacobians", [Xs, ws], [ca.jacobian(Fx, Xs), ca.jacobian(Fx, ws)])
        Gsum = np.asarray(lay.Mf @ nu.T).T  # (nx, Pf): sum_c beta_{c,p} nu_c
        if lay.Hf is not None:
            # compressed HS: f at nodes also moves the computed midpoints
            n_nodes = lay.Hf.shape[0]
            Hf = sps.csc_matrix(lay.Hf)
            for q in range(Hf.shape[1]):
                Aq = np.array(jac(Xall[:, n_nodes + q], Wall[n_nodes + q])[0], dtype=float)
                back = tf * (Aq.T @ Gsum[:, n_nodes + q])
                col = Hf[:, [q]]
                Gsum[:, col.indices] += np.outer(back, col.data)
        lam_f = -Gsum / lay.weights[None, :]
        # points without a derivative (Radau's initial point): from the stationarity of the
        # Lagrangian in X_p, lambda_p = -nu_p = (nu Mx^T)_p, nu_p the multiplier of X_p = given
        lam_x = np.asarray(lay.Mx @ nu.T).T
        costate = np.zeros((nx, npts))
        fpoint = fpoint_of_point(lay, npts)
        for p in range(npts):
            costate[:, p] = lam_f[:, fpoint[p]] if fpoint[p] >= 0 else lam_x[:, p]
        Bs = np.array(jac.map(npts)(Xall, Wall[None, :])[1], dtype=float)  # (nx, npts)
        switching = np.sum(costate * Bs, axis=0)
        tau_all = all_taus(lay)
        order = np.argsort(tau_all, kind="stable")
        t = tau_all[order] * tf
        states = Xall[:, order].T
        control = Wall[order]
        costate = costate[:, order].T
        switching = switching[order]
        n = system.n_plant
        u = states[:, system.u_index] if system.rate else control
        x_rob = tuple(states[:, sl] for label, sl in system.blocks if label.startswith("robust"))
        for arr in (t, states, control, costate, switching, u, mesh):
            arr.setflags(write=False)
        return CollocationSolution(
            tf=tf, t=t, x=states[:, :n], u=u, costate=costate, mesh=mesh,
            transcription=self.name, stats=stats, success=success, states=states,
            control=control, switching=switching, x_robust=x_rob,
        )


def _sp(M: np.ndarray | sps.spmatrix) -> ca.DM:
    """A CasADi sparse matrix from a NumPy or SciPy one."""
    C = sps.csc_matrix(M)
    C.eliminate_zeros()
    C.sort_indices()
    sp = ca.Sparsity(C.shape[0], C.shape[1], C.indptr.tolist(), C.indices.tolist())
    return ca.DM(sp, C.data)


def _state_scales(Xg: np.ndarray, system: LinearSystem) -> np.ndarray:
    mag = np.max(np.abs(np.column_stack([Xg, system.X0, system.Xf])), axis=1)
    if system.rate:
        mag[-1] = system.ubX[-1]
    floor = 1e-6 * max(float(np.max(mag)), 1e-12)
    return np.maximum(mag, floor)


def _derivatives(system: LinearSystem, lay: MeshLayout, X: Any, W: Any,
                 tf: Any) -> tuple[Any, Any, Any]:
    """Derivatives at the f-points, and all output points' states and controls (variable
    order: state points, then computed midpoints)."""
    Xf_ = X[:, list(lay.fx)]
    Wf_ = W[:, list(lay.fu)]
    Fm = system.F.map(len(lay.fx))(Xf_, Wf_)
    Wp = W[:, list(ctrl_of_state_point(lay))]
    if lay.Hx is None:
        return Fm, X, Wp
    n_nodes = lay.Hf.shape[0]
    Xm = X @ _sp(lay.Hx) + tf * (Fm[:, :n_nodes] @ _sp(lay.Hf))
    Wm = W[:, list(lay.hu)]
    Fmid = system.F.map(lay.Hx.shape[1])(Xm, Wm)
    return ca.horzcat(Fm, Fmid), ca.horzcat(X, Xm), ca.horzcat(Wp, Wm)


def _check_bounds(ocp: MinTimeOCP) -> None:
    lbs = ocp.time_lower_bounds()
    for name, lb in lbs.items():
        if lb > ocp.tf_max * (1 + 1e-9):
            if math.isinf(lb):
                msg = (f"{name} is below the output's value at the initial or final rest state: "
                       "no maneuver can meet it")
            else:
                msg = (f"tf_max = {ocp.tf_max:.6g} s is below the minimum time {lb:.6g} s that "
                       f"the {name} alone requires: the bounds are contradictory")
            raise OCPSolveError(msg, status=None, group=name)


def _failure(status: str, violations: Mapping[str, float], tf: float, ocp: MinTimeOCP,
             name: str, n_int: int, feas_tol: float) -> OCPSolveError:
    ranked = sorted(violations.items(), key=lambda kv: -kv[1])
    worst = ranked[0][0] if ranked and ranked[0][1] > 0 else None
    parts = [f"{name} transcription ({n_int} intervals) failed: IPOPT status {status}"]
    if worst is not None:
        parts.append(f"most violated constraint group: {worst} (scaled violation "
                     f"{ranked[0][1]:.3g})")
        others = ", ".join(f"{k} {v:.2g}" for k, v in ranked[1:] if v > feas_tol)
        if others:
            parts.append(f"also violated: {others}")
    if math.isfinite(ocp.tf_max) and np.isfinite(tf) and tf >= ocp.tf_max * (1 - 1e-6):
        parts.append(f"tf = {tf:.6g} s is at its upper bound tf_max = {ocp.tf_max:.6g} s "
                     "(tf_max is probably below the minimum time)")
    if "Infeasible" in status:
        parts.append("the problem appears infeasible")
    return OCPSolveError("; ".join(parts), status=status, group=worst, violations=violations)


# --------------------------------------------------------------------------------------------
# Error estimate


def _interval_errors(system: LinearSystem, lay: MeshLayout, sol: CollocationSolution) -> np.ndarray:
    mesh = sol.mesh
    N = mesh.size - 1
    tau_all = all_taus(lay)
    order = np.argsort(tau_all, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    # control values at each control point, via the output point carrying it
    Wpts = np.array(sol.control)
    ctrl_point = np.full(lay.tau_u.size, -1)
    cs = ctrl_of_state_point(lay)
    for p in lay.fx:
        ctrl_point[cs[p]] = rank[p]
    if lay.hu is not None:
        P = lay.tau_x.size
        for i, q in enumerate(lay.hu):
            ctrl_point[q] = rank[P + i]
    Wq = Wpts[ctrl_point]
    coef = Wq[lay.interval_ctrl]  # (N, nc)
    nodes_out = rank[node_points(lay)]
    Xn = sol.states[nodes_out]  # (N+1, nx)
    h = np.diff(mesh) * sol.tf
    om = omega_max(system)
    n_sub = int(min(max(8, math.ceil(om * float(np.max(h)) / 0.05)), 2000))
    nc = lay.ctrl_local.size
    X, c, hh = ca.SX.sym("X", system.nx), ca.SX.sym("c", nc), ca.SX.sym("h")
    stage = np.linspace(0.0, 1.0, 2 * n_sub + 1)
    L = lagrange_matrix(lay.ctrl_local, stage)  # (2 n_sub + 1, nc)
    bnd = system.w_bound
    wst = [ca.fmin(ca.fmax(ca.mtimes(ca.DM(L[i][None, :]), c), -bnd), bnd)
           for i in range(stage.size)]
    dt = hh / n_sub
    x = X
    for j in range(n_sub):
        w0, wm, w1 = wst[2 * j], wst[2 * j + 1], wst[2 * j + 2]
        k1 = system.F(x, w0)
        k2 = system.F(x + 0.5 * dt * k1, wm)
        k3 = system.F(x + 0.5 * dt * k2, wm)
        k4 = system.F(x + dt * k3, w1)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    step = ca.Function("interval", [X, c, hh], [x]).map(N)
    Xend = np.array(step(Xn[:-1].T, coef.T, h[None, :]), dtype=float)
    S = np.maximum(np.max(np.abs(sol.states), axis=0), 1e-6 * max(np.max(np.abs(sol.states)),
                                                                   1e-12))
    err = np.abs(Xend - Xn[1:].T) / S[:, None]
    return np.max(err, axis=0)
