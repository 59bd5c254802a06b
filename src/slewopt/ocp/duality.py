"""Weak-duality lower bound on the minimum time of the rate-limited problem.

For *any* terminal multiplier ``lambda`` and *any* multiplier function ``m`` of the torque bound,
every admissible control reaching the target in time ``T`` satisfies

    lambda^T (z_f - z_0) <= r int_0^T |g(s) - M(s)| ds + u_max int_0^T |m(t)| dt,

``g(s) = lambda^T expm(A (T - s)) e_u``, ``M(s) = int_s^T m`` (from ``u(t) = int_0^t v`` and
``|u| <= u_max``). :func:`dual_certificate` evaluates the right side exactly (the sign changes
of the integrands located, the integrals between them from matrix exponentials) with the
candidate's multipliers, and turns the gap into a proven lower bound of the minimum time by
shifting the multipliers in time (see :mod:`slewopt.ocp.ratelimit`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import NDArray

from slewopt.ocp.arcs import Arc, RateLimitedSystem, flow

__all__ = ["DualCertificate", "dual_certificate"]

Array = NDArray[np.float64]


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
    return flow(A, b, tau, 1.0)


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
        fa, fb = fun(ts[i]), fun(ts[i + 1])
        if fa * fb < 0:
            cuts.append(scipy.optimize.brentq(fun, ts[i], ts[i + 1], xtol=1e-15 * max(c, 1.0)))
        else:  # the batched and the scalar f disagree in sign at round-off: a zero at an end
            cuts.append(ts[i] if abs(fa) <= abs(fb) else ts[i + 1])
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
