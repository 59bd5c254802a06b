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
from slewopt.ocp.extremal import (
    costate_from_switches,
    grid_points,
    single_threaded,
    switching_function,
    switching_zeros,
)
from slewopt.ocp.modalflow import modal_structure

__all__ = ["NORMALITY_TOL", "PBH_TOL", "SLOPE_TOL", "Certificate", "certify", "controllability"]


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
    argument : str
        What proves optimality when certified: ``"Pontryagin"`` (an extremal reaching a rest
        target of a normal system) or ``"rigid-body lower bound"`` (``tf`` equals a proven
        lower bound and the target is reached).
    integrator : str
        The independent propagation: ``"modal closed form"`` (each mode's Duhamel integral in
        closed form, for a modal ``A``) or ``"DOP853"``.
    sigma_zeros : ndarray
        Every zero of ``sigma`` in ``(0, tf)`` (:func:`~slewopt.ocp.extremal.switching_zeros`).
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
    argument: str = "Pontryagin"
    integrator: str = "DOP853"
    sigma_zeros: NDArray[np.float64] = field(default_factory=lambda: np.empty(0), repr=False)


def _modal_arc(omega, zeta, beta, q, p, u, s):
    """Closed-form state of the modes ``q'' + 2 zeta omega q' + omega^2 q = beta u`` after ``s``
    under constant ``u`` (arrays over modes; ``s`` scalar or a column of times)."""
    s = np.asarray(s, float)
    rigid = omega == 0
    w = np.where(rigid, 1.0, omega)
    wd = w * np.sqrt(1 - zeta**2)
    y = np.where(rigid, 0.0, q - beta * u / w**2)
    e = np.exp(-zeta * w * s)
    c, sn = np.cos(wd * s), np.sin(wd * s)
    q_f = e * (y * c + (p + zeta * w * y) / wd * sn) + beta * u / w**2
    p_f = e * (p * c - (w**2 * y + zeta * w * p) / wd * sn)
    q_r = q + p * s + 0.5 * beta * u * s**2
    p_r = p + beta * u * s
    return np.where(rigid, q_r, q_f), np.where(rigid, p_r, p_f)


NORMALITY_TOL = float(np.sqrt(np.finfo(float).eps))
"""Relative level (``sqrt(eps)``, 1.5e-8) below which a modal participation or the separation
of two eigenvalues counts as zero in :func:`controllability` (see there for why)."""


PBH_TOL = 1e-12
"""Threshold of the Popov-Belevitch-Hautus test :func:`controllability` applies to a plant that
is not modal (on its balanced realisation, time in units of the inverse spectral radius)."""


def controllability(A: ArrayLike, B: ArrayLike) -> str | None:
    """Why the single-input ``(A, B)`` is not controllable (not *normal*), or ``None``.

    For a modal ``A`` (:func:`~slewopt.ocp.modalflow.modal_structure`, ``b = (0, beta)``, as
    every slewopt modal model is) the test is on the modal form, where Hautus' test reduces
    to: at most one rigid mode (two share the eigenvalue 0, which one input cannot steer
    apart), pairwise distinct eigenvalues ``-zeta omega +- i omega sqrt(1 - zeta^2)`` and every
    participation ``beta_k`` nonzero. Both are judged relative, so the verdict does not depend
    on the units of state or time: a participation counts as zero when
    ``|beta_k| <= NORMALITY_TOL max|beta|`` (in mass-normalized coordinates ``beta_k^2 / 2``
    is the energy a unit impulse puts in mode ``k``; below this level it is ``eps`` times the
    largest, the rounding level of double precision), and two eigenvalues as equal when
    ``|l_j - l_k| <= NORMALITY_TOL max(|l_j|, |l_k|)`` (at a relative gap ``g`` a modal
    decomposition is determined to ``eps / g``; at ``sqrt(eps)`` the pair's participations, so
    whether the input reaches both, keep half their digits and below it none can be
    trusted). The previous test, the smallest singular value of ``[A - mu I, B]`` over
    ``|A, B|``, read the 20-mode beam (``|A| ~ omega_20^2 ~ 1.4e8``, smallest
    ``|beta_k| / max|beta|`` 0.1) as uncontrollable at 1.4e-13: it measured scale, not rank.

    For any other ``A`` the Popov-Belevitch-Hautus test runs on a scaled realisation: ``A``
    balanced by a diagonal similarity (:func:`scipy.linalg.matrix_balance`) and divided by its
    spectral radius (a change of the time unit), ``B`` to unit norm; uncontrollable when
    ``min_mu sigma_min([A - mu I, B]) <= PBH_TOL`` over the eigenvalues ``mu``. That measure is
    invariant to the time unit but not to every scaling of the state (a wide spectrum makes it
    small: 1e-9 for six decades of frequencies), hence the lower threshold; slewopt's own
    plants are modal and take the test above.
    """
    A, b = as_system(A, B)
    found = modal_structure(A)
    k = A.shape[0] // 2
    if found is not None and not np.any(b[:k]):
        omega, zeta = found
        beta = b[k:]
        rigid = np.flatnonzero(omega == 0)
        if rigid.size > 1:
            return (f"(A, B) is not controllable: {rigid.size} rigid modes share the eigenvalue "
                    f"0 and one input cannot steer them apart")
        bmax = float(np.max(np.abs(beta), initial=0.0))
        rel = np.abs(beta) / bmax if bmax > 0 else np.zeros_like(beta)
        weak = np.flatnonzero(rel <= NORMALITY_TOL)
        if weak.size:
            j = int(weak[0])
            return (f"(A, B) is not controllable: the input does not reach mode {j + 1} "
                    f"(omega = {omega[j]:.6g} rad/s): its participation |beta| / max|beta| = "
                    f"{rel[j]:.1e} <= {NORMALITY_TOL:.1e}"
                    + (f" ({weak.size} such modes)" if weak.size > 1 else ""))
        lam = -zeta * omega + 1j * omega * np.sqrt(1 - zeta**2)  # upper half plane (0: rigid)
        gap = np.abs(lam[:, None] - lam[None, :])
        size = np.maximum(np.abs(lam)[:, None], np.abs(lam)[None, :])
        with np.errstate(divide="ignore", invalid="ignore"):
            rel_gap = np.where(size > 0, gap / size, np.inf)
        np.fill_diagonal(rel_gap, np.inf)
        if np.any(rel_gap <= NORMALITY_TOL):
            i, j = np.unravel_index(int(np.argmin(rel_gap)), rel_gap.shape)
            i, j = sorted((int(i), int(j)))
            return (f"(A, B) is not controllable: modes {i + 1} and {j + 1} have the same "
                    f"eigenvalue (omega = {omega[i]:.9g} and {omega[j]:.9g} rad/s, relative gap "
                    f"{rel_gap[i, j]:.1e} <= {NORMALITY_TOL:.1e}): one input cannot steer "
                    f"them apart")
        return None
    aug = np.zeros((A.shape[0] + 1,) * 2)
    aug[:-1, :-1], aug[:-1, -1] = A, b
    _, (_, scale) = scipy.linalg.matrix_balance(aug, permute=False, separate=True)
    d = scale[:-1] / scale[-1]
    d = np.where(np.isfinite(d) & (d > 0), d, 1.0)
    As = A * (1 / d)[:, None] * d[None, :]
    bs = b / d
    rho = float(np.max(np.abs(np.linalg.eigvals(As)), initial=0.0))
    if rho > 0:
        As = As / rho
    nb = float(np.linalg.norm(bs))
    if nb == 0:
        return "(A, B) is not controllable: B = 0"
    bs = bs / nb
    n = A.shape[0]
    pbh = min(np.linalg.svd(np.column_stack([As - mu * np.eye(n), bs]), compute_uv=False)[-1]
              for mu in np.linalg.eigvals(As))
    if pbh <= PBH_TOL:
        return (f"(A, B) is not controllable (PBH test on the balanced realisation, time in "
                f"units of 1 / spectral radius: smallest singular value of [A - mu I, B] = "
                f"{pbh:.1e} <= {PBH_TOL:.0e})")
    return None


SLOPE_TOL = 1e-6
"""Least ``|sigma'(z)| tf / max|sigma|`` at a zero ``z`` of the switching function that
:func:`certify` accepts: sigma is evaluated to about ``eps max|sigma|``, so the zero is placed to
``eps max|sigma| / |sigma'| <= 2.2e-10 tf``, a fifth of the tolerance ``1e-9 tf`` of matching
zeros to switches."""


def _sufficiency_reasons(A, b, xf) -> list[str]:
    reasons = []
    why = controllability(A, b)
    if why is not None:
        reasons.append(f"{why}: the costate is not unique and the conditions are not "
                       f"sufficient")
    # A x_f = 0 judged on the realisation scaled like the modes (q_k -> omega_k q_k), so that
    # a 1e4 rad/s mode's stiffness does not dwarf the rigid rows
    found = modal_structure(A)
    if found is not None:
        w = np.where(found[0] > 0, found[0], 1.0)
        S = np.concatenate([w, np.ones(w.size)])
    else:
        S = np.ones(A.shape[0])
    As, xs = A * S[:, None] / S[None, :], S * xf
    scale_ab = max(np.linalg.norm(As, 2), np.linalg.norm(b), np.finfo(float).tiny)
    eq = float(np.linalg.norm(As @ xs)) / (scale_ab * max(float(np.linalg.norm(xs)), 1e-300))
    if eq > 1e-12:
        reasons.append(f"the target is not an equilibrium (|A x_f| / |A| |x_f| = {eq:.1e}): "
                       f"the sufficiency theorem does not apply")
    return reasons


def _costate_in_family(A, b, xf, bang, lam_p, n_grid=4001):
    """A costate of the affine family ``{sigma(t_i) = 0, H(tf) = 0}`` (rank deficient) whose
    switching function has the control's sign everywhere on a grid, if one exists: a small
    linear program maximizing the sign margin ``-u sigma / |t - nearest switch|``."""
    import scipy.optimize

    rows = [scipy.linalg.expm(A * (bang.tf - t)) @ b for t in bang.switch_times]
    rows.append(A @ xf + b * bang.arc_values[-1])
    Nul = scipy.linalg.null_space(np.array(rows))
    if Nul.shape[1] == 0:
        return lam_p
    t = np.linspace(0, bang.tf, n_grid)
    V = (expm_grid(A, t) @ b)[::-1]  # v(t_j) = expm(A (tf - t_j)) b on the uniform grid
    dist = np.min(np.abs(t[:, None] - np.array([0.0, *bang.switch_times, bang.tf])[None, :]),
                  axis=1)
    keep = dist > 1e-6 * bang.tf
    t, dist, V = t[keep], dist[keep], V[keep]
    u = bang.control(t)
    # -u (lam_p + Nul c) . v >= delta * dist * scale
    sc = float(np.max(np.abs(V @ lam_p))) or 1.0
    G = -(u[:, None] * (V @ Nul))
    h0 = -(u * (V @ lam_p))
    k = Nul.shape[1]
    A_ub = np.hstack([-G, (dist / bang.tf * sc)[:, None]])
    res = scipy.optimize.linprog(np.r_[np.zeros(k), -1.0], A_ub=A_ub, b_ub=h0,
                                 bounds=[(-1e3 * sc, 1e3 * sc)] * k + [(None, 1.0)],
                                 method="highs")
    if res.status != 0 or res.x[-1] <= 0:
        return None
    return lam_p + Nul @ res.x[:k]


@single_threaded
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
    costate: ArrayLike | None = None,
    lower_bound: float | None = None,
    integrator: str = "auto",
) -> Certificate:
    """Check Pontryagin's necessary conditions for ``bang`` to be the minimum-time control.

    The final costate ``lambda_f`` is ``costate`` if given (e.g. from
    :func:`~slewopt.ocp.extremal.extremal_min_time`), else the least-squares solution of

    * ``sigma(t_i) = lambda_f^T expm(A (tf - t_i)) B = 0`` at every switch,
    * ``H(tf) = 1 + lambda_f^T (A x_f + B u(tf-)) = 0`` (free final time, normal multiplier);

    when that system is rank deficient (fewer switches than ``n - 1``: the costate is not
    unique) a costate of the family whose switching function has the control's sign everywhere
    is searched for by a small linear program (an extremal needs *one* costate, not a unique
    one). With ``lambda(t) = expm(A^T (tf - t)) lambda_f`` and ``sigma = lambda^T B``, the
    certificate holds when

    * the zeros of ``sigma`` in ``(0, tf)`` (every one, found on a grid resolving the fastest
      mode by cubic Hermite interpolation of ``sigma`` and ``sigma'``, then polished on the
      exact ``sigma``: pairs closer than the grid spacing included) are exactly the switches,
      each matched within ``1e-9 tf``: a missing switch pair is an extra pair of zeros, an
      extra pair is a pair of switches where ``sigma`` does not vanish or changes sign the
      wrong way. The grid has 32 points per period of the fastest mode (``n_grid`` at least),
      where the cubic's error is at most ``(2 pi / 32)^4 / 384 = 3.9e-6`` of that mode's
      share of ``sigma``; extrema of the cubic within ``1e-3`` of the scale of ``sigma`` are
      checked on the exact function. For a modal plant with a rigid mode the grid covers only
      the window where ``|c1 tau + c0|``, the rigid part of ``sigma``, is within the sum of the
      flexible modes' amplitudes (:meth:`~slewopt.ocp.modalflow.ModalFlow.zero_window`):
      outside it no zero is possible (a bound, not a sample);
    * the arcs are longer than twice that matching tolerance, and at every zero
      ``|sigma'| tf / max|sigma| >= SLOPE_TOL`` (a nearly tangent zero, a switch pair being
      born, is placed by the rounding of ``sigma`` no better than the tolerance);
    * ``u = -u_max sign(sigma)`` on every arc: ``-u sigma`` is nowhere below
      ``-sign_tol max|sigma|`` on the same grid (all of ``[0, tf]``) plus seven direct samples
      per arc, and positive
      somewhere on each arc (a singular arc, ``sigma = 0`` on an interval, cannot occur for a
      controllable system: ``sigma`` is analytic and not identically zero);
    * ``sigma`` vanishes at the switches, ``max|sigma(t_i)| / max|sigma| <= switching_tol``;
    * ``H = 0`` along the trajectory, ``max|H| <= hamiltonian_tol`` at the arcs' ends and
      midpoints, with ``x`` from the independent propagation;
    * the terminal state from an independent propagation meets the target, relative error
      (:func:`terminal_error`) ``<= terminal_tol``: for a modal ``A`` (:func:`modal_structure`)
      each mode's response in closed form, otherwise :func:`scipy.integrate.solve_ivp`
      (DOP853, ``rtol``, restarted at each switch).

    Sufficiency: for the linear time-optimal problem ``x' = A x + B u``, ``|u| <= u_max``, with
    ``(A, B)`` controllable (single input, so the system is *normal*) and a target that is an
    equilibrium (``A x_f = 0``), an extremal control that reaches the target is the unique
    time-optimal control (Pontryagin et al. 1962, Ch. III; Lee & Markus 1967, Ch. 2). Both
    assumptions are checked (controllability by :func:`controllability`, on the modal form for
    a modal plant: independent of the units of state and time).

    A second argument applies when ``lower_bound`` (a proven lower bound of the minimum time,
    e.g. the rigid-body time: the rigid mode alone needs it) is given: a control that reaches
    the target at ``tf <= lower_bound (1 + 1e-12)`` is optimal by that bound, whatever its
    costate (``argument = "rigid-body lower bound"``).

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n,) or (n, 1)
    x0, xf : array_like, shape (n,)
        Initial and target states.
    bang : BangBang
        The candidate control.
    n_grid : int, optional
        Least number of points of the uniform grid on ``[0, tf]`` (more when the fastest mode
        needs them: 32 per period).
    terminal_tol, switching_tol, hamiltonian_tol, sign_tol : float, optional
        Acceptance thresholds (see above).
    rtol : float, optional
        Relative tolerance of DOP853 when it is used.
    costate : array_like, optional
        A final costate to check instead of reconstructing one.
    lower_bound : float, optional
        A proven lower bound of the minimum time [s].
    integrator : {"auto", "modal", "dop853"}
        Independent propagation (``"auto"``: closed form when ``A`` is modal).

    Returns
    -------
    Certificate
    """
    A, b = as_system(A, B)
    x0 = np.asarray(x0, float)
    xf = np.asarray(xf, float)
    if integrator not in ("auto", "modal", "dop853"):
        raise ValueError(f"integrator = {integrator!r}: must be 'auto', 'modal' or 'dop853'")
    n = A.shape[0]
    tf = bang.tf
    ts = np.asarray(bang.switch_times)
    u_arc = bang.arc_values
    reasons = _sufficiency_reasons(A, b, xf)
    costate_reasons: list[str] = []

    # Costate at tf.
    lam_ls, rank, costate_residual = costate_from_switches(A, b, xf, bang)
    if costate is not None:
        lam_f = np.asarray(costate, float)
    elif rank < n:
        lam_f = _costate_in_family(A, b, xf, bang, lam_ls)
        if lam_f is None:
            lam_f = lam_ls
            costate_reasons.append(
                f"the costate is not unique: {ts.size + 1} conditions of rank {rank} for {n} "
                f"unknowns (too few switches for the state dimension), and no costate of the "
                f"family gives sigma the control's sign everywhere")
    else:
        lam_f = lam_ls

    # Switching function on a grid resolving the fastest mode, and all its zeros.
    m = max(n_grid - 1, grid_points(A, tf))
    t, sigma, _ = switching_function(A, b, lam_f, tf, m)
    _, zeros, slopes = switching_zeros(A, b, lam_f, tf, m)
    eighth = [scipy.linalg.expm(A * ((c - a) / 8)) for a, c, _ in bang.segments()]
    rows: list[NDArray[np.float64]] = [np.empty(0)] * ts.size
    P = np.eye(n)
    for i in range(ts.size, 0, -1):
        P = P @ np.linalg.matrix_power(eighth[i], 8)
        rows[i - 1] = P @ b
    sig_sw = np.array([lam_f @ r for r in rows])
    smax = max(float(np.max(np.abs(sigma))), float(np.max(np.abs(sig_sw), initial=0.0)))
    if smax == 0:
        smax = 1.0
        costate_reasons.append("the switching function vanishes identically")
    max_sw = float(np.max(np.abs(sig_sw), initial=0.0) / smax)
    if max_sw > switching_tol:
        i = int(np.argmax(np.abs(sig_sw)))
        costate_reasons.append(
            f"sigma does not vanish at the switches: |sigma(t_{i + 1})| / max|sigma| = "
            f"{max_sw:.3e} > {switching_tol:.1e} (the costate cannot make all {ts.size} "
            f"switches and H = 0 hold)")
    tol_t = 1e-9 * tf
    gaps = np.diff(np.r_[0.0, ts, tf])
    if gaps.size and np.min(gaps) <= 2 * tol_t:
        i = int(np.argmin(gaps))
        costate_reasons.append(
            f"arc {i + 1} lasts {gaps[i]:.2e} s, not more than twice the tolerance {tol_t:.1e} s "
            f"of matching zeros of sigma to switches: the two cannot be told apart")
    # a zero's position is fixed by sigma to ~ eps max|sigma| / |sigma'|: a slope below
    # SLOPE_TOL max|sigma| / tf leaves it uncertain by more than ~2e-10 tf, a fifth of tol_t
    rel_slope = np.abs(slopes) * tf / smax
    if rel_slope.size and np.min(rel_slope) < SLOPE_TOL:
        i = int(np.argmin(rel_slope))
        costate_reasons.append(
            f"sigma is nearly tangent to zero at t = {zeros[i]:.9g} s: |sigma'| tf / max|sigma| "
            f"= {rel_slope[i]:.1e} < {SLOPE_TOL:.0e}, so its position is not determined to the "
            f"matching tolerance (a double zero: a switch pair being born or merging)")
    unmatched_z = [z for z in zeros if ts.size == 0 or np.min(np.abs(ts - z)) > tol_t]
    unmatched_s = [s for s in ts if zeros.size == 0 or np.min(np.abs(zeros - s)) > tol_t]
    if unmatched_z or unmatched_s:
        msg = (f"the zeros of sigma are not the switches: sigma has {zeros.size} zeros in "
               f"(0, tf) for {ts.size} switches")
        if unmatched_z:
            msg += (f"; zeros without a switch at {', '.join(f'{z:.9g}' for z in unmatched_z[:6])}"
                    f" s (a missing switch pair)")
        if unmatched_s:
            msg += (f"; switches where sigma does not change sign at "
                    f"{', '.join(f'{z:.9g}' for z in unmatched_s[:6])} s (an extra switch pair)")
        costate_reasons.append(msg)

    # Sign condition on every arc (grid points plus direct samples).
    s = -bang.control(t) * sigma / (bang.u_max * smax)
    sign_ok = True
    margin = np.inf
    edges = bang.breakpoints
    for j in range(edges.size - 1):
        a, c = edges[j], edges[j + 1]
        inside = (t > a) & (t < c)
        extra = c - (c - a) * np.arange(1, 8) / 8
        v = rows[j] if j < ts.size else b  # expm(A (tf - c)) B
        s_extra = np.empty(extra.size)
        for k in range(extra.size):
            v = eighth[j] @ v
            s_extra[k] = -u_arc[j] * float(lam_f @ v) / (bang.u_max * smax)
        t_arc = np.concatenate([t[inside], extra])
        s_arc = np.concatenate([s[inside], s_extra])
        k = int(np.argmin(s_arc))
        margin = min(margin, float(s_arc[k]))
        if s_arc[k] < -sign_tol:
            sign_ok = False
            costate_reasons.append(
                f"wrong switching sign on arc {j + 1} ({a:.6g} s to {c:.6g} s, u = "
                f"{u_arc[j]:+.4g}): -u sigma / (u_max max|sigma|) = {s_arc[k]:.3e} at t = "
                f"{t_arc[k]:.6g} s: u != -u_max sign(sigma) there")
        elif np.max(s_arc) <= 0:
            sign_ok = False
            costate_reasons.append(
                f"sigma vanishes on arc {j + 1} ({a:.6g} s to {c:.6g} s): max -u sigma = "
                f"{np.max(s_arc):.3e} (a singular arc, impossible for a controllable system)")

    # Independent propagation of the state.
    w = state_weights(x0, xf, tf)
    modal = modal_structure(A) if integrator != "dop853" else None
    if integrator == "modal" and modal is None:
        raise ValueError("integrator = 'modal': A is not a modal matrix [[0, I], [-W^2, -D]]")
    t_h: list[NDArray[np.float64]] = []
    x_h: list[NDArray[np.float64]] = []
    u_h: list[NDArray[np.float64]] = []
    if modal is not None:
        used = "modal closed form"
        omega, zeta = modal
        k2 = n // 2
        beta = b[k2:]
        if np.any(b[:k2]):
            raise ValueError("a modal A needs the input on the velocity rows only")
        q, p = x0[:k2].copy(), x0[k2:].copy()
        for a, c, u in bang.segments():
            sub = np.array([0.0, 0.5, 1.0]) * (c - a)
            qq, pp = _modal_arc(omega, zeta, beta, q, p, u, sub[:, None])
            t_h.append(a + sub)
            x_h.append(np.hstack([qq, pp]))
            u_h.append(np.full(3, u))
            q, p = qq[-1], pp[-1]
        x_final = np.concatenate([q, p])
    else:
        used = "DOP853"
        atol = 1e-2 * rtol / w
        y = x0.copy()
        for j, (a, c, u) in enumerate(bang.segments()):
            sol = scipy.integrate.solve_ivp(lambda _t, y, u=u: A @ y + b * u, (a, c), y,
                                            method="DOP853", rtol=rtol, atol=atol,
                                            t_eval=[a, 0.5 * (a + c), c])
            if not sol.success:
                reasons.append(f"independent integration failed on arc {j + 1}: {sol.message}")
                break
            y = sol.y[:, -1]
            t_h.append(sol.t)
            x_h.append(sol.y.T)
            u_h.append(np.full(sol.t.size, u))
        x_final = y
    term = terminal_error(x_final, x0, xf, tf)
    if not term <= terminal_tol:
        reasons.append(f"the target is missed: relative terminal error {term:.3e} > "
                       f"{terminal_tol:.1e} (independent {used} propagation)")

    # Hamiltonian H = 1 + lambda^T (A x + B u) at the arcs' ends and midpoints.
    t_ham = np.concatenate(t_h) if t_h else np.empty(0)
    xs = np.vstack(x_h) if x_h else np.empty((0, n))
    us = np.concatenate(u_h) if u_h else np.empty(0)
    lam_pts = np.array([scipy.linalg.expm(A.T * (tf - tt)) @ lam_f for tt in t_ham])
    H = 1.0 + np.einsum("ij,ij->i", lam_pts, xs @ A.T + us[:, None] * b) if t_ham.size else t_ham
    h_res = float(np.max(np.abs(H), initial=0.0))
    if not h_res <= hamiltonian_tol:
        costate_reasons.append(f"H = 1 + lambda^T (A x + B u) is not 0 along the trajectory: "
                               f"max|H| = {h_res:.3e} > {hamiltonian_tol:.1e}")

    argument = "Pontryagin"
    bound_ok = (lower_bound is not None and tf <= lower_bound * (1 + 1e-12)
                and term <= terminal_tol)
    if bound_ok:
        argument = "rigid-body lower bound"
        reasons = [r for r in reasons  # the bound needs neither controllability nor sufficiency
                   if "not controllable" not in r and "not an equilibrium" not in r]
    else:
        reasons += costate_reasons
    return Certificate(
        certified=not reasons, reasons=tuple(reasons), terminal_error=term,
        max_switching_residual=max_sw, sign_ok=sign_ok, sign_margin=float(margin),
        hamiltonian_residual=h_res, costate_final=lam_f, costate_residual=costate_residual,
        costate_rank=rank, t=t, sigma=sigma, t_hamiltonian=t_ham, hamiltonian=H,
        x_final=x_final, argument=argument, integrator=used, sigma_zeros=zeros,
    )
