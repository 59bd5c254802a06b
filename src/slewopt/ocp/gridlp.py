"""Minimum time of the fixed-grid (zero-order-hold) problem, from linear programs.

:func:`lp_min_time` gives a coarse solution independent of the switch structure: the grid
problem is a restriction of the continuous one, so its feasible times are upper bounds of the
true minimum time, and the linear program's dual is a discrete costate that gives the switch
structure (a starting guess for :func:`slewopt.ocp.switching.refine_switch_times`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from slewopt.ocp.bangbang import arc_map, as_system, expm_grid, state_weights

__all__ = ["GridMinTime", "lp_costate", "lp_min_time"]


# --------------------------------------------------------------------------------------------
# Coarse independent solution: fixed-grid linear programs
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GridMinTime:
    """Minimum time of the zero-order-hold grid problem (:func:`lp_min_time`).

    Attributes
    ----------
    tf_feasible : float
        Smallest ``tf`` found feasible on the grid: an upper bound of the true minimum time
        (up to the linear program's feasibility tolerance, about 1e-9 relative), above it by
        ``O(dt^2)``.
    tf_infeasible : float
        Largest ``tf`` found infeasible on the grid (``tf_feasible - tf_infeasible`` is the
        root-finding accuracy, not the grid's).
    n_steps : int
        Number of equal steps.
    t : ndarray, shape (n_steps + 1,)
        Step edges on ``[0, tf_feasible]``.
    u : ndarray, shape (n_steps,)
        The grid control at ``tf_feasible``.
    first_sign : int
        Sign of the first arc of the switching function's control.
    switch_guess : tuple of float
        Zeros of the switching function ``y^T expm(A (tf - t)) B`` built from the linear
        program's dual ``y`` at ``tf_feasible``: a guess for :func:`refine_switch_times`.
    n_lp : int
        Linear programs solved.
    """

    tf_feasible: float
    tf_infeasible: float
    n_steps: int
    t: NDArray[np.float64] = field(repr=False)
    u: NDArray[np.float64] = field(repr=False)
    first_sign: int
    switch_guess: tuple[float, ...]
    n_lp: int

    @property
    def dt(self) -> float:
        """Step length at ``tf_feasible`` [s]."""
        return self.tf_feasible / self.n_steps


def _grid_columns(A: NDArray[np.float64], b: NDArray[np.float64], tf: float,
                  n_steps: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``Phi(tf)`` and the columns ``G_j = expm(A (tf - t_{j+1})) int_0^h expm(A s) B ds``."""
    h = tf / n_steps
    Phi_h, g_h = arc_map(A, b, h, 1.0)
    E = expm_grid(A, np.arange(n_steps) * h)  # expm(A i h), i = 0..m-1
    G = (E @ g_h)[::-1].T  # step j is followed by m - 1 - j steps
    return E[-1] @ Phi_h, G


def _max_reach(A: NDArray[np.float64], b: NDArray[np.float64], x0: NDArray[np.float64],
               xf: NDArray[np.float64], u_max: float, tf: float,
               n_steps: int) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Largest ``s`` with ``x(tf) - Phi x0 = s (xf - Phi x0)`` reachable on the grid.

    Returns ``s``, the grid control and the dual direction ``y`` (in state units) with
    ``u_j = u_max sign(y^T G_j)`` wherever the control saturates.
    """
    w = state_weights(x0, xf, tf)
    Phi, G = _grid_columns(A, b, tf, n_steps)
    d = w * (xf - Phi @ x0)
    Aeq = np.hstack([w[:, None] * G * u_max, -d[:, None]])
    c = np.zeros(n_steps + 1)
    c[-1] = -1.0
    res = scipy.optimize.linprog(
        c, A_eq=Aeq, b_eq=np.zeros(d.size), bounds=[(-1.0, 1.0)] * n_steps + [(None, None)],
        method="highs",
    )
    if res.status != 0:
        raise RuntimeError(f"lp_min_time: linprog failed at tf = {tf:.6g} s: {res.message}")
    u = res.x[:n_steps]
    y = w * np.asarray(res.eqlin.marginals, float)
    sig = y @ G
    y = y * (1.0 if np.sum(u * sig) >= 0 else -1.0)
    return float(res.x[-1]), u * u_max, y


def _sigma_zeros(A: NDArray[np.float64], b: NDArray[np.float64], y: NDArray[np.float64],
                 tf: float, n_points: int) -> tuple[int, tuple[float, ...]]:
    """Sign of the first arc and the sign changes of ``y^T expm(A (tf - t)) b`` on ``(0, tf)``."""
    t = np.linspace(0.0, tf, n_points)
    sig = expm_grid(A, tf - t[::-1])[::-1] @ b @ y

    nz = np.flatnonzero(sig != 0)
    if nz.size == 0:
        raise RuntimeError("lp_min_time: the dual switching function vanishes identically")
    s = np.sign(sig[nz])
    zeros = []
    for i in np.flatnonzero(s[:-1] != s[1:]):  # linear interpolation: a guess to be refined
        lo, hi = t[nz[i]], t[nz[i + 1]]
        s_lo, s_hi = sig[nz[i]], sig[nz[i + 1]]
        zeros.append(float(lo + (hi - lo) * s_lo / (s_lo - s_hi)))
    return int(s[0]), tuple(zeros)


def lp_min_time(
    A: ArrayLike,
    B: ArrayLike,
    x0: ArrayLike,
    xf: ArrayLike,
    u_max: float,
    n_steps: int = 2000,
    *,
    tf_guess: float = 1.0,
    rtol: float = 1e-7,
    max_lp: int = 80,
) -> GridMinTime:
    """Minimum time of the fixed-grid problem (coarse, independent of the switch structure).

    For a trial ``tf``, a linear program (HiGHS, :func:`scipy.optimize.linprog`) finds the
    largest fraction ``s`` of the transfer ``x0 -> xf`` that ``n_steps`` zero-order-hold steps
    with ``|u| <= u_max`` reach exactly (exact discretization, rows scaled by
    :func:`state_weights`); the grid minimum time solves ``s(tf) = 1`` (Brent's method on
    ``sqrt(s) - 1``, after a few rigid-body updates ``tf <- tf / sqrt(s)``). By convexity of
    the reachable set, ``s >= 1`` means the target itself is reachable, and piecewise-constant
    controls are admissible in the continuous problem, so ``tf_feasible`` bounds the true
    minimum time from above (the gap is of the order of the step). The linear program's dual at
    ``tf_feasible`` is a discrete costate; the zeros of its switching function give the switch
    structure and times for :func:`refine_switch_times`.

    Parameters
    ----------
    A, B, x0, xf, u_max
        As in :func:`refine_switch_times`.
    n_steps : int, optional
        Number of equal steps.
    tf_guess : float, optional
        Starting trial time [s].
    rtol : float, optional
        Relative accuracy of the root in ``tf``.
    max_lp : int, optional
        Limit on the number of linear programs.

    Returns
    -------
    GridMinTime

    Raises
    ------
    RuntimeError
        If a linear program fails or the limit is reached.
    """
    A, b = as_system(A, B)
    x0 = np.asarray(x0, float)
    xf = np.asarray(xf, float)
    if not (math.isfinite(tf_guess) and tf_guess > 0):
        raise ValueError(f"tf_guess = {tf_guess!r}: must be a finite number > 0")
    evals: dict[float, tuple[float, NDArray[np.float64], NDArray[np.float64]]] = {}

    def reach(tf: float) -> float:
        if tf not in evals:
            if len(evals) >= max_lp:
                raise RuntimeError(f"lp_min_time: more than {max_lp} linear programs")
            evals[tf] = _max_reach(A, b, x0, xf, u_max, tf, n_steps)
        return evals[tf][0]

    def f(tf: float) -> float:
        return math.sqrt(max(reach(tf), 0.0)) - 1.0

    # Bracket the root: one rigid-body update tf <- tf / sqrt(s) (exact for a double
    # integrator), then secant steps on sqrt(s) - 1, nudged past the root.
    t_a = float(tf_guess)
    f_a = f(t_a)
    s_a = f_a + 1.0
    t_b = t_a / s_a if s_a > 0 else 2 * t_a
    f_b = f(t_b)
    for _ in range(max_lp):
        if f_a * f_b <= 0 and (f_a < 0 or f_b < 0):
            break
        slope = (f_b - f_a) / (t_b - t_a) if t_b != t_a else 0.0
        t_new = t_b - f_b / slope if slope > 0 else t_b * (1.5 if f_b < 0 else 2 / 3)
        t_new += math.copysign(1e-4 * abs(t_new - t_b) + 1e-9 * t_b, -f_b)
        t_new = min(max(t_new, t_b / 2), 2 * t_b)
        t_a, f_a, t_b, f_b = t_b, f_b, t_new, f(t_new)
    else:
        raise RuntimeError("lp_min_time: could not bracket the grid minimum time")
    lo, hi = sorted((t_a, t_b))
    if hi > lo:
        scipy.optimize.brentq(f, lo, hi, xtol=0.25 * rtol * lo, rtol=4 * np.finfo(float).eps)
    feasible = [t for t, v in evals.items() if v[0] >= 1.0]
    infeasible = [t for t, v in evals.items() if v[0] < 1.0]
    tf_hi = min(feasible)
    tf_lo = max((t for t in infeasible if t < tf_hi), default=0.0)
    _, u, y = evals[tf_hi]
    first, switches = _sigma_zeros(A, b, y, tf_hi, 4 * n_steps + 1)
    return GridMinTime(
        tf_feasible=tf_hi, tf_infeasible=tf_lo, n_steps=n_steps,
        t=np.linspace(0.0, tf_hi, n_steps + 1), u=u, first_sign=first,
        switch_guess=switches, n_lp=len(evals),
    )


def lp_costate(A: ArrayLike, B: ArrayLike, x0: ArrayLike, xf: ArrayLike, u_max: float,
               tf: float, n_steps: int = 2000) -> tuple[float, NDArray[np.float64]]:
    """One fixed-grid linear program at ``tf``: the reachable fraction and a costate guess.

    Returns ``(s, lambda_f)``: the largest fraction ``s`` of the transfer the grid reaches in
    ``tf`` and the dual direction as a final costate in the convention of
    :mod:`slewopt.ocp.extremal` (``u = -u_max sign(lambda_f^T expm(A (tf - t)) B)``), a seed
    for :func:`~slewopt.ocp.extremal.extremal_min_time` that assumes no switch structure.
    """
    A, b = as_system(A, B)
    s, _, y = _max_reach(A, b, np.asarray(x0, float), np.asarray(xf, float), u_max, tf,
                         n_steps)
    return s, -y
