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

import itertools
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
from slewopt.ocp.bangbang import BangBang
from slewopt.ocp.certificate import certify

__all__ = [
    "Arc",
    "ArcRefinementError",
    "DualCertificate",
    "RateLimitedResult",
    "RateLimitedSystem",
    "dual_certificate",
    "grid_rate_limited",
    "optimize_arcs",
    "refine_arcs",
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
# The augmented system in scaled coordinates
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RateLimitedSystem:
    """``z = (x, u)`` scaled: ``z_s = S z``; ``z_s' = A z_s + b v_s``, ``|v_s| <= rate``,
    ``|u_s| <= 1``, ``v = u_max v_s``.

    Attributes
    ----------
    A : ndarray, shape (n + 1, n + 1)
    b : ndarray, shape (n + 1,)
        ``e_u`` (the last coordinate is the scaled torque).
    z0, zf : ndarray
        Scaled boundary states.
    rate : float
        Scaled rate bound ``r / u_max`` [1/s].
    scale : ndarray
        Diagonal of ``S``.
    u_max : float
        Torque bound (SI).
    """

    A: Array
    b: Array
    z0: Array
    zf: Array
    rate: float
    scale: Array
    u_max: float

    @classmethod
    def build(cls, A: Array, B: Array, x0: Array, xf: Array, u_max: float, rate: float,
              tf_scale: float) -> RateLimitedSystem:
        """Augment ``x' = A x + B u`` (states ``(positions, velocities)``) with the torque."""
        A = np.asarray(A, float)
        b = np.asarray(B, float).reshape(-1)
        n = A.shape[0]
        x0 = np.asarray(x0, float)
        xf = np.asarray(xf, float)
        k = n // 2
        d = float(np.linalg.norm((xf - x0)[:k])) or float(np.linalg.norm(xf - x0)) or 1.0
        scale = np.concatenate([np.full(k, 1.0 / d), np.full(n - k, tf_scale / d),
                                [1.0 / u_max]])
        Aa = np.zeros((n + 1, n + 1))
        Aa[:n, :n] = A
        Aa[:n, n] = b
        As = scale[:, None] * Aa / scale[None, :]
        e = np.zeros(n + 1)
        e[-1] = 1.0
        z0 = scale * np.concatenate([x0, [0.0]])
        zf = scale * np.concatenate([xf, [0.0]])
        return cls(As, e, z0, zf, rate / u_max, scale, float(u_max))

    @classmethod
    def plain(cls, A: Array, B: Array, x0: Array, xf: Array, u_max: float,
              tf_scale: float) -> RateLimitedSystem:
        """The bang-bang problem ``x' = A x + B u``, ``|u| <= u_max`` in the same scaled form
        (no torque state; the arcs' values are ``+-1`` and ``rate`` is 1), so that
        :func:`optimize_arcs` finds its fastest switch times for a given switch count."""
        A = np.asarray(A, float)
        b = np.asarray(B, float).reshape(-1)
        n = A.shape[0]
        x0 = np.asarray(x0, float)
        xf = np.asarray(xf, float)
        k = n // 2
        d = float(np.linalg.norm((xf - x0)[:k])) or float(np.linalg.norm(xf - x0)) or 1.0
        scale = np.concatenate([np.full(k, 1.0 / d), np.full(n - k, tf_scale / d)])
        As = scale[:, None] * A / scale[None, :]
        return cls(As, scale * b * u_max, scale * x0, scale * xf, 1.0, scale, float(u_max))

    @property
    def n(self) -> int:
        """Augmented state dimension."""
        return self.A.shape[0]


def _flow(A: Array, b: Array, h: float, v: float) -> tuple[Array, Array]:
    """``(Phi, gamma)``: ``z(h) = Phi z(0) + gamma`` under constant ``v``."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A * h
    M[:n, n] = b * (v * h)
    E = scipy.linalg.expm(M)
    return E[:n, :n], E[:n, n]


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
    Phi, gam = _flow(sys.A, sys.b, h, 1.0)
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


@dataclass(frozen=True)
class Arc:
    """One arc of the torque-rate control: ``v = value`` for ``duration`` seconds.

    ``value`` is ``+rate``, ``-rate`` (ramps) or 0 (a hold, at ``u = hold * u_max``).
    """

    value: float
    duration: float
    hold: int = 0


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
# Step 3: Newton on the arc durations
# --------------------------------------------------------------------------------------------


class ArcRefinementError(RuntimeError):
    """The arc-duration Newton solve failed (an arc vanished or no convergence)."""


def _flows(A: Array, b: Array, hs: Array, vs: Array) -> tuple[Array, Array]:
    """:func:`_flow` of many arcs in one batched matrix exponential."""
    n = A.shape[0]
    M = np.zeros((hs.size, n + 1, n + 1))
    M[:, :n, :n] = A[None] * hs[:, None, None]
    M[:, :n, n] = b[None] * (vs * hs)[:, None]
    E = scipy.linalg.expm(M)
    return E[:, :n, :n], E[:, :n, n]


def _propagate_arcs(sys: RateLimitedSystem, arcs: Sequence[Arc], d: Array):
    Phis, gams = _flows(sys.A, sys.b, np.asarray(d, float),
                        np.array([a.value for a in arcs], float))
    z = np.array(sys.z0)
    zs, maps = [z], []
    for Phi, gam in zip(Phis, gams, strict=True):
        z = Phi @ z + gam
        maps.append(Phi)
        zs.append(z)
    return zs, maps


def _residual_and_jacobian(sys: RateLimitedSystem, arcs: Sequence[Arc], d: Array):
    zs, maps = _propagate_arcs(sys, arcs, d)
    holds = [i for i, a in enumerate(arcs) if a.value == 0.0]
    vals = np.array([a.value for a in arcs])
    r_term = zs[-1] - sys.zf
    r_hold = np.array([vals[:i] @ d[:i] - arcs[i].hold for i in holds])
    n, m = sys.n, len(arcs)
    J = np.zeros((n + len(holds), m))
    P = np.eye(n)
    for k in range(m - 1, -1, -1):
        J[:n, k] = P @ (sys.A @ zs[k + 1] + sys.b * vals[k])
        P = P @ maps[k]
    for row, i in enumerate(holds):
        J[n + row, :i] = vals[:i]
    return np.concatenate([r_term, r_hold]), J


def refine_arcs(sys: RateLimitedSystem, arcs: Sequence[Arc], *, tol: float = 1e-13,
                max_iter: int = 60, min_arc: float = 1e-10) -> tuple[list[Arc], float, int]:
    """Solve for the arc durations: ``z(tf) = z_f`` and ``u = +-1`` (scaled) at each hold's entry.

    Damped Gauss-Newton (least squares when not square) on the exact map; durations are kept
    positive by halving the step. A duration that wants to vanish is removed (its neighbours
    merged when equal) and the solve continues; the structure returned may therefore have fewer
    arcs than the guess.

    Returns
    -------
    arcs : list of Arc
        The refined arcs.
    residual : float
        Final residual norm (scaled, relative).
    iterations : int

    Raises
    ------
    ArcRefinementError
        On no convergence.
    """
    arcs = list(arcs)
    d = np.array([a.duration for a in arcs])
    it = 0
    while True:
        res, J = _residual_and_jacobian(sys, arcs, d)
        rn = float(np.linalg.norm(res))
        if rn <= tol:
            break
        if it >= max_iter:
            raise ArcRefinementError(f"arc refinement did not converge in {max_iter} iterations "
                                     f"(residual {rn:.2e}, {len(arcs)} arcs)")
        it += 1
        T = float(d.sum())
        step = -np.linalg.lstsq(J, res, rcond=None)[0]
        alpha = 1.0
        accepted = False
        while alpha > 2.0**-30:
            dn = d + alpha * step
            if np.all(dn > min_arc * T):
                rn_new = float(np.linalg.norm(_residual_and_jacobian(sys, arcs, dn)[0]))
                if rn_new < rn:
                    accepted = True
                    break
            alpha *= 0.5
        if accepted:
            if rn - rn_new <= 1e-14 * rn and rn <= 1e3 * tol:
                d = dn
                break
            d = dn
            continue
        # the full step drives some arc to zero: drop the one that shrinks fastest
        shrink = np.where(step < 0, -d / np.minimum(step, -1e-300), np.inf)
        k = int(np.argmin(shrink))
        if not np.isfinite(shrink[k]) or len(arcs) <= 2:
            raise ArcRefinementError(f"arc refinement stalled at residual {rn:.2e} "
                                     f"({len(arcs)} arcs)")
        arcs, d = _drop_arc(arcs, d, k)
    out = [Arc(a.value, float(x), a.hold) for a, x in zip(arcs, d, strict=True)]
    return out, rn, it


def optimize_arcs(sys: RateLimitedSystem, arcs: Sequence[Arc], *,
                  min_arc: float = 1e-9, bound_torque: bool = False) -> tuple[list[Arc], Array]:
    """Minimize ``tf = sum of the durations`` over the arcs' durations, subject to the terminal
    state and the hold entries (SLSQP with the exact Jacobian), then drop vanished arcs and
    polish feasibility with :func:`refine_arcs`. ``bound_torque`` adds ``|u| <= u_max`` at the
    arcs' ends as inequalities (for guesses far from feasible).

    When the structure has more arcs than equations the durations are not fixed by the
    equations alone; this finds the fastest member of the family.

    Returns
    -------
    arcs : list of Arc
    multipliers : ndarray
        Least-squares KKT multipliers ``nu`` of ``grad tf = J^T nu`` at the result; the first
        ``n`` are the terminal costate ``lambda`` (up to sign).
    """
    arcs = list(arcs)
    for _ in range(len(arcs)):
        d0 = np.array([a.duration for a in arcs])
        m = d0.size

        cache: dict[bytes, tuple[Array, Array]] = {}

        def both(d, arcs=arcs, cache=cache):
            key = np.asarray(d, float).tobytes()
            if key not in cache:
                cache.clear()
                cache[key] = _residual_and_jacobian(sys, arcs, d)
            return cache[key]

        def cons(d, both=both):
            return both(d)[0]

        def cons_jac(d, both=both):
            return both(d)[1]

        n_eq = cons(d0).size
        vals = np.array([a.value for a in arcs])
        L = np.tril(np.ones((m, m)), -1) * vals[None, :]  # u at the start of each arc
        if m > n_eq:
            res = scipy.optimize.minimize(
                lambda d: float(np.sum(d)), d0, jac=lambda d: np.ones(d.size), method="SLSQP",
                constraints=[{"type": "eq", "fun": cons, "jac": cons_jac}] + ([
                    {"type": "ineq", "fun": lambda d, L=L: 1.0 - np.abs(L @ d)[1:],
                     "jac": lambda d, L=L: -np.sign(L @ d)[1:, None] * L[1:]}]
                    if bound_torque else []),
                bounds=[(0.0, None)] * m, options={"ftol": 1e-15, "maxiter": 200},
            )
            d = np.asarray(res.x, float)
        else:
            d = d0
        T = float(d.sum())
        small = np.flatnonzero(d <= 1e-7 * T)
        if small.size:
            arcs, _ = _drop_arc(arcs, d, int(small[0]))
            continue
        arcs = [Arc(a.value, float(x), a.hold) for a, x in zip(arcs, d, strict=True)]
        arcs, _, _ = refine_arcs(sys, arcs, min_arc=min_arc)
        d = np.array([a.duration for a in arcs])
        _, J = _residual_and_jacobian(sys, arcs, d)
        nu = np.linalg.lstsq(J.T, np.ones(d.size), rcond=None)[0]
        return arcs, nu
    raise ArcRefinementError("arc optimization removed every arc")


def _drop_arc(arcs: list[Arc], d: Array, k: int) -> tuple[list[Arc], Array]:
    arcs = arcs[:k] + arcs[k + 1:]
    d = np.delete(d, k)
    if 0 < k < len(arcs) and arcs[k - 1].value == arcs[k].value and arcs[k].value != 0.0:
        d[k - 1] += d[k]
        arcs = arcs[:k] + arcs[k + 1:]
        d = np.delete(d, k)
    return arcs, d


# --------------------------------------------------------------------------------------------
# Step 4: certificate by weak duality
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DualCertificate:
    """Weak-duality certificate of a rate-limited minimum time (see the module docstring).

    Attributes
    ----------
    lower_bound : float
        Proven lower bound of the minimum time [s] (``-inf`` when no bound was proven).
    relative_gap : float
        ``(tf - lower_bound) / tf``.
    dual_value : float
        ``r int |g - M| + u_max int |m|`` at the candidate's ``tf`` (scaled units).
    primal_value : float
        ``lambda^T (z_f - z_0)``; weak duality gives ``dual_value >= primal_value``.
    costate : ndarray
        ``lambda`` (scaled coordinates).
    """

    lower_bound: float
    relative_gap: float
    dual_value: float
    primal_value: float
    costate: Array = field(repr=False)


def _expm_aug(A: Array, b: Array, tau: float) -> tuple[Array, Array]:
    """``expm(A tau)`` and ``int_0^tau expm(A s) b ds``."""
    return _flow(A, b, tau, 1.0)


def _costate(sys: RateLimitedSystem, arcs: Sequence[Arc]) -> Array:
    """``lambda`` from the switch and junction conditions (least squares), ``lambda^T d = 1``."""
    edges = np.concatenate([[0.0], np.cumsum([a.duration for a in arcs])])
    T = edges[-1]

    def ge(t: float) -> Array:  # g(t) = lambda^T ge(t)
        return scipy.linalg.expm(sys.A * (T - t)) @ sys.b

    rows = []
    holds = [i for i, a in enumerate(arcs) if a.value == 0.0]
    # M on each inter-hold interval: g(entry of the next hold), 0 after the last
    for i in range(1, len(arcs)):
        a, c = arcs[i - 1], arcs[i]
        t = edges[i]
        if a.value != 0.0 and c.value != 0.0:  # ramp switch: g(t) = M
            nxt = next((j for j in holds if j >= i), None)
            rows.append(ge(t) - (ge(edges[nxt]) if nxt is not None else 0.0))
        elif a.value == 0.0:  # hold exit: g(t) = M after
            nxt = next((j for j in holds if j > i - 1), None)
            rows.append(ge(t) - (ge(edges[nxt]) if nxt is not None else 0.0))
    rows.append(sys.zf - sys.z0)
    Mat = np.array(rows)
    rhs = np.zeros(len(rows))
    rhs[-1] = 1.0
    lam, *_ = np.linalg.lstsq(Mat, rhs, rcond=None)
    return lam


def _abs_integral(fun: Callable[[float], float], integ: Callable[[float, float], float],
                  a: float, c: float, n: int = 64,
                  vec: Callable[[Array], Array] | None = None) -> float:
    """``int_a^c |f|`` with the sign changes of ``f`` located (exact integrals between);
    ``vec`` evaluates ``f`` on an array of times at once."""
    if c <= a:
        return 0.0
    ts = np.linspace(a, c, n + 1)
    fs = vec(ts) if vec is not None else np.array([fun(t) for t in ts])
    cuts = [a]
    for i in np.flatnonzero(np.sign(fs[:-1]) * np.sign(fs[1:]) < 0):
        cuts.append(scipy.optimize.brentq(fun, ts[i], ts[i + 1], xtol=1e-15 * max(c, 1.0)))
    cuts.append(c)
    return float(sum(abs(integ(x, y)) for x, y in itertools.pairwise(cuts)))


def dual_certificate(sys: RateLimitedSystem, arcs: Sequence[Arc], lam: Array | None = None,
                     *, rel_margin: float = 1e-11) -> DualCertificate:
    """Lower bound on the minimum time by weak duality with the candidate's multipliers.

    Parameters
    ----------
    sys : RateLimitedSystem
    arcs : sequence of Arc
        The candidate (feasible, reaching the target).
    lam : ndarray, optional
        Terminal multiplier (default: from the switch and junction conditions).
    rel_margin : float
        Relative allowance for round-off in the dual value.

    Returns
    -------
    DualCertificate
    """
    lam = _costate(sys, arcs) if lam is None else np.asarray(lam, float)
    if lam @ (sys.zf - sys.z0) < 0:
        lam = -lam
    edges = np.concatenate([[0.0], np.cumsum([a.duration for a in arcs])])
    T = float(edges[-1])
    A, b = sys.A, sys.b

    def g(t: float) -> float:
        return float(lam @ (scipy.linalg.expm(A * (T - t)) @ b))

    def gd(t: float) -> float:
        return float(-lam @ (A @ (scipy.linalg.expm(A * (T - t)) @ b)))

    def g_vec(ts: Array) -> Array:
        E = scipy.linalg.expm(A[None] * (T - ts)[:, None, None])
        return (E @ b) @ lam

    def gd_vec(ts: Array) -> Array:
        E = scipy.linalg.expm(A[None] * (T - ts)[:, None, None])
        return -(E @ b) @ (A.T @ lam)

    def int_g(x: float, y: float) -> float:  # int_x^y g = lam^T (Psi(T - x) - Psi(T - y))
        return float(lam @ (_expm_aug(A, b, T - x)[1] - _expm_aug(A, b, T - y)[1]))

    holds = [i for i, a in enumerate(arcs) if a.value == 0.0]
    Mc = np.zeros(len(arcs))  # M on each ramp arc (constant there)
    for i, a in enumerate(arcs):
        if a.value != 0.0:
            nxt = next((j for j in holds if j > i), None)
            Mc[i] = g(edges[nxt]) if nxt is not None else 0.0
    ramp = 0.0
    for i, a in enumerate(arcs):
        if a.value == 0.0:
            continue
        c0 = Mc[i]
        ramp += _abs_integral(lambda t, c0=c0: g(t) - c0,
                              lambda x, y, c0=c0: int_g(x, y) - c0 * (y - x),
                              edges[i], edges[i + 1], vec=lambda ts, c0=c0: g_vec(ts) - c0)
    tv = 0.0  # int |m|: total variation of g on the holds plus the jumps of M
    for i in holds:
        tv += _abs_integral(gd, lambda x, y: g(y) - g(x), edges[i], edges[i + 1], vec=gd_vec)
        nxt_ramp_M = Mc[i + 1] if i + 1 < len(arcs) else 0.0
        tv += abs(g(edges[i + 1]) - nxt_ramp_M)  # jump of M at the exit (0 at a regular exit)
    dual = sys.rate * ramp + tv
    primal = float(lam @ (sys.zf - sys.z0))
    excess = max(dual - primal, 0.0) + rel_margin * abs(dual)
    # shifted multipliers: D(tf - Delta) = dual - r int_0^Delta |g - M| (the first arc is a ramp)
    c0 = Mc[0]

    def lost(delta: float) -> float:
        return sys.rate * _abs_integral(lambda t: g(t) - c0,
                                        lambda x, y: int_g(x, y) - c0 * (y - x),
                                        0.0, delta, n=8, vec=lambda ts: g_vec(ts) - c0) - excess

    if primal <= 0 or lost(edges[1]) <= 0:
        return DualCertificate(-math.inf, math.inf, dual, primal, lam)
    delta = scipy.optimize.brentq(lost, 0.0, edges[1], xtol=1e-16 * T, rtol=1e-12)
    return DualCertificate(T - delta, delta / T, dual, primal, lam)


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


def solve_rate_limited(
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
    for m_base in n_steps:
        # resolve the ramps (u_max / rate) and the highest mode on the grid
        m = int(min(max(m_base, math.ceil(4 * tf_rigid * rate / u_max),
                        math.ceil(omega_max * tf_rigid / 0.5)), 20000))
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
