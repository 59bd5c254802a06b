"""Pontryagin certificate of a bang-bang minimum-time control of a linear plant.

:func:`certify` reconstructs the costate from the switch conditions and checks every necessary
condition of the principle, with the terminal state recomputed by an independent integrator
(:func:`scipy.integrate.solve_ivp`); the result is a :class:`Certificate`. The method is
described in :mod:`slewopt.ocp.switching`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.integrate
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from slewopt.ocp.bangbang import BangBang, as_system, expm_grid, state_weights, terminal_error

__all__ = ["Certificate", "certify"]


# --------------------------------------------------------------------------------------------
# Pontryagin certificate
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Certificate:
    """Pontryagin certificate of a bang-bang minimum-time control (see :func:`certify`).

    Attributes
    ----------
    certified : bool
        Every check passed.
    reasons : tuple of str
        What failed (empty when certified).
    terminal_error : float
        ``|W (x(tf) - x_f)|`` (:func:`state_weights`, relative to the slew) with ``x(tf)`` from
        :func:`scipy.integrate.solve_ivp` (DOP853), restarted at each switch.
    max_switching_residual : float
        ``max_i |sigma(t_i)| / max_t |sigma(t)|``.
    sign_ok : bool
        ``u = -u_max sign(sigma)`` on every arc, with margin.
    sign_margin : float
        Smallest ``-u sigma / (u_max max|sigma|)`` inside the arcs: about 0 (the points next to
        the switches, where ``sigma`` passes through 0) when the sign is right, clearly negative
        when it is wrong somewhere.
    hamiltonian_residual : float
        ``max |H|`` along the trajectory, ``H = 1 + lambda^T (A x + B u)`` with ``x`` and
        ``lambda`` from the independent integrator.
    costate_final : ndarray
        ``lambda(tf)``.
    costate_residual : float
        Relative residual of the (least-squares) linear system for ``lambda(tf)``.
    costate_rank : int
        Its numerical rank (``n`` for a unique costate).
    t : ndarray
        Uniform time grid on ``[0, tf]``.
    sigma : ndarray
        ``sigma(t)`` on the grid.
    t_hamiltonian : ndarray
        The independent integrator's step times (each arc's ends included).
    hamiltonian : ndarray
        ``H`` there, from the integrated state and costate.
    x_final : ndarray
        Independently integrated ``x(tf)``.
    """

    certified: bool
    reasons: tuple[str, ...]
    terminal_error: float
    max_switching_residual: float
    sign_ok: bool
    sign_margin: float
    hamiltonian_residual: float
    costate_final: NDArray[np.float64]
    costate_residual: float
    costate_rank: int
    t: NDArray[np.float64] = field(repr=False)
    sigma: NDArray[np.float64] = field(repr=False)
    t_hamiltonian: NDArray[np.float64] = field(repr=False)
    hamiltonian: NDArray[np.float64] = field(repr=False)
    x_final: NDArray[np.float64] = field(repr=False)


def certify(
    A: ArrayLike,
    B: ArrayLike,
    x0: ArrayLike,
    xf: ArrayLike,
    bang: BangBang,
    *,
    n_grid: int = 20001,
    terminal_tol: float = 1e-8,
    switching_tol: float = 1e-8,
    hamiltonian_tol: float = 1e-8,
    sign_tol: float = 1e-9,
    rtol: float = 1e-12,
) -> Certificate:
    """Check Pontryagin's necessary conditions for ``bang`` to be the minimum-time control.

    With the switch times known, the final costate ``lambda_f`` (``n`` unknowns) solves the
    linear system

    * ``sigma(t_i) = lambda_f^T expm(A (tf - t_i)) B = 0`` at every switch,
    * ``H(tf) = 1 + lambda_f^T (A x_f + B u(tf-)) = 0`` (free final time, autonomous problem,
      normal multiplier ``lambda_0 = 1``, so ``H = 0`` throughout),

    solved by least squares when not square (its residual and rank are reported). Then, with
    ``lambda(t) = expm(A^T (tf - t)) lambda_f`` and ``sigma = lambda^T B`` on a uniform grid,
    the certificate holds when

    * ``u = -u_max sign(sigma)`` on every arc: ``-u sigma`` is nowhere below
      ``-sign_tol max|sigma|`` on the grid (plus seven direct samples per arc, so arcs shorter
      than the grid spacing are tested too), and each arc has points where it exceeds
      ``sign_tol max|sigma|`` (so none is singular); the tolerance only absorbs round-off in
      the immediate neighbourhood of the switches, where ``sigma`` passes through 0;
    * ``sigma`` vanishes at the switches, ``max|sigma(t_i)| / max|sigma| <= switching_tol``;
    * ``H = 0`` along the trajectory, ``max|H| <= hamiltonian_tol`` over the steps of an
      independent integrator (:func:`scipy.integrate.solve_ivp`, DOP853, ``rtol``, restarted
      at each switch) of the state and, alongside, the costate from
      ``lambda(0) = expm(A^T tf) lambda_f``;
    * the terminal state from that integrator meets the target, relative error
      (:func:`terminal_error`) ``<= terminal_tol``.

    Sufficiency: for the linear time-optimal problem ``x' = A x + B u``, ``|u| <= u_max``, with
    ``(A, B)`` controllable (single input, so the system is *normal*) and a target that is an
    equilibrium (a rest state, ``A x_f = 0``, so that ``x - x_f`` obeys the same equation with
    the origin as target), these conditions are also sufficient: an extremal control that
    reaches the target is the unique time-optimal control (Pontryagin et al. 1962, Ch. III;
    Lee & Markus 1967, Ch. 2). Both assumptions are checked (controllability by the
    Popov-Belevitch-Hautus test), and a failure is a reason; a certified result is therefore
    the true minimum time, not just a candidate.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n,) or (n, 1)
    x0, xf : array_like, shape (n,)
        Initial and target states.
    bang : BangBang
        The candidate control.
    n_grid : int, optional
        Points of the uniform grid on ``[0, tf]``.
    terminal_tol, switching_tol, hamiltonian_tol, sign_tol : float, optional
        Acceptance thresholds (see above).
    rtol : float, optional
        Relative tolerance of the independent integrator (the absolute tolerances are
        ``rtol / 100`` times the state scales ``1 / w`` of :func:`state_weights`).

    Returns
    -------
    Certificate
    """
    A, b = as_system(A, B)
    x0 = np.asarray(x0, float)
    xf = np.asarray(xf, float)
    n = A.shape[0]
    tf = bang.tf
    ts = np.asarray(bang.switch_times)
    u_arc = bang.arc_values
    reasons: list[str] = []

    # Assumptions of the sufficiency theorem.
    scale_ab = max(np.linalg.norm(A, 2), np.linalg.norm(b), np.finfo(float).tiny)
    pbh = min(
        np.linalg.svd(np.column_stack([A - mu * np.eye(n), b]), compute_uv=False)[-1]
        for mu in np.linalg.eigvals(A)
    ) / scale_ab
    if pbh <= 1e-12:
        reasons.append(f"(A, B) is not controllable (PBH test: smallest singular value of "
                       f"[A - mu I, B] / |A, B| = {pbh:.1e}): the costate is not unique and the "
                       f"conditions are not sufficient")
    eq = float(np.linalg.norm(A @ xf)) / (scale_ab * max(float(np.linalg.norm(xf)), 1e-300))
    if eq > 1e-12:
        reasons.append(f"the target is not an equilibrium (|A x_f| / |A| |x_f| = {eq:.1e}): "
                       f"the sufficiency theorem does not apply")

    # Costate at tf. expm(A (tf - t_i)) as products of the arcs' exponentials, each the 8th
    # power of the eighth-arc map that also samples sigma inside the arc below.
    eighth = [scipy.linalg.expm(A * ((c - a) / 8)) for a, c, _ in bang.segments()]
    rows: list[NDArray[np.float64]] = [np.empty(0)] * ts.size
    P = np.eye(n)
    for i in range(ts.size, 0, -1):
        P = P @ np.linalg.matrix_power(eighth[i], 8)
        rows[i - 1] = P @ b
    rows.append(A @ xf + b * u_arc[-1])
    Mat = np.array(rows)
    rhs = np.zeros(len(rows))
    rhs[-1] = -1.0
    lam_f, *_ = np.linalg.lstsq(Mat, rhs, rcond=None)
    rank = int(np.linalg.matrix_rank(Mat))
    costate_residual = float(np.linalg.norm(Mat @ lam_f - rhs))
    if rank < n:
        reasons.append(f"the costate is not unique: {Mat.shape[0]} conditions of rank {rank} "
                       f"for {n} unknowns (too few switches for the state dimension)")

    # Switching function on the grid.
    t = np.linspace(0.0, tf, n_grid)
    E = expm_grid(A, tf - t[::-1])[::-1]  # E[j] = expm(A (tf - t_j))
    sigma = E @ b @ lam_f
    lam_t = np.einsum("jik,i->jk", E, lam_f)  # lambda(t_j) = E_j^T lambda_f
    sig_sw = np.array([lam_f @ r for r in rows[:-1]])
    smax = max(float(np.max(np.abs(sigma))), float(np.max(np.abs(sig_sw), initial=0.0)))
    if smax == 0:
        smax = 1.0
        reasons.append("the switching function vanishes identically")
    max_sw = float(np.max(np.abs(sig_sw), initial=0.0) / smax)
    if max_sw > switching_tol:
        i = int(np.argmax(np.abs(sig_sw)))
        reasons.append(f"sigma does not vanish at the switches: |sigma(t_{i + 1})| / max|sigma| "
                       f"= {max_sw:.3e} > {switching_tol:.1e} (the costate cannot make all "
                       f"{ts.size} switches and H = 0 hold)")

    # Sign condition: -u sigma > 0 inside each arc (grid points plus a few direct samples, so
    # that arcs shorter than the grid spacing are tested too).
    u_grid = bang.control(t)
    s = -u_grid * sigma / (bang.u_max * smax)
    sign_ok = True
    margin = np.inf
    edges = bang.breakpoints
    for j in range(edges.size - 1):
        a, c = edges[j], edges[j + 1]
        inside = (t > a) & (t < c)
        extra = c - (c - a) * np.arange(1, 8) / 8
        v = rows[j] if j < ts.size else b  # expm(A (tf - c)) B
        step_map = eighth[j]
        s_extra = np.empty(extra.size)
        for k in range(extra.size):
            v = step_map @ v
            s_extra[k] = -u_arc[j] * float(lam_f @ v) / (bang.u_max * smax)
        t_arc = np.concatenate([t[inside], extra])
        s_arc = np.concatenate([s[inside], s_extra])
        k = int(np.argmin(s_arc))
        margin = min(margin, float(s_arc[k]))
        if s_arc[k] < -sign_tol:
            sign_ok = False
            reasons.append(
                f"wrong switching sign on arc {j + 1} ({a:.6g} s to {c:.6g} s, u = "
                f"{u_arc[j]:+.4g}): -u sigma / (u_max max|sigma|) = {s_arc[k]:.3e} at t = "
                f"{t_arc[k]:.6g} s: u != -u_max sign(sigma) there"
            )
        elif np.max(s_arc) <= sign_tol:
            sign_ok = False
            reasons.append(
                f"sigma vanishes on arc {j + 1} ({a:.6g} s to {c:.6g} s): max -u sigma / "
                f"(u_max max|sigma|) = {np.max(s_arc):.3e} <= {sign_tol:.1e} (singular arc?)"
            )

    # Independent integration of the state and the costate together, restarted at each
    # switch; lambda starts from lambda(0) = expm(A^T tf) lambda_f.
    w = state_weights(x0, xf, tf)
    lam_scale = max(float(np.max(np.abs(lam_t))), np.finfo(float).tiny)
    atol = np.concatenate([1e-2 * rtol / w, np.full(n, 1e-2 * rtol * lam_scale)])
    y = np.concatenate([x0, lam_t[0]])
    A2 = scipy.linalg.block_diag(A, -A.T)
    t_h: list[NDArray[np.float64]] = []
    H_parts: list[NDArray[np.float64]] = []
    for j, (a, c, u) in enumerate(bang.segments()):
        bu = np.concatenate([b * u, np.zeros(n)])
        sol = scipy.integrate.solve_ivp(
            lambda _t, y, bu=bu: A2 @ y + bu, (a, c), y, method="DOP853", rtol=rtol, atol=atol,
        )
        if not sol.success:
            reasons.append(f"independent integration failed on arc {j + 1}: {sol.message}")
            break
        y = sol.y[:, -1]
        xs, ls = sol.y[:n], sol.y[n:]
        t_h.append(sol.t)
        H_parts.append(1.0 + np.einsum("ij,ij->j", ls, A @ xs + b[:, None] * u))
    x_final = y[:n]
    term = terminal_error(x_final, x0, xf, tf)
    if not term <= terminal_tol:
        reasons.append(f"the target is missed: relative terminal error {term:.3e} > "
                       f"{terminal_tol:.1e} (independent DOP853 integration)")

    # Hamiltonian along the integrated trajectory (the integrator's own steps).
    t_ham = np.concatenate(t_h) if t_h else np.empty(0)
    H = np.concatenate(H_parts) if H_parts else np.empty(0)
    h_res = float(np.max(np.abs(H), initial=0.0))
    if not h_res <= hamiltonian_tol:
        reasons.append(f"H = 1 + lambda^T (A x + B u) is not 0 along the trajectory: max|H| = "
                       f"{h_res:.3e} > {hamiltonian_tol:.1e}")

    return Certificate(
        certified=not reasons, reasons=tuple(reasons), terminal_error=term,
        max_switching_residual=max_sw, sign_ok=sign_ok, sign_margin=float(margin),
        hamiltonian_residual=h_res, costate_final=lam_f, costate_residual=costate_residual,
        costate_rank=rank, t=t, sigma=sigma, t_hamiltonian=t_ham, hamiltonian=H,
        x_final=x_final,
    )
