"""Exact minimum-time bang-bang slews of a linear plant: switch-time refinement and certificate.

For ``x' = A x + B u`` with ``|u| <= u_max`` and a fixed target, Pontryagin's principle makes the
minimum-time control bang-bang, ``u = -u_max sign(sigma)`` with the switching function
``sigma(t) = lambda(t)^T B`` and the costate ``lambda' = -A^T lambda``. Once the switch structure
(first sign and number of switches) is known, the problem is finite dimensional:

* :func:`propagate` maps the switch times and ``tf`` to ``x(tf)`` *exactly* (one matrix
  exponential of the augmented matrix ``[[A, B u], [0, 0]]`` per constant arc), and
  :func:`terminal_jacobian` gives its exact derivatives (both in :mod:`slewopt.ocp.bangbang`,
  with :class:`BangBang`);
* :func:`refine_switch_times` (this module) solves ``x(tf) = x_f`` for ``(t_1, ..., t_N, tf)``
  by damped Gauss-Newton, to round-off;
* :func:`certify` (:mod:`slewopt.ocp.certificate`) reconstructs the costate from the switch
  conditions and checks every necessary condition of the principle, with the terminal state
  recomputed by an independent integrator (:func:`scipy.integrate.solve_ivp`).

A starting guess comes from :func:`lp_min_time` (:mod:`slewopt.ocp.gridlp`): the minimum time
of a fine zero-order-hold grid, from linear programs (the grid problem is a restriction of the
continuous one, so its feasible times are upper bounds of the true minimum time), whose dual is
a discrete costate that gives the switch structure.

States are assumed to be laid out as ``x = (positions, velocities)`` (as in
:class:`slewopt.model.modal.ModalModel`) for the relative error measure: position errors are
divided by the size of the slew ``D = |q_f - q_0|`` and velocity errors by ``D / tf``.

This module re-exports the public names of :mod:`~slewopt.ocp.bangbang`,
:mod:`~slewopt.ocp.certificate` and :mod:`~slewopt.ocp.gridlp`, so the whole toolset stays
importable from here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slewopt.ocp.bangbang import (
    BangBang,
    arc_maps,
    as_system,
    final_state,
    propagate,
    state_weights,
    switch_jacobian,
    terminal_error,
    terminal_jacobian,
)
from slewopt.ocp.certificate import Certificate, certify
from slewopt.ocp.gridlp import GridMinTime, lp_min_time

__all__ = [
    "BangBang",
    "Certificate",
    "GridMinTime",
    "RefinementInfo",
    "SwitchRefinementError",
    "certify",
    "lp_min_time",
    "propagate",
    "refine_switch_times",
    "state_weights",
    "terminal_error",
    "terminal_jacobian",
]


class SwitchRefinementError(RuntimeError):
    """The switch-time refinement failed: switches collapsed or crossed, or no convergence."""


# --------------------------------------------------------------------------------------------
# Refinement of the switch times
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RefinementInfo:
    """How :func:`refine_switch_times` went.

    Attributes
    ----------
    converged : bool
        The scaled terminal residual reached ``tol``.
    residual : float
        Final scaled (relative) terminal residual ``|W (x(tf) - x_f)|``.
    iterations : int
        Gauss-Newton iterations done.
    n_equations, n_unknowns : int
        ``2k`` (state dimension) and ``N + 1``; the system is square when equal, least squares
        (overdetermined) or minimum-norm (underdetermined) otherwise.
    jacobian_rank : int
        Numerical rank of the scaled Jacobian at the solution.
    min_gap : float
        Shortest arc at the solution [s].
    history : tuple of float
        Scaled residual before each iteration, and the final one.
    """

    converged: bool
    residual: float
    iterations: int
    n_equations: int
    n_unknowns: int
    jacobian_rank: int
    min_gap: float
    history: tuple[float, ...]


def _order_violations(z: NDArray[np.float64], min_gap: float) -> list[str]:
    """Descriptions of the arcs of ``z = (t_1..t_N, tf)`` shorter than ``min_gap``."""
    t = np.concatenate([[0.0], z])
    n = z.size - 1
    out = []
    for j in range(n + 1):
        if t[j + 1] - t[j] <= min_gap:
            a = "t=0" if j == 0 else f"switch {j} (t = {t[j]:.9g} s)"
            c = "tf" if j == n else f"switch {j + 1}"
            c += f" (t = {t[j + 1]:.9g} s)"
            out.append(f"{a} and {c}")
    return out


def refine_switch_times(
    A: ArrayLike,
    B: ArrayLike,
    x0: ArrayLike,
    xf: ArrayLike,
    u_max: float,
    first_sign: int,
    t_guess: Sequence[float],
    tf_guess: float,
    *,
    tol: float = 1e-13,
    max_iter: int = 50,
    min_gap: float = 1e-9,
    max_crossing: int = 3,
    allow_residual: bool = False,
) -> tuple[BangBang, RefinementInfo]:
    """Solve ``x(tf) = x_f`` for the switch times and final time of a bang-bang control.

    Damped Gauss-Newton on the exact map of :func:`propagate` with the exact Jacobian of
    :func:`terminal_jacobian`, equations scaled by :func:`state_weights` (so ``tol`` is
    relative to the slew). Unknowns ``(t_1, ..., t_N, tf)``: ``N + 1`` of them against ``n``
    equations, a Newton solve when ``N = n - 1``, least squares otherwise (minimum-norm steps
    when underdetermined). Each step is halved until the switches stay ordered inside
    ``(0, tf)`` and the residual decreases; the refinement raises rather than return a
    collapsed structure or a point that misses the target.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n,) or (n, 1)
    x0, xf : array_like, shape (n,)
        Initial and target states.
    u_max : float
        Control bound.
    first_sign : int
        Sign of the first arc, ``+1`` or ``-1``.
    t_guess : sequence of float
        Initial switch times, strictly increasing inside ``(0, tf_guess)``.
    tf_guess : float
        Initial final time [s].
    tol : float, optional
        Scaled-residual tolerance.
    max_iter : int, optional
        Iteration limit.
    min_gap : float, optional
        Shortest admissible arc, relative to ``tf``; shorter means two switches collapsed.
    max_crossing : int, optional
        Give up when the full Gauss-Newton step would make switches cross (or collapse, or
        leave ``(0, tf)``) this many iterations in a row: the iteration is then being dragged
        towards another switch structure.
    allow_residual : bool, optional
        Return (with ``info.converged = False``) a least-squares solution whose residual stays
        above ``tol`` instead of raising; for studying wrong switch structures.

    Returns
    -------
    bang : BangBang
        The refined control.
    info : RefinementInfo

    Raises
    ------
    SwitchRefinementError
        If switches collapse or cross (naming them), the iteration stalls or runs out of
        iterations above ``tol`` (unless ``allow_residual``).
    ValueError
        For inadmissible arguments.
    """
    A, b = as_system(A, B)
    x0 = np.asarray(x0, float)
    xf = np.asarray(xf, float)
    template = BangBang(u_max, first_sign, tuple(t_guess), tf_guess)  # validates the guess
    z = np.array([*template.switch_times, template.tf])
    n_unk = z.size
    w = state_weights(x0, xf, template.tf)
    scale = template.tf

    def evaluate(z: NDArray[np.float64]):
        bang = template.with_times(z[:-1], z[-1])
        maps = arc_maps(A, b, bang)
        x_tf = final_state(x0, maps)
        return w * (x_tf - xf), (bang, maps, x_tf)

    def jacobian(state) -> NDArray[np.float64]:
        return w[:, None] * switch_jacobian(A, b, *state) * scale

    r, state = evaluate(z)
    rn = float(np.linalg.norm(r))
    history = [rn]
    it = 0
    stalled = False
    crossing_streak = 0
    while rn > tol and it < max_iter:
        it += 1
        step = -scale * np.linalg.lstsq(jacobian(state), r, rcond=None)[0]
        alpha = 1.0
        accepted = False
        crossing: list[str] = []
        while alpha >= 2.0**-24:
            z_new = z + alpha * step
            bad = _order_violations(z_new, min_gap * z_new[-1])
            if bad:
                crossing = crossing or bad
            else:
                r_new, state_new = evaluate(z_new)
                rn_new = float(np.linalg.norm(r_new))
                if rn_new < rn:
                    accepted = True
                    break
            alpha *= 0.5
        crossing_streak = crossing_streak + 1 if crossing else 0
        if crossing and (not accepted or crossing_streak >= max_crossing):
            raise SwitchRefinementError(
                f"switch refinement ({n_unk - 1} switches, first sign {first_sign:+d}): at "
                f"iteration {it} (scaled residual {rn:.3e}) the full Gauss-Newton step makes "
                f"{'; '.join(crossing)} cross or collapse (times after that step)"
                + (f", for {crossing_streak} consecutive iterations" if accepted else
                   ", and no shorter step reduces the residual while keeping them ordered")
                + "; the guess is too far off or the switch structure is wrong"
            )
        if not accepted:
            stalled = True
            break
        progress = rn - rn_new
        z, r, rn, state = z_new, r_new, rn_new, state_new
        history.append(rn)
        if (alpha * np.linalg.norm(step) <= 4 * np.finfo(float).eps * scale
                or progress <= 1e-12 * (rn + progress)):
            stalled = True  # a least-squares minimum (or round-off)
            break
    bang = state[0]
    rank = int(np.linalg.matrix_rank(jacobian(state)))
    gaps = np.diff(np.concatenate([[0.0], z]))
    converged = rn <= tol
    if not converged and not allow_residual:
        why = "stalled" if stalled else f"did not converge in {max_iter} iterations"
        raise SwitchRefinementError(
            f"switch refinement ({n_unk - 1} switches, first sign {first_sign:+d}, "
            f"{x0.size} equations) {why} at scaled terminal residual {rn:.3e} > tol = "
            f"{tol:.1e} (tf = {z[-1]:.9g} s, shortest arc {gaps.min():.3e} s); the switch "
            f"structure cannot meet the target or the guess is too far off"
        )
    info = RefinementInfo(
        converged=converged, residual=rn, iterations=it, n_equations=x0.size,
        n_unknowns=n_unk, jacobian_rank=rank, min_gap=float(gaps.min()),
        history=tuple(history),
    )
    return bang, info
