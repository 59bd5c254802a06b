"""Piecewise-constant controls of a linear plant as arcs: exact propagation, Newton on the
arc durations and the fastest durations of a given arc structure.

A control is a sequence of :class:`Arc` (value, duration), the plant ``z' = A z + b v`` scaled
by :class:`RateLimitedSystem` so that every tolerance is relative to the slew. Arcs of value 0
are *holds* on the torque bound of the rate-limited problem (:mod:`slewopt.ocp.ratelimit`):
the torque must reach ``+-1`` (scaled) at their entry. Bang-bang problems of any linear plant use
the same tools through :meth:`RateLimitedSystem.plain` (:mod:`slewopt.ocp.robust`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import NDArray

__all__ = ["Arc", "ArcRefinementError", "RateLimitedSystem", "flow", "optimize_arcs",
           "refine_arcs", "single_threaded_blas"]

Array = NDArray[np.float64]


def single_threaded_blas():
    """Context manager limiting BLAS to one thread: these solvers multiply thousands of tiny
    matrices, which a multi-threaded BLAS slows down a hundredfold on a busy machine."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(1, user_api="blas")


# --------------------------------------------------------------------------------------------
# The augmented system in scaled coordinates
# --------------------------------------------------------------------------------------------


def _state_scaling(A: Array, B: Array, x0: Array, xf: Array, tf_scale: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``A``, ``b``, ``x0``, ``xf`` as float arrays and the state scaling of both problems:
    positions by the slew's size ``d``, velocities by ``d / tf_scale``."""
    A = np.asarray(A, float)
    b = np.asarray(B, float).reshape(-1)
    x0 = np.asarray(x0, float)
    xf = np.asarray(xf, float)
    n = A.shape[0]
    k = n // 2
    d = float(np.linalg.norm((xf - x0)[:k])) or float(np.linalg.norm(xf - x0)) or 1.0
    scale = np.concatenate([np.full(k, 1.0 / d), np.full(n - k, tf_scale / d)])
    return A, b, x0, xf, scale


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
        A, b, x0, xf, state_scale = _state_scaling(A, B, x0, xf, tf_scale)
        n = A.shape[0]
        scale = np.concatenate([state_scale, [1.0 / u_max]])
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
        A, b, x0, xf, scale = _state_scaling(A, B, x0, xf, tf_scale)
        As = scale[:, None] * A / scale[None, :]
        return cls(As, scale * b * u_max, scale * x0, scale * xf, 1.0, scale, float(u_max))

    @property
    def n(self) -> int:
        """Augmented state dimension."""
        return self.A.shape[0]


def flow(A: Array, b: Array, h: float, v: float) -> tuple[Array, Array]:
    """``(Phi, gamma)``: ``z(h) = Phi z(0) + gamma`` under constant ``v``."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A * h
    M[:n, n] = b * (v * h)
    E = scipy.linalg.expm(M)
    return E[:n, :n], E[:n, n]


@dataclass(frozen=True)
class Arc:
    """One arc of the torque-rate control: ``v = value`` for ``duration`` seconds.

    ``value`` is ``+rate``, ``-rate`` (ramps) or 0 (a hold, at ``u = hold * u_max``).
    """

    value: float
    duration: float
    hold: int = 0


# --------------------------------------------------------------------------------------------
# Step 3: Newton on the arc durations
# --------------------------------------------------------------------------------------------


class ArcRefinementError(RuntimeError):
    """The arc-duration Newton solve failed (an arc vanished or no convergence)."""


def _flows(A: Array, b: Array, hs: Array, vs: Array) -> tuple[Array, Array]:
    """:func:`flow` of many arcs in one batched matrix exponential."""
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
