"""The minimum-time pipeline: costate continuation, exact switch times, certificate.

0. For a bang-bang problem (no torque-rate limit, no path bounds) the costate comes first
   (:func:`~slewopt.ocp.extremal.extremal_min_time`): a continuation in the number of modes,
   rigid body first (closed form), each truncation seeded with the previous one's costate
   padded with zeros for the new mode. The switch structure is never assumed: switches are
   the zeros of the switching function, pairs appear and merge as the costate moves. The
   answer is certified (:func:`~slewopt.ocp.certificate.certify`, with the rigid-body time as
   a lower bound for degenerate cases). Only if this fails does the pipeline fall back to:

1. A direct collocation (any :class:`~slewopt.ocp.transcription.Transcription`) of the
   free-final-time problem gives a first solution and, from its defect multipliers, costates.
2. The switching structure is read from that solution: the collocation costate at ``tf``
   propagated with the exact dynamics gives a switching function whose zeros resolve switches
   far closer together than the mesh; the sign changes of the collocated control are a second
   candidate, and a fine fixed-grid linear program (:func:`~slewopt.ocp.switching.lp_min_time`)
   a third.
3. Each candidate structure is refined by Newton's method on the switch times (exact for the
   linear model) and certified against Pontryagin's conditions; the first certified one wins.
   If none is certified the result says so, with the reasons, and is never called optimal.

Problems with a torque-rate limit or path bounds are not bang-bang: they stop after step 1 and
are reported uncertified (their accuracy is the transcription's).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import numpy as np
import scipy.linalg

from slewopt.model.modal import ModalModel
from slewopt.ocp.bangbang import BangBang
from slewopt.ocp.certificate import certify
from slewopt.ocp.collocation import HermiteSimpson, Radau, Trapezoidal
from slewopt.ocp.extremal import (
    CostateShootingError,
    costate_from_switches,
    extremal_min_time,
    one_blas_thread,
    polish_switch_times,
    single_threaded,
)
from slewopt.ocp.gridlp import lp_min_time
from slewopt.ocp.nlp import HEARTBEAT_SECONDS, Transcription
from slewopt.ocp.problem import Dynamics, MinTimeOCP, OCPSolveError
from slewopt.ocp.result import MinTimeResult
from slewopt.ocp.switching import SwitchRefinementError, refine_switch_times
from slewopt.progress import bar

__all__ = ["COLLOCATION_BUDGET", "TRANSCRIPTIONS", "TRIAL_EVALUATIONS", "modal_continuation",
           "solve_min_time", "switching_structure"]


def _zeros(t: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    s = np.sign(sigma)
    idx = np.flatnonzero(s[:-1] * s[1:] < 0)
    return t[idx] - sigma[idx] * (t[idx + 1] - t[idx]) / (sigma[idx + 1] - sigma[idx])


def switching_structure(A: np.ndarray, B: np.ndarray, lam_f: np.ndarray, tf: float,
                        n_grid: int = 20001) -> tuple[int, np.ndarray]:
    """First control sign and switch times from a final costate propagated exactly.

    ``sigma(t) = lam_f^T expm(A (tf - t)) B``; ``u = -u_max sign(sigma)``.
    """
    t = np.linspace(0.0, tf, n_grid)
    E = scipy.linalg.expm(A.T * (tf / (n_grid - 1)))
    lam = np.empty((n_grid, A.shape[0]))
    lam[-1] = lam_f
    for i in range(n_grid - 2, -1, -1):  # lambda(t) = expm(A^T (tf - t)) lam_f
        lam[i] = E @ lam[i + 1]
    sigma = lam @ B
    first = -int(np.sign(sigma[np.flatnonzero(sigma != 0)[0]])) if np.any(sigma) else 1
    return first, _zeros(t, sigma)


def fitted_final_costate(A: np.ndarray, B: np.ndarray, t: np.ndarray, sigma: np.ndarray,
                         tf: float) -> np.ndarray:
    """``lambda_f`` whose exact switching function best fits sampled values ``sigma(t)``.

    ``sigma(t) = lambda_f^T expm(A (tf - t)) B`` is linear in ``lambda_f``: a least-squares fit
    over every collocation point smooths the noise of the multiplier estimates.
    """
    rows = np.stack([scipy.linalg.expm(A * (tf - s)) @ B for s in t])
    scale = np.max(np.abs(rows), axis=0)
    scale[scale == 0] = 1.0
    coef, *_ = np.linalg.lstsq(rows / scale, sigma, rcond=1e-10)
    return coef / scale


def _control_switches(t: np.ndarray, u: np.ndarray) -> tuple[int, np.ndarray]:
    first = int(np.sign(u[np.argmax(np.abs(u) > 0.5 * np.max(np.abs(u)))]))
    return first, _zeros(t, u)


def _default_mesh(modal: ModalModel, tf_guess: float) -> int:
    w = float(modal.omega[-1]) if modal.n_modes > 1 else 0.0
    return int(np.clip(np.ceil(w * tf_guess / 6.0), 40, 400))


def _modal_indices(n_modes: int, k: int) -> np.ndarray:
    """State indices of the first ``k`` modes of a modal state ``(eta, eta')``."""
    return np.concatenate([np.arange(k), n_modes + np.arange(k)])


COLLOCATION_BUDGET = 300.0
"""Default wall seconds of the collocation pipeline (:func:`solve_min_time`'s
``time_budget``): the paper's structure at 10 modes needs well under a minute; at 20 modes a
400-interval mesh cannot resolve the fastest mode and IPOPT ran for over 25 minutes."""

TRIAL_EVALUATIONS = 800
"""Evaluations of the extremal control a continuation step of more than one mode may spend
before the step is halved (a step of one mode gets the full budget of
:func:`~slewopt.ocp.extremal.extremal_min_time`)."""


@single_threaded
def modal_continuation(
    modal: ModalModel,
    start: float,
    angle: float,
    u_max: float,
    *,
    progress: Callable[[str], None] | None = None,
    adaptive: bool = False,
):
    """Minimum-time extremals of the truncations with 0, 1, ..., all flexible modes of ``modal``.

    The rigid body's costate is the closed form (one switch at ``tf / 2``); each truncation
    starts from the previous one's costate padded with zeros for its new modes and the previous
    ``tf`` (:func:`~slewopt.ocp.extremal.extremal_min_time`). With ``adaptive`` the number of
    modes added per step doubles after each converged step (1, 2, 4, ...) and halves when a
    step does not converge within :data:`TRIAL_EVALUATIONS` evaluations (a step of one mode
    gets the full budget): high modes move ``tf`` by 1e-11 s and barely change the costate,
    so adding them in groups costs fewer Newton steps in all. Each step's progress line shows
    its time.

    Returns
    -------
    list of (BangBang, ndarray, ExtremalInfo or None)
        One entry per truncation solved, rigid body first (its info is ``None``): every
        truncation unless ``adaptive``.

    Raises
    ------
    CostateShootingError
        If a truncation does not converge (the message names it).
    """
    say = progress or (lambda _msg: None)
    k_all = modal.n_modes
    A_all, b_all = np.asarray(modal.A), np.asarray(modal.B[:, 0])
    x0_all, xf_all = modal.rest_state(start), modal.rest_state(start + angle)
    J = 1.0 / float(modal.Phi[:, 0] @ modal.model.slewed) ** 2
    tf = 2.0 * np.sqrt(J * abs(angle) / u_max)
    idx = _modal_indices(k_all, 1)
    bang = BangBang(u_max, 1 if angle > 0 else -1, (tf / 2,), tf)
    lam, _, _ = costate_from_switches(A_all[np.ix_(idx, idx)], b_all[idx], xf_all[idx], bang)
    out = [(bang, lam, None)]
    steps = bar(progress, k_all - 1, "modes continuation", unit="mode")
    k_done, step = 1, 1
    while k_done < k_all:
        k = min(k_done + step, k_all)
        idx = _modal_indices(k_all, k)
        A, b, x0, xf = A_all[np.ix_(idx, idx)], b_all[idx], x0_all[idx], xf_all[idx]
        guess = np.zeros(2 * k)
        guess[: k_done], guess[k: k + k_done] = lam[: k_done], lam[k_done:]
        t0 = time.perf_counter()
        budget = {} if k == k_done + 1 else {"max_evaluations": TRIAL_EVALUATIONS}
        heard = [t0]

        def heartbeat(msg: str, k=k, t0=t0, heard=heard) -> None:
            now = time.perf_counter()  # the search's own lines, at most one per 15 s
            if now - heard[0] >= HEARTBEAT_SECONDS:
                heard[0] = now
                say(f"costate continuation to {k - 1} flexible modes, "
                    f"{now - t0:.0f} s: {msg}")

        try:
            bang_k, lam_k, info = extremal_min_time(A, b, x0, xf, u_max, guess, bang.tf,
                                                    progress=heartbeat, **budget)
        except CostateShootingError as exc:
            if budget:
                step = max(1, (k - k_done) // 2)
                say(f"costate continuation: {k_done - 1} to {k - 1} flexible modes did not "
                    f"converge in {time.perf_counter() - t0:.2f} s; adding {step} at a time")
                continue
            steps.close()
            raise CostateShootingError(f"{k - 1} flexible modes: {exc}") from None
        bang, lam = bang_k, lam_k
        steps.update(k - k_done)
        say(f"costate continuation: {k - 1} flexible modes, tf = {bang.tf:.12f} s, "
            f"{bang.n_switches} switches ({info.inner_iterations} Newton steps, "
            f"{time.perf_counter() - t0:.2f} s)")
        out.append((bang, lam, info))
        k_done = k
        if adaptive:
            step *= 2
    steps.close()
    return out


def solve_min_time(
    modal: ModalModel,
    start: float,
    angle: float,
    u_max: float,
    *,
    transcription: Transcription | None = None,
    mesh: int | None = None,
    rate_limit: float | None = None,
    path_bounds: dict[str, float] | None = None,
    tf_max: float = np.inf,
    progress: Callable[[str], None] | None = None,
    method: str = "auto",
    time_budget: float | None = None,
) -> MinTimeResult:
    """Minimum-time rest-to-rest slew of a linear modal plant.

    Parameters
    ----------
    modal : ModalModel
        The plant (rigid mode plus flexible modes).
    start, angle : float
        Initial slewed coordinate and slew size (SI).
    u_max : float
        Torque bound ``|u| <= u_max``.
    transcription : Transcription, optional
        Collocation strategy; default :class:`Trapezoidal`.
    mesh : int, optional
        Collocation intervals; default scales with the highest frequency kept.
    rate_limit : float, optional
        ``|du/dt| <= rate_limit``.
    path_bounds : dict, optional
        Output name to bound on its magnitude.
    tf_max : float
        Upper bound on the final time.
    progress : callable, optional
        Receives one line per stage (e.g. ``print`` to stderr).
    method : {"auto", "costate", "collocation"}
        ``"auto"``: the costate continuation for bang-bang problems, falling back to the
        collocation pipeline if it fails; ``"costate"``: the continuation only;
        ``"collocation"``: the collocation pipeline only (always for rate limits and path
        bounds).
    time_budget : float, optional
        Wall seconds the collocation pipeline may spend (default :data:`COLLOCATION_BUDGET`):
        IPOPT is stopped at the budget and the seeds after it are skipped; the continuation's
        uncertified answer, when there is one, is returned with the reasons, else the solve
        fails saying how far it got.

    Returns
    -------
    MinTimeResult

    Raises
    ------
    OCPSolveError
        If the collocation problem cannot be solved (infeasible bounds, solver failure).
    """
    if method not in ("auto", "costate", "collocation"):
        raise ValueError(f"method = {method!r}: must be 'auto', 'costate' or 'collocation'")
    budget = COLLOCATION_BUDGET if time_budget is None else float(time_budget)
    if not budget > 0:
        raise ValueError(f"time_budget = {time_budget!r}: must be a number of seconds > 0")
    with one_blas_thread():  # small dense matrices: threads only cost here
        t_start = time.perf_counter()
        tried: list[str] = []
        bang_bang = rate_limit is None and not path_bounds
        candidate = None
        if bang_bang and method != "collocation":
            res = _solve_costate(modal, start, angle, u_max, tf_max, progress, t_start, tried,
                                 final=method == "costate")
            if res is not None and (res.certified or method == "costate"):
                return res
            candidate = res
            if progress is not None:
                progress(f"falling back to collocation (budget {budget:.0f} s)"
                         + (": the continuation's uncertified answer is kept unless it "
                            "certifies one" if candidate is not None else ""))
        return _solve_collocation(modal, start, angle, u_max, transcription, mesh, rate_limit,
                                  path_bounds, tf_max, progress, t_start, tried,
                                  budget=budget, candidate=candidate)


def _tf_rigid(modal: ModalModel, angle: float, u_max: float) -> float:
    J = 1.0 / float(modal.Phi[:, 0] @ modal.model.slewed) ** 2
    return 2.0 * np.sqrt(J * abs(angle) / u_max)


def _solve_costate(modal, start, angle, u_max, tf_max, progress, t_start, tried, *, final):
    """The costate continuation and its certificate; ``None`` (with ``tried`` filled) when it
    fails and a fallback may follow (``final`` raises instead); an uncertified result when it
    found an extremal the certificate refuses (``tried`` says why)."""
    say = progress or (lambda _msg: None)
    x0, xf = modal.rest_state(start), modal.rest_state(start + angle)
    A, B = np.asarray(modal.A), np.asarray(modal.B[:, 0])
    tf_rigid = _tf_rigid(modal, angle, u_max)
    options = {"method": "costate continuation", "transcription": None, "mesh": None,
               "rate_limit": None, "path_bounds": {}}
    common = dict(modal=modal, start=start, angle=angle, u_max=u_max, tf_rigid=tf_rigid,
                  collocation=None, options=options)
    say(f"costate continuation: rigid body to {modal.n_modes - 1} flexible modes")
    try:
        steps = modal_continuation(modal, start, angle, u_max, progress=say, adaptive=True)
    except (CostateShootingError, ValueError, np.linalg.LinAlgError) as exc:
        tried.append(f"costate continuation: {exc}")
        if not final:
            return None
        raise OCPSolveError(f"costate continuation failed: {exc}") from None
    bang, lam, info = steps[-1]
    if bang.tf > tf_max:
        tried.append(f"costate continuation: tf = {bang.tf:.9g} s > tf_max = {tf_max:.9g} s")
        return None
    t0 = time.perf_counter()
    polished, before, after, n_gn = polish_switch_times(A, B, x0, xf, bang)
    if n_gn:
        say(f"polishing the switch times: terminal error {before:.1e} -> {after:.1e} "
            f"({n_gn} Gauss-Newton steps, tf moved {polished.tf - bang.tf:+.1e} s, "
            f"{time.perf_counter() - t0:.2f} s)")
        bang = polished
    say(f"certifying: tf = {bang.tf:.12f} s, {bang.n_switches} switches")
    t0 = time.perf_counter()
    cert = certify(A, B, x0, xf, bang, costate=lam, lower_bound=tf_rigid)
    say(f"certificate: {'certified' if cert.certified else 'NOT certified'} "
        f"({time.perf_counter() - t0:.2f} s)")
    if not cert.certified:
        tried.append(f"costate continuation: not certified ({'; '.join(cert.reasons)})")
    return MinTimeResult.from_bang_bang(**common, bang=bang, refinement=info, certificate=cert,
                                        seed="costate continuation", tried=tuple(tried),
                                        seconds=time.perf_counter() - t_start)


def _kept(candidate: MinTimeResult, tried, t_start) -> MinTimeResult:
    """The continuation's uncertified answer, with everything tried after it."""
    return dataclasses.replace(candidate, tried=tuple(tried),
                               solve_seconds=time.perf_counter() - t_start)


def _solve_collocation(modal, start, angle, u_max, transcription, mesh, rate_limit,
                       path_bounds, tf_max, progress, t_start, tried, *, budget=math.inf,
                       candidate=None):
    """The collocation pipeline (steps 1-3 of the module's description), within ``budget``
    wall seconds from its start; ``candidate`` (the continuation's uncertified answer) is
    returned when it certifies nothing."""
    say = progress or (lambda _msg: None)
    t_fallback = time.perf_counter()
    transcription = transcription or Trapezoidal()
    x0, xf = modal.rest_state(start), modal.rest_state(start + angle)
    A, B = np.asarray(modal.A), np.asarray(modal.B[:, 0])
    J = 1.0 / float(modal.Phi[:, 0] @ modal.model.slewed) ** 2
    tf_rigid = 2.0 * np.sqrt(J * abs(angle) / u_max)
    ocp = MinTimeOCP(Dynamics.from_model(modal), x0, xf, u_max, tf_min=1e-3 * tf_rigid,
                     tf_max=tf_max, rate_limit=rate_limit, path_bounds=path_bounds or {})
    n_int = mesh or _default_mesh(modal, tf_rigid)
    periods = float(modal.omega[-1]) * tf_rigid / (2 * np.pi) if modal.n_modes > 1 else 0.0
    coarse = (f" (the fastest mode makes {periods:.0f} periods in the slew, "
              f"{n_int / periods:.2g} intervals per period: not resolved, the collocation is "
              f"only a seed)" if periods > n_int else "")
    say(f"collocation: {type(transcription).__name__}, {n_int} intervals, "
        f"{modal.n_modes - 1} flexible modes{coarse}, IPOPT budget {budget:.0f} s")
    try:
        col = transcription.transcribe(ocp, n_int, progress=progress, time_budget=budget)
    except OCPSolveError as exc:
        if exc.status == "Time_Budget_Exceeded":
            tried.append(f"collocation: {exc}{coarse}")
            if candidate is not None:
                say("collocation stopped at its budget: returning the continuation's "
                    "uncertified answer")
                return _kept(candidate, tried, t_start)
            raise OCPSolveError(f"{exc}{coarse}; try fewer modes or --method costate",
                                status=exc.status) from None
        if candidate is not None:
            tried.append(f"collocation: {exc}")
            return _kept(candidate, tried, t_start)
        if rate_limit is not None or path_bounds or math.isfinite(tf_max):
            raise
        # Free tf and |u| <= u_max only: a stable plant (modes undamped or damped) reaches
        # every rest state given time, so a failed collocation is the solver's failure.
        text = str(exc).replace("; the problem appears infeasible", "")
        before = f"; before it: {'; '.join(tried)}" if tried else ""
        raise OCPSolveError(f"{text} (the slew exists: with tf free a stable plant "
                            f"reaches every rest state given time, so this is a solver failure, "
                            f"not infeasibility){before}", status=exc.status, group=exc.group,
                            violations=exc.violations) from None
    t_col = time.perf_counter() - t_start
    say(f"collocation: tf = {col.tf:.9f} s ({col.stats.status}, "
        f"{col.stats.iterations} iterations, {t_col:.2f} s)")
    common = dict(modal=modal, start=start, angle=angle, u_max=u_max, tf_rigid=tf_rigid,
                  collocation=col, options={
                      "method": "collocation",
                      "transcription": type(transcription).__name__, "mesh": n_int,
                      "rate_limit": rate_limit, "path_bounds": dict(path_bounds or {})})
    if rate_limit is not None or path_bounds:
        return MinTimeResult.from_collocation(**common, seconds=time.perf_counter() - t_start,
                                              reason="rate-limited or path-bounded problems are "
                                              "not bang-bang: no switch-time refinement or "
                                              "certificate (accuracy is the collocation's)")
    candidates: list[tuple[str, Callable[[], tuple[int, np.ndarray, float]]]] = [
        ("collocation costate", lambda: (*switching_structure(
            A, B, fitted_final_costate(A, B, col.t, col.switching, col.tf), col.tf), col.tf)),
        ("collocation control", lambda: (*_control_switches(col.t, col.u), col.tf)),
    ]

    def lp_seed(n_steps: int):
        grid = lp_min_time(A, B, x0, xf, u_max, n_steps=n_steps, tf_guess=col.tf)
        return grid.first_sign, np.asarray(grid.switch_guess), grid.tf_feasible

    for steps in (2000, 4000):
        candidates.append((f"fixed-grid LP ({steps} steps)", lambda s=steps: lp_seed(s)))
    best = None
    for label, make in candidates:
        spent = time.perf_counter() - t_fallback
        if spent > budget:
            tried.append(f"{label}: not tried (the collocation pipeline's budget of "
                         f"{budget:.0f} s was spent, {spent:.0f} s)")
            say(f"{label}: skipped, the budget of {budget:.0f} s is spent")
            continue
        say(f"seed: {label} ({spent:.0f} s of the {budget:.0f} s budget)")
        try:
            first, times, tf0 = make()
        except Exception as exc:  # a seed that cannot be formed is just skipped
            tried.append(f"{label}: no seed ({exc})")
            continue
        times = np.asarray([s for s in times if 0 < s < tf0])
        say(f"refining switch times from the {label}: {times.size} switches")
        try:
            bang, info = refine_switch_times(A, B, x0, xf, u_max, first, times, tf0)
        except (SwitchRefinementError, ValueError, np.linalg.LinAlgError) as exc:
            tried.append(f"{label}: refinement failed ({exc})")
            continue
        say(f"certifying: tf = {bang.tf:.12f} s, {bang.n_switches} switches")
        cert = certify(A, B, x0, xf, bang, lower_bound=tf_rigid)
        if cert.certified:
            return MinTimeResult.from_bang_bang(**common, bang=bang, refinement=info,
                                                certificate=cert, seed=label, tried=tuple(tried),
                                                seconds=time.perf_counter() - t_start)
        tried.append(f"{label}: not certified ({'; '.join(cert.reasons)})")
        if best is None:
            best = (bang, info, cert, label)
    if candidate is not None:
        return _kept(candidate, tried, t_start)
    if best is not None:
        bang, info, cert, label = best
        return MinTimeResult.from_bang_bang(**common, bang=bang, refinement=info,
                                            certificate=cert, seed=label, tried=tuple(tried),
                                            seconds=time.perf_counter() - t_start)
    return MinTimeResult.from_collocation(**common, seconds=time.perf_counter() - t_start,
                                          reason="; ".join(tried))


TRANSCRIPTIONS: dict[str, Callable[[], Transcription]] = {
    "trapezoidal": Trapezoidal,
    "hermite-simpson": HermiteSimpson,
    "radau": Radau,
}
