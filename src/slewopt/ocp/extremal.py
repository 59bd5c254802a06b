"""Time-optimal bang-bang controls found from the costate: the switch structure is never assumed.

For ``x' = A x + b u``, ``|u| <= u_max``, a final costate ``lambda_f`` defines the switching
function ``sigma(t) = lambda_f^T expm(A (tf - t)) b`` and the *extremal* control
``u = -u_max sign(sigma)``. For a normal (controllable, single-input) system and a rest target,
an extremal control that reaches the target is the unique time-optimal control (Lee & Markus
1967, Ch. 2). Its switch times are *outputs*, the zeros of ``sigma``: a pair of switches is born
where ``sigma`` grows a new pair of zeros and dies where two zeros merge, without any
assumption on their number.

* :func:`switching_function` evaluates ``sigma`` and ``sigma'`` on a grid resolving the fastest
  mode (two matrix exponentials and ``O(sqrt(m))`` products);
* :func:`switching_zeros` finds every zero (cubic Hermite interpolation of ``sigma`` and
  ``sigma'`` split at its extrema, so a pair closer than the grid spacing is still seen), then
  polishes it by Newton on the Taylor series of the exact ``sigma``;
* :func:`extremal_min_time` finds ``tf`` and ``lambda_f`` by convex duality: ``S(tf)``, the
  largest fraction of the transfer reachable in ``tf``, is the minimum of
  ``u_max int_0^tf |sigma_lambda|`` over ``lambda^T (x_f - expm(A tf) x0) = -1`` (damped,
  regularized Newton: the gradient is the extremal control's terminal miss and the Hessian
  ``sum_i 2 u_max v_i v_i^T / |sigma'(t_i)|``, ``v_i = expm(A (tf - t_i)) b``, both exact), and
  ``tf`` solves ``S(tf) = 1`` by Newton with ``dS/dtf = u_max |sigma(0)|``.

Scaling: each state row is divided by its largest sensitivity to a switch-time change, so
residuals read as relative switch-time errors, whatever the frequencies of the modes.
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import math
from collections.abc import Callable
from contextvars import ContextVar
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray
from threadpoolctl import ThreadpoolController

from slewopt.ocp.bangbang import (
    BangBang,
    arc_maps,
    as_system,
    final_state,
    state_weights,
    terminal_error,
)
from slewopt.ocp.modalflow import ModalFlow

__all__ = [
    "CostateShootingError",
    "ExtremalInfo",
    "costate_from_switches",
    "extremal_min_time",
    "grid_points",
    "one_blas_thread",
    "polish_switch_times",
    "single_threaded",
    "switching_function",
    "switching_zeros",
]


_ONE_THREAD: ContextVar[bool] = ContextVar("slewopt_one_blas_thread", default=False)


@contextlib.contextmanager
def one_blas_thread():
    """BLAS limited to one thread inside the block (once: nested blocks cost nothing, where
    each :func:`threadpoolctl.threadpool_limits` scans the loaded libraries, ~10 ms)."""
    if _ONE_THREAD.get():
        yield
        return
    token = _ONE_THREAD.set(True)
    try:
        with _controller().limit(limits=1):
            yield
    finally:
        _ONE_THREAD.reset(token)


@functools.cache
def _controller() -> ThreadpoolController:
    """The loaded thread pools, scanned once (BLAS is loaded with numpy and scipy, before any
    solve): a fresh scan per limit costs tens of milliseconds on a busy machine."""
    return ThreadpoolController()


def single_threaded(func):
    """Run ``func`` with BLAS limited to one thread (:func:`one_blas_thread`): its matrices are
    small, and threads on a shared machine make each product orders of magnitude slower."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with one_blas_thread():
            return func(*args, **kwargs)

    return wrapper


class CostateShootingError(RuntimeError):
    """The costate shooting did not reach the target."""


def grid_points(A: NDArray[np.float64], tf: float, per_period: int = 32,
                minimum: int = 4000) -> int:
    """Grid intervals on ``[0, tf]`` that resolve the fastest eigenvalue of ``A``
    (``per_period`` points per period of ``max |eig(A)|``)."""
    rho = float(np.max(np.abs(np.linalg.eigvals(A)), initial=0.0))
    return int(max(minimum, math.ceil(tf * rho / (2 * math.pi) * per_period)))


def _sigma_grid(A, b, lam, tf, m, flow=None):
    """:func:`switching_function` with its factors: ``sigma(tau = (a q + i) h) = W[a] . G[i]``
    (``W[a] = expm(A^T a q h) lam``, ``G[i] = expm(A i h) b``: in closed form for a modal
    plant, else by repeated products of two matrix exponentials)."""
    h = tf / m
    q = max(1, math.isqrt(m + 1))
    na = -(-(m + 1) // q)
    if flow is not None:
        G = flow.impulse(h * np.arange(q))
        W = flow.adjoint(lam, (q * h) * np.arange(na))
    else:
        Eh = scipy.linalg.expm(A * h)
        EqT = scipy.linalg.expm(A.T * (q * h))
        G = np.empty((q, b.size))
        G[0] = b
        for i in range(1, q):
            G[i] = Eh @ G[i - 1]
        W = np.empty((na, b.size))
        W[0] = lam
        for a in range(1, na):
            W[a] = EqT @ W[a - 1]
    sig = (W @ G.T).reshape(-1)[: m + 1]
    dsig = -(W @ (G @ A.T).T).reshape(-1)[: m + 1]
    t = tf - h * np.arange(m + 1)
    return t[::-1].copy(), sig[::-1].copy(), dsig[::-1].copy(), W, G, q, h


def switching_function(A: ArrayLike, B: ArrayLike, lam_f: ArrayLike, tf: float,
                       m: int) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                        NDArray[np.float64]]:
    """``sigma(t) = lam_f^T expm(A (tf - t)) b`` and ``sigma'(t)`` on ``m + 1`` uniform points.

    Two matrix exponentials and ``O(sqrt(m))`` products: with ``tau = tf - t = (a q + i) h``,
    ``sigma = (expm(A^T q h)^a lam_f) . (expm(A h)^i b)`` (both factors in closed form for a
    modal plant, :class:`~slewopt.ocp.modalflow.ModalFlow`).

    Returns
    -------
    t, sigma, dsigma : ndarray, shape (m + 1,)
        Ascending times on ``[0, tf]``, ``sigma`` and ``d sigma / dt`` there.
    """
    A, b = as_system(A, B)
    return _sigma_grid(A, b, np.asarray(lam_f, float), float(tf), int(m), ModalFlow.of(A, b))[:3]


def _cubic_eval(c, x):
    return ((c[3] * x + c[2]) * x + c[1]) * x + c[0]


def _cubic_root(c, lo, hi):
    """A root of the cubic ``c`` (columns a0..a3) in each bracket ``[lo, hi]`` where it is
    monotone (vectorized: 12 halvings, to 2.4e-4 of the spacing, then Newton kept inside the
    bracket: 1e-13 of the spacing, before the polish on the exact sigma)."""
    flo = _cubic_eval(c, lo)
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        fm = _cubic_eval(c, mid)
        left = flo * fm <= 0
        hi = np.where(left, mid, hi)
        lo = np.where(left, lo, mid)
        flo = np.where(left, flo, fm)
    x = 0.5 * (lo + hi)
    for _ in range(3):
        d = (3 * c[3] * x + 2 * c[2]) * x + c[1]
        with np.errstate(divide="ignore", invalid="ignore"):
            x_new = x - _cubic_eval(c, x) / d
        x = np.where(np.isfinite(x_new) & (x_new >= lo) & (x_new <= hi), x_new, x)
    return x


def _hermite_roots(t, s, ds, scale=0.0):
    """Roots in ``[t_0, t_m)`` of the cubic Hermite interpolant of ``(s, ds)`` on the grid.

    Each interval's cubic is split at its interior extrema into monotone pieces, so a pair of
    zeros closer than the spacing (sigma dipping through zero between two samples) is found.
    Only intervals whose cubic can come near zero are examined: on ``[0, 1]`` it stays within
    ``|a1| + |a2| + |a3| <= 5 |s1 - s0| + 4 |d0| + 2 |d1|`` of ``s0``. Extrema within
    ``1e-3 max(max|s|, scale)`` of zero are returned for a check on the exact sigma (``scale``:
    a bound of the oscillating part of sigma when the grid covers only a window of it).
    """
    h = t[1] - t[0]
    tol = 1e-3 * max(float(np.max(np.abs(s))), scale)
    s0, s1, d0, d1 = s[:-1], s[1:], h * ds[:-1], h * ds[1:]
    reach = 5 * np.abs(s1 - s0) + 4 * np.abs(d0) + 2 * np.abs(d1) + tol
    sub = np.flatnonzero(np.abs(s0) <= reach)
    t0, s0, s1, d0, d1 = t[:-1][sub], s0[sub], s1[sub], d0[sub], d1[sub]
    a1, a2, a3 = d0, -3 * s0 - 2 * d0 + 3 * s1 - d1, 2 * s0 + d0 - 2 * s1 + d1
    disc = a2**2 - 3 * a3 * a1
    ok = disc >= 0
    sq = np.sqrt(np.where(ok, disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        e1 = np.where(a3 != 0, (-a2 - sq) / (3 * a3), np.where(a2 != 0, -a1 / (2 * a2), 2.0))
        e2 = np.where(a3 != 0, (-a2 + sq) / (3 * a3), 2.0)
    e1 = np.where(ok & (e1 > 0) & (e1 < 1), e1, 2.0)
    e2 = np.where(ok & (e2 > 0) & (e2 < 1), e2, 2.0)
    ea, eb = np.minimum(e1, e2), np.maximum(e1, e2)
    c = np.array([s0, a1, a2, a3])
    cand = (s0 * s1 <= 0) | (ea < 1) | (eb < 1)
    idx = np.flatnonzero(cand)
    cc = c[:, idx]
    pts = [np.zeros(idx.size), np.where(ea[idx] < 1, ea[idx], 1.0),
           np.where(eb[idx] < 1, eb[idx], 1.0), np.ones(idx.size)]
    roots = []
    for lo, hi in itertools.pairwise(pts):
        flo, fhi = _cubic_eval(cc, lo), _cubic_eval(cc, hi)
        br = (hi > lo) & (flo * fhi <= 0) & ~((fhi == 0) & (hi < 1))
        if np.any(br):
            k = np.flatnonzero(br)
            x = _cubic_root(cc[:, k], lo[k], hi[k])
            roots.append(t0[idx[k]] + h * x)
    found = np.sort(np.concatenate(roots)) if roots else np.empty(0)
    # extrema that come close to zero without crossing it in the interpolant: the cubic's
    # error (about (h omega)^4 / 384 of sigma) could hide a crossing; they are checked on the
    # exact sigma by the caller
    near = []
    for e in (ea, eb):
        inside = e < 1
        pe = _cubic_eval(c, np.where(inside, e, 0.0))
        sel = inside & (np.abs(pe) <= tol) & (pe * s0 > 0)
        near.append(t0[sel] + h * e[sel])
    return found, np.concatenate(near)


def _taylor(A, W, G, q, h, tf, m, times, n_terms):
    """Taylor coefficients of the exact sigma about the grid point nearest each time:
    ``sigma(t_j - e) = sum_k c_k e^k``, ``c_k = (A^T)^k W[a] . G[i] / k!`` with
    ``tau_j = tf - t_j = (a q + i) h``; returns ``(c, e0, t_j)`` with ``e0 = t_j - time``."""
    jr = np.clip(np.rint((tf - times) / h).astype(int), 0, m)
    Wk = W[jr // q]
    Gz = G[jr % q]
    c = np.empty((times.size, n_terms))
    for k in range(n_terms):
        c[:, k] = np.einsum("ij,ij->i", Wk, Gz) / math.factorial(k)
        Wk = Wk @ A
    tj = tf - jr * h
    return c, tj - times, tj


def switching_zeros(A: ArrayLike, B: ArrayLike, lam_f: ArrayLike, tf: float,
                    m: int | None = None) -> tuple[int, NDArray[np.float64],
                                                   NDArray[np.float64]]:
    """Zeros of ``sigma`` in ``(0, tf)``, polished to round-off, and the first control sign.

    Parameters
    ----------
    A, B : array_like
        The plant.
    lam_f : array_like
        Final costate.
    tf : float
        Final time.
    m : int, optional
        Grid intervals (default :func:`grid_points`).

    Returns
    -------
    first_sign : int
        ``-sign(sigma)`` on the first arc (``+1`` if ``sigma`` vanishes identically).
    zeros : ndarray
        Ascending zeros (switch times).
    slopes : ndarray
        ``sigma'`` at each zero.
    """
    A, b = as_system(A, B)
    return _switching_zeros(A, b, np.asarray(lam_f, float), float(tf), m or grid_points(A, tf),
                            ModalFlow.of(A, b))


def _polish_modal(flow, A, lam, tf, h, raw, near, t0=0.0):
    """Newton on the exact sigma of a modal plant (closed form, no Taylor series): the
    extrema near zero first (two more root guesses where one crosses), then every root
    (``t0 + h k``: the grid the guesses come from)."""
    l1 = A.T @ lam
    l2 = A.T @ l1

    def sig(tt):  # sigma, d sigma / dt, d^2 sigma / dt^2
        V = flow.impulse(tf - tt)
        return V @ lam, -(V @ l1), V @ l2

    if near.size:
        s_grid = sig(t0 + h * np.rint((near - t0) / h))[0]  # at the nearest grid point
        x = near.copy()
        act = np.arange(x.size)
        for _ in range(8):  # Newton on sigma' = 0 (converged points leave the active set)
            _, d1, d2 = sig(x[act])
            with np.errstate(divide="ignore", invalid="ignore"):
                de = np.clip(np.where(d2 != 0, d1 / d2, 0.0), -h, h)
            x[act] -= de
            act = act[np.abs(de) > 2e-14 * tf]
            if not act.size:
                break
        f, _, d2 = sig(x)
        cross = (f * s_grid < 0) & (f * d2 < 0)  # the extremum is across zero from the grid
        with np.errstate(divide="ignore", invalid="ignore"):
            half = np.sqrt(np.where(cross, -2 * f / d2, 0.0))
        raw = np.sort(np.concatenate([raw, (x - half)[cross], (x + half)[cross]]))
        raw = raw[(raw > 0) & (raw < tf)]
    z = raw.copy()
    done = 2e-14 * tf  # a switch-time error far below the costate search's floor
    act = np.arange(z.size)
    for _ in range(8):  # a root whose step fell below the floor leaves the active set
        f, d1, _ = sig(z[act])
        with np.errstate(divide="ignore", invalid="ignore"):
            de = np.clip(np.where(d1 != 0, f / d1, 0.0), -h, h)
        z[act] -= de
        act = act[np.abs(de) > done]  # quadratic convergence: its next step is far smaller
        if not act.size:
            break
    return z, sig(z)[1]


def _modal_grid(flow, A, lam, tau0, h, m):
    """``sigma`` and ``sigma'`` of a modal plant at ``tau = tau0 + h j``, ``j = 0..m``
    (``tau = tf - t``), as ``W[a] . G[i]`` with ``j = a q + i`` (see :func:`_sigma_grid`);
    returned in ascending ``t``."""
    q = max(1, math.isqrt(m + 1))
    na = -(-(m + 1) // q)
    G = flow.impulse(h * np.arange(q))
    W = flow.adjoint(lam, tau0 + (q * h) * np.arange(na))
    sig = (W @ G.T).reshape(-1)[: m + 1]
    dsig = -(W @ (G @ A.T).T).reshape(-1)[: m + 1]
    return sig[::-1].copy(), dsig[::-1].copy()


def _switching_zeros_modal(A, lam, tf, m, flow):
    """:func:`switching_zeros` of a modal plant: only on the window where sigma can vanish.

    Outside :meth:`~slewopt.ocp.modalflow.ModalFlow.zero_window` the rigid line of sigma
    exceeds the sum of the flexible modes' amplitudes, so sigma has no zero there (a proof,
    not a sample); the window is sampled with the spacing ``tf / m`` of the full grid.
    """
    h = tf / m
    s0 = float(flow.impulse([tf])[0] @ lam)  # sigma(0)
    win = flow.zero_window(lam, tf)
    if win is None:
        return (-int(np.sign(s0)) or 1), np.empty(0), np.empty(0)
    lo, hi = max(win[0] - 2 * h, 0.0), min(win[1] + 2 * h, tf)
    if lo == 0.0 and hi == tf:
        mw, scale = m, 0.0
    else:
        mw, scale = max(8, math.ceil((hi - lo) / h)), float(np.sum(flow.sigma_envelope(lam)[2]))
    hw = (hi - lo) / mw
    s, ds = _modal_grid(flow, A, lam, tf - hi, hw, mw)
    t = lo + hw * np.arange(mw + 1)
    raw, near = _hermite_roots(t, s, ds, scale)
    raw = raw[(raw > 0) & (raw < tf)]
    near = near[(near > 0) & (near < tf)]
    z, slopes = _polish_modal(flow, A, lam, tf, hw, raw, near, lo)
    return _first_sign(np.r_[0.0, t], np.r_[s0, s], tf, z, slopes)


def _switching_zeros(A, b, lam, tf, m, flow):
    """:func:`switching_zeros` with the plant checked and its modal flow (or ``None``) given."""
    if flow is not None:
        return _switching_zeros_modal(A, lam, tf, m, flow)
    t, s, ds, W, G, q, h = _sigma_grid(A, b, lam, tf, m, flow)
    raw, near = _hermite_roots(t, s, ds)
    raw = raw[(raw > 0) & (raw < tf)]
    near = near[(near > 0) & (near < tf)]
    krylov_terms = 26
    if near.size:  # exact extremum of sigma there: two more root guesses where it crosses
        c, e, tj = _taylor(A, W, G, q, h, tf, m, near, krylov_terms)
        powers = np.arange(krylov_terms)
        for _ in range(8):  # Newton on sigma' = 0
            pw = e[:, None] ** powers
            d1 = np.einsum("ij,ij->i", c[:, 1:], powers[1:] * pw[:, :-1])
            d2 = np.einsum("ij,ij->i", c[:, 2:], (powers[2:] * (powers[2:] - 1)) * pw[:, :-2])
            with np.errstate(divide="ignore", invalid="ignore"):
                de = np.where(d2 != 0, d1 / d2, 0.0)
            e = e - np.clip(de, -h, h)
        pw = e[:, None] ** powers
        f = np.einsum("ij,ij->i", c, pw)
        d2 = np.einsum("ij,ij->i", c[:, 2:], (powers[2:] * (powers[2:] - 1)) * pw[:, :-2])
        cross = (f * c[:, 0] < 0) & (f * d2 < 0)  # the extremum is across zero from t_j
        with np.errstate(divide="ignore", invalid="ignore"):
            half = np.sqrt(np.where(cross, -2 * f / d2, 0.0))
        x = tj - e
        raw = np.sort(np.concatenate([raw, (x - half)[cross], (x + half)[cross]]))
        raw = raw[(raw > 0) & (raw < tf)]
    # Newton on the Taylor series of the exact sigma about the nearest grid point t_j:
    # sigma(t_j - e) = lam^T expm(A tau_j) expm(A e) b = sum_k c_k e^k,
    # c_k = (A^T)^k W[a] . G[i] / k!  with tau_j = tf - t_j = (a q + i) h.
    n_terms = krylov_terms
    c, e, tj = _taylor(A, W, G, q, h, tf, m, raw, n_terms)
    powers = np.arange(n_terms)
    for _ in range(8):
        pw = e[:, None] ** powers
        f = np.einsum("ij,ij->i", c, pw)
        df = np.einsum("ij,ij->i", c[:, 1:], powers[1:] * pw[:, :-1])
        with np.errstate(divide="ignore", invalid="ignore"):
            de = np.where(df != 0, f / df, 0.0)
        de = np.clip(de, -h, h)
        e = e - de
    pw = e[:, None] ** powers
    slopes = -np.einsum("ij,ij->i", c[:, 1:], powers[1:] * pw[:, :-1])
    return _first_sign(t, s, tf, tj - e, slopes)


def _first_sign(t, s, tf, z, slopes):
    """Sorted, deduplicated zeros in ``(0, tf)`` with their slopes, and the first arc's sign."""
    order = np.argsort(z)
    z, slopes = z[order], slopes[order]
    keep = (z > 0) & (z < tf)
    if z.size > 1:  # a root seen from two adjacent intervals
        keep &= np.concatenate([[True], np.diff(z) > 1e-13 * tf])
    z, slopes = z[keep], slopes[keep]
    nz = np.flatnonzero(s != 0)
    if nz.size == 0:
        return 1, z, slopes
    first = -int(np.sign(s[nz[0]]))
    if z.size and z[0] < t[nz[0]]:
        first = -first  # the first nonzero sample lies after the first zero
    return first, z, slopes


def costate_from_switches(A: ArrayLike, B: ArrayLike, xf: ArrayLike,
                          bang: BangBang) -> tuple[NDArray[np.float64], int, float]:
    """Least-squares ``lambda_f`` with ``sigma(t_i) = 0`` at every switch and ``H(tf) = 0``.

    Returns ``(lambda_f, rank, residual)`` of the linear system (rank ``n`` for a unique one).
    """
    A, b = as_system(A, B)
    n = A.shape[0]
    rows = []
    P = np.eye(n)
    maps = arc_maps(A, b, bang)
    for i in range(bang.n_switches, 0, -1):
        P = P @ maps[i][0]
        rows.append(P @ b)
    rows = rows[::-1]
    rows.append(A @ np.asarray(xf, float) + b * bang.arc_values[-1])
    M = np.array(rows)
    rhs = np.zeros(len(rows))
    rhs[-1] = -1.0
    lam, *_ = np.linalg.lstsq(M, rhs, rcond=None)
    return lam, int(np.linalg.matrix_rank(M)), float(np.linalg.norm(M @ lam - rhs))


def _row_scale(A, b, tf, u_max, m, flow=None) -> NDArray[np.float64]:
    """``1 / (2 u_max tf max_t |expm(A (tf - t)) b|)`` per state: a terminal residual of a state
    then reads as the relative switch-time error that would cause it (the maximum over every
    eighth point of the grid of ``m`` intervals; in closed form for a modal plant)."""
    h = tf / m
    if flow is not None:
        vmax = np.abs(b)
        taus = (8 * h) * np.arange(1, m // 8 + 2)
        for chunk in np.array_split(taus, max(1, taus.size // 8192)):
            vmax = np.maximum(vmax, np.max(np.abs(flow.impulse(chunk)), axis=0))
    else:
        Eh = scipy.linalg.expm(A * (h * 8))
        v = b.copy()
        vmax = np.abs(v)
        for _ in range(m // 8 + 1):
            v = Eh @ v
            vmax = np.maximum(vmax, np.abs(v))
    big = np.max(vmax)
    vmax = np.where(vmax > 1e-14 * big, vmax, big)
    return 1.0 / (2 * u_max * tf * vmax)


@dataclass
class _Point:
    """Everything one evaluation of the extremal control of a costate gives."""

    lam: NDArray[np.float64]
    tf: float
    bang: BangBang
    x_tf: NDArray[np.float64]
    free: NDArray[np.float64]  # expm(A tf) x0
    v0: NDArray[np.float64]  # expm(A tf) b
    V: NDArray[np.float64]  # v_i = expm(A (tf - t_i)) b, one row per switch
    slopes: NDArray[np.float64]

    @property
    def value(self) -> float:
        """``u_max int |sigma| = lambda^T (expm(A tf) x0 - x(tf))``."""
        return float(self.lam @ (self.free - self.x_tf))


def _evaluate(A, b, x0, u_max, lam, tf, m, flow: ModalFlow | None = None) -> _Point:
    first, z, sl = _switching_zeros(A, b, lam, tf, m, flow)
    bang = BangBang(u_max, first, tuple(z), tf)
    if flow is not None:  # modal plant: closed form, vectorized over switches and modes
        x_tf, free, v0, V = flow.bang_bang(x0, bang)
        return _Point(lam, tf, bang, x_tf, free, v0, V, sl)
    maps = arc_maps(A, b, bang)
    x_tf = final_state(x0, maps)
    n = b.size
    V = np.empty((bang.n_switches, n))
    P = np.eye(n)
    for i in range(bang.n_switches, 0, -1):
        P = P @ maps[i][0]
        V[i - 1] = P @ b
    E_tf = P @ maps[0][0]
    return _Point(lam, tf, bang, x_tf, E_tf @ x0, E_tf @ b, V, sl)


def _hessian(pt: _Point) -> NDArray[np.float64]:
    """``d^2 (u_max int |sigma|) / d lambda^2 = -dx(tf)/dlambda = sum 2 u_max v v^T / |sigma'|``."""
    w = 2 * pt.bang.u_max / np.maximum(np.abs(pt.slopes), np.finfo(float).tiny)
    return (pt.V.T * w) @ pt.V


@dataclass(frozen=True)
class ExtremalInfo:
    """How :func:`extremal_min_time` went.

    Attributes
    ----------
    converged : bool
        The terminal residual reached ``tol``.
    residual : float
        Final scaled residual ``max |R (x(tf) - x_f)|`` (a relative switch-time error).
    terminal_error : float
        :func:`~slewopt.ocp.bangbang.terminal_error` of the final control (relative to the slew).
    outer_iterations, inner_iterations : int
        Updates of ``tf`` and Newton steps on the costate.
    history : tuple of (float, float, int)
        ``(tf, reach fraction, number of switches)`` after each update of ``tf``.
    evaluations : int
        Evaluations of the extremal control (zero searches of sigma), trial points included.
    """

    converged: bool
    residual: float
    terminal_error: float
    outer_iterations: int
    inner_iterations: int
    history: tuple[tuple[float, float, int], ...]
    evaluations: int = 0

    @property
    def iterations(self) -> int:
        """Newton steps on the costate (all updates of ``tf``)."""
        return self.inner_iterations


def _reach_fraction(A, b, x0, xf, u_max, lam, tf, m, R, *, tol, max_iter, floor=0.0,
                    patience=3, stuck=10, flow=None, budget=None):
    """``S(tf) = min { u_max int |sigma_lambda| : lambda^T d = -1 }``, ``d = x_f - expm(A tf) x0``:
    the largest fraction of the transfer reachable in ``tf`` (convex duality), by damped,
    regularized Newton in the scaled costate ``mu = lambda / R`` on the hyperplane.

    Stops when the scaled gradient reaches ``tol``, or at the round-off floor: once it is below
    ``floor`` and ``patience`` accepted steps have not halved its best value (near-degenerate
    switch pairs put the floor well above ``tol``; iterating on only redraws round-off), or
    after ``stuck`` such steps at any level (the Newton model blind to a switch pair about to
    be born: a restart from the next ``tf`` with a fresh damping gets past it sooner). At most
    ``budget`` evaluations of the extremal control (every trial point counts).

    Returns ``(point, Newton steps, evaluations)``."""
    Einv = scipy.linalg.expm(A * tf)
    d = xf - Einv @ x0
    ds = d * R  # constraint in mu: mu^T (R d) = -1
    Z = scipy.linalg.null_space(ds[None, :])
    mu_p = -ds / (ds @ ds)
    mu = lam / R
    mu = mu_p + Z @ (Z.T @ mu) if abs(mu @ ds) < 1e-300 else mu / -(mu @ ds)
    pt = _evaluate(A, b, x0, u_max, R * mu, tf, m, flow)
    n_eval = 1
    budget = np.inf if budget is None else budget
    reg = 1e-10
    its = 0
    best_g = np.inf
    stale = 0

    def gnorm(p: _Point) -> float:
        return float(np.max(np.abs(Z.T @ (R * (p.free - p.x_tf)))))
    for _ in range(max_iter):
        its += 1
        g = Z.T @ (R * (pt.free - pt.x_tf))  # gradient in c (mu = mu_p + Z c)
        H = Z.T @ (R[:, None] * _hessian(pt) * R[None, :]) @ Z
        f0 = pt.value
        scale_h = max(float(np.max(np.abs(np.diag(H)), initial=0.0)), 1e-300)
        g_max = float(np.max(np.abs(g)))
        if g_max <= tol:  # scaled like the terminal residual
            break
        if g_max < 0.5 * best_g:
            best_g, stale = g_max, 0
        else:
            stale += 1
        if best_g <= floor and stale >= patience:
            break  # round-off floor
        if stale >= stuck:
            break  # no progress (a switch pair the Newton model cannot see): the caller
            # updates tf and restarts from here
        accepted = False
        while reg < 1e12:
            # Levenberg-Marquardt with a gradient-proportional floor (Yamashita-Fukushima):
            # directions the switches cannot see yet (a new mode's costate) get a step of
            # about 0.3 |mu|, and the floor vanishes as the gradient does (fast local rate)
            lm = reg * scale_h + float(np.linalg.norm(g)) / (0.3 * float(np.linalg.norm(mu)))
            step = -np.linalg.solve(H + lm * np.eye(H.shape[0]), g)
            alpha = 1.0
            while alpha > 1e-4:
                mu_new = mu + alpha * (Z @ step)
                n_eval += 1
                try:
                    cand = _evaluate(A, b, x0, u_max, R * mu_new, tf, m, flow)
                except ValueError:
                    cand = None
                # Armijo on the convex objective; at its round-off level (a decrease of
                # |g|^2 is invisible in f) a decrease of the gradient, the terminal miss
                if cand is not None and (
                        cand.value <= f0 + 1e-4 * alpha * float(g @ step)
                        or (cand.value <= f0 + 1e-13 * abs(f0)
                            and gnorm(cand) < 0.9 * float(np.max(np.abs(g))))):
                    accepted = True
                    break
                alpha *= 0.25
                if n_eval >= budget:
                    break
            if accepted or n_eval >= budget:
                break
            reg *= 100
        if not accepted:
            break
        mu, pt = mu_new, cand
        reg = max(reg / 100, 1e-12) if alpha == 1.0 else reg
    return pt, its, n_eval


@single_threaded
def extremal_min_time(
    A: ArrayLike,
    B: ArrayLike,
    x0: ArrayLike,
    xf: ArrayLike,
    u_max: float,
    lam_guess: ArrayLike,
    tf_guess: float,
    *,
    tol: float = 1e-12,
    accept_tol: float = 1e-9,
    max_outer: int = 40,
    max_inner: int = 60,
    max_evaluations: int = 6000,
    per_period: int = 32,
    progress: Callable[[str], None] | None = None,
) -> tuple[BangBang, NDArray[np.float64], ExtremalInfo]:
    """Minimum time and its extremal control from the costate (no switch structure assumed).

    ``tf`` solves ``S(tf) = 1`` (Newton, ``dS/dtf = u_max |sigma(0)|`` by the envelope theorem),
    where ``S(tf)`` is the largest fraction of the transfer reachable in ``tf``: the minimum of
    the convex function ``u_max int_0^tf |sigma_lambda(t)| dt`` over ``lambda^T d = -1``
    (:func:`_reach_fraction`). Its gradient is the terminal miss of the extremal control and its
    Hessian ``sum_i 2 u_max v_i v_i^T / |sigma'(t_i)|``, so the Newton steps see the whole
    switching function and switch pairs are born and merge as the costate moves.

    Parameters
    ----------
    A, B, x0, xf, u_max
        The plant, the transfer and the bound.
    lam_guess : array_like
        Starting final costate (direction only), e.g. the previous truncation's padded with
        zeros, or an LP dual.
    tf_guess : float
        Starting final time.
    tol : float, optional
        Tolerance on the scaled terminal residual.
    accept_tol : float, optional
        Residual accepted when the iteration stops improving (round-off floor); above it the
        search has failed.
    max_outer, max_inner : int, optional
        Iteration limits.
    max_evaluations : int, optional
        Limit on evaluations of the extremal control (each a zero search of sigma), trial
        points of the line searches included.
    per_period : int, optional
        Grid points per period of the fastest eigenvalue in the zero search.
    progress : callable, optional
        Receives one line per update of ``tf``.

    Returns
    -------
    bang : BangBang
    lam_f : ndarray
        The final costate, normalized by ``H(tf) = 0``.
    info : ExtremalInfo

    Raises
    ------
    CostateShootingError
        If it does not converge (with the history in the message).
    """
    A, b = as_system(A, B)
    x0 = np.asarray(x0, float)
    xf = np.asarray(xf, float)
    say = progress or (lambda _msg: None)
    tf = float(tf_guess)
    m = grid_points(A, tf, per_period)
    flow = ModalFlow.of(A, b)  # a modal plant's arcs in closed form (else one expm per arc)
    R = _row_scale(A, b, tf, u_max, m, flow)
    lam = np.asarray(lam_guess, float)
    history = []
    inner = evaluations = 0
    pt = None
    rn = best_rn = np.inf
    for _ in range(max_outer):
        pt, its, n_eval = _reach_fraction(A, b, x0, xf, u_max, lam, tf, m, R, tol=0.3 * tol,
                                          max_iter=max_inner, floor=0.1 * accept_tol,
                                          flow=flow, budget=max_evaluations - evaluations)
        inner += its
        evaluations += n_eval
        lam = pt.lam
        S = pt.value
        rn = float(np.max(np.abs(R * (pt.x_tf - xf))))
        history.append((tf, S, pt.bang.n_switches))
        say(f"extremal: tf = {tf:.13f} s, reach fraction 1 {S - 1:+.3e}, "
            f"{pt.bang.n_switches} switches, residual {rn:.2e} ({its} Newton steps)")
        if rn <= tol or evaluations >= max_evaluations:
            break
        if len(history) > 3 and rn >= 0.5 * best_rn and rn <= accept_tol:
            break  # round-off floor: no further progress
        best_rn = min(best_rn, rn)
        dS = u_max * abs(float(lam @ pt.v0))
        if not dS > 0:
            break
        dtf = (1.0 - S) / dS
        if rn <= accept_tol and abs(dtf) <= 8 * np.finfo(float).eps * tf:
            break  # tf at round-off and the costate at its floor: nothing left to gain
        tf = tf + dtf
    converged = rn <= accept_tol
    bang = pt.bang
    term = terminal_error(pt.x_tf, x0, xf, bang.tf)
    info = ExtremalInfo(converged=converged, residual=rn, terminal_error=term,
                        outer_iterations=len(history), inner_iterations=inner,
                        history=tuple(history), evaluations=evaluations)
    lam = pt.lam
    h_tf = float(lam @ (A @ xf + b * bang.arc_values[-1]))
    if h_tf < 0:
        lam = lam / -h_tf
    if not converged:
        raise CostateShootingError(
            f"extremal search did not converge: scaled terminal residual {rn:.2e} > "
            f"{accept_tol:.0e} "
            f"after {len(history)} updates of tf, {inner} Newton steps and {evaluations} "
            f"evaluations{' (the limit)' if evaluations >= max_evaluations else ''} "
            f"({bang.n_switches} switches at tf = {bang.tf:.12g} s)")
    return bang, lam, info


def polish_switch_times(A: ArrayLike, B: ArrayLike, x0: ArrayLike, xf: ArrayLike,
                        bang: BangBang, *, max_iter: int = 4,
                        tol: float = 1e-13) -> tuple[BangBang, float, float, int]:
    """Gauss-Newton on ``(t_1, ..., t_N, tf)`` for ``x(tf) = x_f`` from an extremal's switches,
    in closed form for a modal plant (:class:`~slewopt.ocp.modalflow.ModalFlow`).

    The costate search stops at its round-off floor, a scaled residual near 1e-10 that near-
    degenerate switch pairs amplify to a terminal error of ~1e-8 of the slew at 30 modes; with
    the switch structure known the terminal map is smooth and these steps (minimum norm:
    ``N + 1`` unknowns for ``n`` equations, ``dx/dt_i = -(u_i - u_(i-1)) expm(A (tf - t_i)) b``,
    ``dx/dtf = A x(tf) + b u(tf)``, rows weighted by :func:`~slewopt.ocp.bangbang.state_weights`)
    bring it to round-off, moving the switches by about 1e-10 s. A step that would reorder the
    switches or does not reduce the error is not taken.

    Returns
    -------
    bang : BangBang
        The polished control (``bang`` itself when the plant is not modal).
    before, after : float
        :func:`~slewopt.ocp.bangbang.terminal_error` before and after.
    steps : int
        Gauss-Newton steps taken.
    """
    A, b = as_system(A, B)
    x0 = np.asarray(x0, float)
    xf = np.asarray(xf, float)
    flow = ModalFlow.of(A, b)
    if flow is None:
        return bang, math.nan, math.nan, 0
    w = state_weights(x0, xf, bang.tf)

    def residual(bb: BangBang):
        x_tf, _, _, V = flow.bang_bang(x0, bb)
        return x_tf, V, w * (x_tf - xf)

    x_tf, V, r = residual(bang)
    before = err = float(np.linalg.norm(r))
    steps = 0
    for _ in range(max_iter):
        if err <= tol or bang.n_switches == 0:
            break
        u = bang.arc_values
        J = np.column_stack([-(np.diff(u)[:, None] * V).T, A @ x_tf + b * u[-1]])
        step = np.linalg.lstsq(w[:, None] * J, -r, rcond=1e-12)[0]
        times = np.asarray(bang.switch_times) + step[:-1]
        tf = bang.tf + step[-1]
        if not (times[0] > 0 and times[-1] < tf and np.all(np.diff(times) > 0)):
            break
        cand = bang.with_times(times, tf)
        x_c, V_c, r_c = residual(cand)
        e_c = float(np.linalg.norm(r_c))
        if not e_c < err:
            break
        bang, x_tf, V, r, err = cand, x_c, V_c, r_c, e_c
        steps += 1
    return bang, before, err, steps
