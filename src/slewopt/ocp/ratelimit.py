"""Minimum time under a torque-rate limit, to exact switch times, with a certificate.

The problem: a linear plant ``x' = A x + B u`` from rest to rest with ``|u| <= u_max``,
``|du/dt| <= r`` and ``u = 0`` at both ends. With the torque as a state, ``z = (x, u)`` obeys
the linear time-invariant system ``z' = A_a z + e_u v`` whose control ``v = du/dt`` is bounded
by ``r``, and ``|u| <= u_max`` becomes a (first-order) state constraint. The optimal ``v`` is
piecewise constant with values ``+r``, ``-r`` (ramps) and ``0`` (holds, only on ``|u| = u_max``).

Pipeline (:func:`solve_rate_limited`):

1. **Fine-grid linear program** (:func:`grid_rate_limited`): ``v`` held on ``m`` equal steps
   (exact discretization), ``|u| <= u_max`` at the steps' ends (exact for the piecewise-linear
   ``u``), the largest reachable fraction of the transfer maximized, the root ``s(tf) = 1`` by
   Brent's method. A grid-feasible control is feasible in the continuous problem: an upper bound.
2. **Arc structure** read from the grid control: ramps, holds and the switches between them.
3. **Newton on the arc durations** (:func:`refine_arcs`): terminal state (torque included) and
   ``u = +-u_max`` at every hold's entry, exact propagation and exact Jacobian, to round-off.
4. **Certificate** (:func:`dual_certificate`), by weak convex duality, valid with or without
   holds: for *any* terminal multiplier ``lambda`` and *any* multiplier function ``m`` of the
   torque bound, every admissible control reaching the target in time ``T`` satisfies

       lambda^T (z_f - z_0) <= r int_0^T |g(s) - M(s)| ds + u_max int_0^T |m(t)| dt,

   ``g(s) = lambda^T expm(A_a (T - s)) e_u``, ``M(s) = int_s^T m`` (from
   ``u(t) = int_0^t v`` and ``|u| <= u_max``). With the multipliers of the candidate (Pontryagin's
   costate and the state-constraint multiplier on the holds) the right side equals the left at
   the candidate's ``tf`` up to round-off, and the same multipliers shifted in time prove every
   ``T < tf - Delta`` infeasible, where ``r int_0^Delta |g - M| ds`` exceeds the numerical gap:
   a rigorous lower bound ``tf - Delta``, the upper bound being the candidate itself
   (re-simulated by an independent integrator). Where no hold occurs the Pontryagin
   certificate of :func:`slewopt.ocp.certificate.certify` is also applied to the augmented
   system (the problem without the torque bound is then a linear time-optimal problem, whose
   extremal is its unique optimum; the candidate meets the torque bound, so it is optimal for
   the constrained problem too).

Coordinates are scaled inside (positions by the slew, velocities by slew / tf, torque by
``u_max``) so that every tolerance is relative.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.optimize
import scipy.sparse
from numpy.typing import NDArray

from slewopt.model.modal import ModalModel
from slewopt.ocp.arcs import (
    Arc,
    ArcRefinementError,
    RateLimitedSystem,
    flow,
    optimize_arcs,
    refine_arcs,
    single_threaded_blas,
)
from slewopt.ocp.bangbang import BangBang
from slewopt.ocp.certificate import certify
from slewopt.ocp.duality import dual_certificate

__all__ = [
    "GridRateLimited",
    "RateLimitedResult",
    "grid_rate_limited",
    "rigid_rate_limited_time",
    "solve_rate_limited",
]

Array = NDArray[np.float64]


def rigid_rate_limited_time(angle: float, u_max: float, rate: float, inertia: float) -> float:
    """Closed-form minimum time of the rigid body ``I theta'' = u`` rest to rest, with
    ``|u| <= u_max``, ``|u'| <= rate`` and ``u = 0`` at both ends.

    The optimum is antisymmetric about ``tf / 2``. When ``u_max`` is not reached the torque is a
    triangle wave, ``u' = +r, -r, +r`` on quarters of ``tf``, and ``|angle| = r tf^3 / (32 I)``;
    otherwise it is trapezoidal (ramps of ``tau = u_max / r``, holds at ``+-u_max``) and
    ``|angle| I / u_max = (tf / 2) (tf / 2 - tau)``, i.e. ``tf = tau + sqrt(tau^2 + 4 |angle|
    I / u_max)``. Both pieces meet at ``tf = 4 tau``; ``rate -> inf`` gives the bang-bang
    ``2 sqrt(|angle| I / u_max)``.

    Parameters
    ----------
    angle : float
        Slew size (either sign).
    u_max, rate, inertia : float
        Torque bound, torque-rate bound and rigid inertia, each > 0.

    Returns
    -------
    float
        ``tf`` [s].
    """
    for name, v in (("u_max", u_max), ("rate", rate), ("inertia", inertia)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r}: must be a finite number > 0")
    th = abs(float(angle))
    tau = u_max / rate
    t_tri = (32.0 * inertia * th / rate) ** (1.0 / 3.0)
    if t_tri <= 4.0 * tau:
        return t_tri
    return tau + math.sqrt(tau * tau + 4.0 * th * inertia / u_max)


# --------------------------------------------------------------------------------------------
# Step 1: fine-grid linear program
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GridRateLimited:
    """Minimum time of the zero-order-hold grid problem (see :func:`grid_rate_limited`).

    Attributes
    ----------
    tf_feasible, tf_infeasible : float
        Bracket of the grid minimum time; ``tf_feasible`` bounds the true minimum time above.
    n_steps : int
    v : ndarray
        Scaled grid control at ``tf_feasible``.
    n_lp : int
        Linear programs solved.
    """

    tf_feasible: float
    tf_infeasible: float
    n_steps: int
    v: Array = field(repr=False)
    n_lp: int


def _grid_reach(sys: RateLimitedSystem, T: float, m: int) -> tuple[float, Array]:
    """Largest ``s`` with ``z(T) = z0 + s (zf - z0)`` on the grid, and the grid control."""
    n = sys.n
    h = T / m
    Phi, gam = flow(sys.A, sys.b, h, 1.0)
    G = np.empty((n, m))
    G[:, m - 1] = gam
    for j in range(m - 2, -1, -1):
        G[:, j] = Phi @ G[:, j + 1]
    d = sys.zf - scipy.linalg.expm(sys.A * T) @ sys.z0
    # variables: v (m), u_1..u_{m-1} (m - 1), s
    nu = m - 1
    top = scipy.sparse.hstack([scipy.sparse.csr_matrix(G), scipy.sparse.csr_matrix((n, nu)),
                               scipy.sparse.csr_matrix(-d[:, None])])
    rows = np.arange(nu)
    # u_k - u_{k-1} - h v_{k-1} = 0, k = 1..m-1 (u_0 = 0)
    Dv = scipy.sparse.csr_matrix((np.full(nu, -h), (rows, rows)), shape=(nu, m))
    Du = scipy.sparse.diags([np.ones(nu), -np.ones(nu - 1)], [0, -1], shape=(nu, nu))
    bottom = scipy.sparse.hstack([Dv, Du, scipy.sparse.csr_matrix((nu, 1))])
    Aeq = scipy.sparse.vstack([top, bottom]).tocsc()
    c = np.zeros(m + nu + 1)
    c[-1] = -1.0
    bounds = [(-sys.rate, sys.rate)] * m + [(-1.0, 1.0)] * nu + [(None, None)]
    res = scipy.optimize.linprog(c, A_eq=Aeq, b_eq=np.zeros(n + nu), bounds=bounds,
                                 method="highs")
    if res.status != 0:
        raise RuntimeError(f"rate-limited grid LP failed at tf = {T:.6g} s: {res.message}")
    return float(res.x[-1]), np.asarray(res.x[:m])


def grid_rate_limited(sys: RateLimitedSystem, tf_guess: float, n_steps: int = 1000, *,
                      rtol: float = 1e-9, max_lp: int = 60) -> GridRateLimited:
    """Grid minimum time of the rate-limited problem by linear programs (HiGHS) and Brent's
    method on the reachable fraction ``s(tf) - 1``.

    Parameters
    ----------
    sys : RateLimitedSystem
    tf_guess : float
        A time at or below the minimum (e.g. the rigid-body bound) [s].
    n_steps : int
        Equal steps of the grid.
    rtol : float
        Relative accuracy of the root.
    max_lp : int
        Limit on linear programs.

    Returns
    -------
    GridRateLimited
    """
    evals: dict[float, tuple[float, Array]] = {}

    def f(T: float) -> float:
        if T not in evals:
            if len(evals) >= max_lp:
                raise RuntimeError(f"rate-limited grid LP: more than {max_lp} linear programs")
            evals[T] = _grid_reach(sys, T, n_steps)
        return evals[T][0] - 1.0

    lo = float(tf_guess)
    f_lo = f(lo)
    hi = lo
    while f_lo >= 0:  # the guess is already feasible: go down
        hi, lo = lo, 0.8 * lo
        f_lo = f(lo)
    if hi == lo:
        hi = 1.05 * lo
        while f(hi) < 0:
            lo, hi = hi, hi * 1.2
    scipy.optimize.brentq(f, lo, hi, xtol=rtol * lo, rtol=4 * np.finfo(float).eps)
    feas = [t for t, v in evals.items() if v[0] >= 1.0]
    infeas = [t for t, v in evals.items() if v[0] < 1.0]
    t_hi = min(feas)
    t_lo = max((t for t in infeas if t < t_hi), default=0.0)
    return GridRateLimited(t_hi, t_lo, n_steps, evals[t_hi][1], len(evals))


# --------------------------------------------------------------------------------------------
# Step 2: arc structure from the grid control
# --------------------------------------------------------------------------------------------


def _arcs_from_grid(v: Array, T: float, rate: float, tol: float = 1e-6) -> list[Arc]:
    """Ramps and holds of a grid control (intermediate steps split between their neighbours)."""
    m = v.size
    h = T / m
    u = np.concatenate([[0.0], np.cumsum(v) * h])
    cls = np.full(m, 2)  # 2 = mixed
    cls[v >= rate * (1 - tol)] = 1
    cls[v <= -rate * (1 - tol)] = -1
    near = (np.abs(v) <= tol * rate) & (np.abs(u[:-1]) >= 1 - 1e-6) & (np.abs(u[1:]) >= 1 - 1e-6)
    cls[near] = 0
    pieces: list[list[float]] = []  # [value class, duration]

    def add(c: int, dur: float) -> None:
        if dur <= 0:
            return
        if pieces and pieces[-1][0] == c:
            pieces[-1][1] += dur
        else:
            pieces.append([c, dur])

    for j in range(m):
        if cls[j] != 2:
            add(int(cls[j]), h)
            continue
        prev = pieces[-1][0] if pieces else 1
        nxt = next((int(c) for c in cls[j + 1:] if c != 2), -prev)
        a, c = int(prev), int(nxt)
        if a == c:  # a short opposite arc inside this step
            opp = -a if a != 0 else (-1 if v[j] < 0 else 1)
            va, vo = a * rate, opp * rate
            beta = (v[j] - va) / (vo - va) if vo != va else 0.0
            beta = min(max(beta, 0.0), 1.0)
            add(a, 0.5 * (1 - beta) * h)
            add(opp, beta * h)
            add(a, 0.5 * (1 - beta) * h)
        else:
            va, vc = a * rate, c * rate
            alpha = (v[j] - vc) / (va - vc)
            alpha = min(max(alpha, 0.0), 1.0)
            add(a, alpha * h)
            add(c, (1 - alpha) * h)
    arcs = []
    level = 0.0
    for c, dur in pieces:
        if c == 0:
            arcs.append(Arc(0.0, dur, 1 if level > 0 else -1))
        else:
            arcs.append(Arc(c * rate, dur))
            level += c * rate * dur
    return arcs


# --------------------------------------------------------------------------------------------
# The pipeline
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RateLimitedResult:
    """A rate-limited minimum-time slew and the evidence for it.

    Attributes
    ----------
    tf : float
        Minimum time [s].
    tf_rigid : float
        Closed-form rate-limited rigid-body time (:func:`rigid_rate_limited_time`), a lower bound.
    rate, u_max : float
        The bounds (SI).
    arcs : tuple of Arc
        The torque-rate control (SI: ``value`` in torque per second).
    switch_times : tuple of float
        Arc boundaries inside ``(0, tf)`` [s].
    certified : bool
    method : str
        ``"Pontryagin"`` (no hold), ``"convex duality"`` (holds on ``|u| = u_max``) or
        ``"rigid-body bound"`` (tf equals the rigid-body lower bound).
    lower_bound : float
        Proven lower bound of the minimum time [s].
    relative_gap : float
        ``(tf - lower_bound) / tf``.
    terminal_error : float
        Relative terminal error (torque included) from an independent DOP853 integration.
    max_torque : float
        ``max |u|`` along the slew (SI).
    reasons : tuple of str
    tf_grid : float
        The grid linear program's feasible time (an upper bound) [s].
    solve_seconds : float
    n_flexible : int
    """

    tf: float
    tf_rigid: float
    rate: float
    u_max: float
    arcs: tuple[Arc, ...]
    switch_times: tuple[float, ...]
    certified: bool
    method: str
    lower_bound: float
    relative_gap: float
    terminal_error: float
    max_torque: float
    reasons: tuple[str, ...]
    tf_grid: float
    solve_seconds: float
    n_flexible: int

    @property
    def n_holds(self) -> int:
        """Arcs on ``|u| = u_max``."""
        return sum(1 for a in self.arcs if a.value == 0.0)

    def torque(self, t: np.ndarray) -> np.ndarray:
        """``u(t)`` (piecewise linear) [SI]."""
        edges = np.concatenate([[0.0], np.cumsum([a.duration for a in self.arcs])])
        slopes = np.array([a.value for a in self.arcs])
        knots = np.concatenate([[0.0], np.cumsum(slopes * np.diff(edges))])
        return np.interp(np.asarray(t, float), edges, knots)

    def summary(self) -> dict:
        """JSON summary (SI)."""
        return {
            "tf": self.tf, "tf_rigid": self.tf_rigid, "rate_limit": self.rate,
            "u_max": self.u_max, "switch_times": list(self.switch_times),
            "n_switches": len(self.switch_times), "n_holds": self.n_holds,
            "arcs": [{"rate": a.value, "duration": a.duration, "hold": a.hold}
                     for a in self.arcs],
            "terminal_error": self.terminal_error, "certified": self.certified,
            "method": self.method, "lower_bound": self.lower_bound,
            "relative_gap": self.relative_gap, "max_torque": self.max_torque,
            "reasons": list(self.reasons), "tf_grid": self.tf_grid,
            "solve_seconds": self.solve_seconds, "n_flexible": self.n_flexible,
        }


def _independent_terminal(sys: RateLimitedSystem, arcs: Sequence[Arc]) -> float:
    """Relative terminal error by DOP853 restarted at each arc (scaled coordinates)."""
    z = np.array(sys.z0)
    t = 0.0
    for arc in arcs:
        sol = scipy.integrate.solve_ivp(lambda _t, y, v=arc.value: sys.A @ y + sys.b * v,
                                        (t, t + arc.duration), z, method="DOP853",
                                        rtol=1e-12, atol=1e-14)
        z = sol.y[:, -1]
        t += arc.duration
    return float(np.linalg.norm(z - sys.zf))


def _pontryagin(sys: RateLimitedSystem, arcs: Sequence[Arc]) -> tuple[bool, list[str]]:
    """:func:`certify` on the augmented system (no holds)."""
    sw = np.cumsum([a.duration for a in arcs])
    bang = BangBang(sys.rate, 1 if arcs[0].value > 0 else -1, tuple(sw[:-1]), float(sw[-1]))
    cert = certify(sys.A, sys.b, sys.z0, sys.zf, bang)
    return cert.certified, list(cert.reasons)


def _solve_rate_limited(
    modal: ModalModel,
    start: float,
    angle: float,
    u_max: float,
    rate: float,
    *,
    n_steps: Sequence[int] = (600, 1500),
    gap_tol: float = 1e-9,
    progress: Callable[[str], None] | None = None,
) -> RateLimitedResult:
    """Minimum-time rest-to-rest slew of a linear modal plant with ``|u| <= u_max``,
    ``|du/dt| <= rate`` and ``u = 0`` at both ends (see the module docstring).

    Parameters
    ----------
    modal : ModalModel
    start, angle : float
        Initial slewed coordinate and slew (SI).
    u_max, rate : float
        Torque and torque-rate bounds (SI), > 0.
    n_steps : sequence of int
        Grid sizes of the linear program seed, tried in turn until one certifies.
    gap_tol : float
        Largest relative gap between the candidate and the proven lower bound called certified.
    progress : callable, optional
        Receives one line per stage.

    Returns
    -------
    RateLimitedResult
        Never called certified unless a certificate holds; the reasons say what failed.
    """
    for name, v in (("u_max", u_max), ("rate_limit", rate)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r}: must be a finite number > 0")
    say = progress or (lambda _m: None)
    t_start = time.perf_counter()
    x0, xf = modal.rest_state(start), modal.rest_state(start + angle)
    inertia = 1.0 / float(modal.Phi[:, 0] @ modal.model.slewed) ** 2
    tf_rigid = rigid_rate_limited_time(angle, u_max, rate, inertia)
    sys = RateLimitedSystem.build(modal.A, modal.B[:, 0], x0, xf, u_max, rate, tf_rigid)
    reasons: list[str] = []
    best: tuple | None = None
    tf_grid = math.nan
    omega_max = float(np.max(modal.omega))
    tried_m: set[int] = set()
    for m_base in n_steps:
        # resolve the ramps (u_max / rate) and the highest mode on the grid
        m = int(min(max(m_base, math.ceil(4 * tf_rigid * rate / u_max),
                        math.ceil(omega_max * tf_rigid / 0.5)), 20000))
        if m in tried_m:
            continue  # the same grid again (the highest mode sets it): the same answer
        tried_m.add(m)
        say(f"rate-limited grid LP: {m} steps")
        try:
            grid = grid_rate_limited(sys, tf_rigid, m)
        except RuntimeError as exc:
            reasons.append(f"grid LP ({m} steps): {exc}")
            continue
        tf_grid = grid.tf_feasible if math.isnan(tf_grid) else min(tf_grid, grid.tf_feasible)
        guess = _arcs_from_grid(grid.v, grid.tf_feasible, sys.rate)
        say(f"refining {len(guess)} arcs from the grid (tf = {grid.tf_feasible:.9f} s)")
        for path in ("Newton then SLSQP", "SLSQP"):
            try:
                start_arcs = refine_arcs(sys, guess)[0] if path != "SLSQP" else guess
                arcs, nu = optimize_arcs(sys, start_arcs, bound_torque=path == "SLSQP")
            except (ArcRefinementError, ValueError, np.linalg.LinAlgError) as exc:
                reasons.append(f"grid LP ({m} steps), {path}: {exc}")
                continue
            cand = _assess(sys, arcs, tf_rigid, gap_tol, nu[:sys.n])
            if cand[0]:
                best = cand
                break
            reasons.extend(f"grid LP ({m} steps), {path}: {r}" for r in cand[3])
            if best is None or cand[2] < best[2]:
                best = cand
        if best is not None and best[0]:
            break
    seconds = time.perf_counter() - t_start
    if best is None:
        raise RuntimeError("rate-limited minimum time: no candidate; " + "; ".join(reasons))
    certified, method, gap, _, arcs, lower, term, umax_seen = best
    if certified:
        reasons = []
    else:
        reasons = list(dict.fromkeys(reasons))
    scale_v = u_max
    si_arcs = tuple(Arc(a.value * scale_v, a.duration, a.hold) for a in arcs)
    edges = np.cumsum([a.duration for a in arcs])
    return RateLimitedResult(
        tf=float(edges[-1]), tf_rigid=tf_rigid, rate=float(rate), u_max=float(u_max),
        arcs=si_arcs, switch_times=tuple(float(t) for t in edges[:-1]), certified=certified,
        method=method, lower_bound=lower, relative_gap=gap, terminal_error=term,
        max_torque=umax_seen * u_max, reasons=tuple(reasons), tf_grid=tf_grid,
        solve_seconds=seconds, n_flexible=modal.n_modes - 1,
    )


def _assess(sys: RateLimitedSystem, arcs: list[Arc], tf_rigid: float, gap_tol: float,
            lam: Array | None = None):
    """``(certified, method, gap, reasons, arcs, lower bound, terminal error, max |u_s|)``."""
    why: list[str] = []
    edges = np.concatenate([[0.0], np.cumsum([a.duration for a in arcs])])
    T = float(edges[-1])
    u_knots = np.concatenate([[0.0], np.cumsum([a.value * a.duration for a in arcs])])
    u_peak = float(np.max(np.abs(u_knots)))
    term = _independent_terminal(sys, arcs)
    if u_peak > 1 + 1e-9:
        why.append(f"the torque bound is exceeded: max |u| / u_max = {u_peak:.9f}")
    if term > 1e-8:
        why.append(f"the target is missed: relative terminal error {term:.2e} (DOP853)")
    holds = any(a.value == 0.0 for a in arcs)
    if abs(T - tf_rigid) <= 1e-11 * T and not why:
        return True, "rigid-body bound", 0.0, [], arcs, tf_rigid, term, u_peak
    cert = dual_certificate(sys, arcs, lam)
    if lam is not None and cert.relative_gap > gap_tol:
        # weak duality holds for any multipliers: the switch and junction conditions' costate
        # may bound tighter than the optimizer's KKT estimate; the better bound is proven
        alt = dual_certificate(sys, arcs)
        if alt.lower_bound > cert.lower_bound:
            cert = alt
    gap = cert.relative_gap
    lower = max(cert.lower_bound, tf_rigid)
    gap = (T - lower) / T
    if gap > gap_tol:
        why.append(f"duality gap: the proven lower bound {lower:.12g} s is {gap:.2e} below tf "
                   f"(tolerance {gap_tol:.0e}); the arc structure is not optimal")
    method = "convex duality"
    if not holds and not why:
        ok, pwhy = _pontryagin(sys, arcs)
        if ok:
            method = "Pontryagin"
        else:
            why.extend(f"Pontryagin: {r}" for r in pwhy)
    return not why, method, gap, why, arcs, lower, term, u_peak


def solve_rate_limited(*args, **kwargs):
    with single_threaded_blas():
        return _solve_rate_limited(*args, **kwargs)


solve_rate_limited.__doc__ = _solve_rate_limited.__doc__
solve_rate_limited.__wrapped__ = _solve_rate_limited  # its signature, for inspect and help()
