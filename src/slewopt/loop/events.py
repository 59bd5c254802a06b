"""Bearing phase changes inside a substep: located on the exact (or integrated) solution.

A sliding hub stops when its rate reaches zero; a stuck hub breaks away when the torque holding
it reaches the Coulomb level ``c1`` (Eq 23). :func:`resolve_phase_changes` is the algorithm, for
any plant that can scan a phase and give its state at a time: scan the phase in equal pieces for
a sign change of its guard, locate it by safeguarded Newton iterations, switch phase, go on.
:func:`resolve_events` runs it on the exact linear plant; :func:`resolve_one` and
:func:`resolve_batch` are the same algorithm on the Taylor series of the exact solution over one
scan piece (no matrix exponential per trial time), for one member and vectorized over many.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from slewopt.loop.plant import BatchSteps, FrictionPlant

__all__ = ["SimulationError", "resolve_phase_changes"]


class SimulationError(RuntimeError):
    """The simulation could not continue (e.g. the bearing chatters without end)."""


def resolve_phase_changes(
    x0: np.ndarray, mode: float, w: float, h: float, *, c1: float, max_events: int, t0: float,
    scan: Callable[[np.ndarray, float, float], list[np.ndarray]],
    state_at: Callable[[np.ndarray, float, float], np.ndarray],
    guard: Callable[[np.ndarray, float], tuple[float, float]],
    stop_rate: Callable[[np.ndarray], np.ndarray],
    holding_torque: Callable[[np.ndarray], float],
    slide_tol: float = 1e-15, stop_on_small_step: bool = False,
    log: Callable[[float, float], None] | None = None, n_scan: int = 8,
) -> tuple[np.ndarray, float, int]:
    """Propagate one member over ``h`` from ``x0``, locating every bearing phase change.

    The algorithm, shared by the exact linear plant and the integrated nonlinear one: each
    phase is scanned in ``n_scan`` sub-steps (``scan(x, mode, span)`` returns the states at the
    ends of the ``n_scan`` equal pieces of ``span``) for a sign change of its guard (the hub rate
    in the sliding direction; the bearing's reserve ``c1 - |lambda|`` while stuck;
    ``guard(x, mode)`` returns its value and time derivative), which is then located by
    safeguarded Newton iterations on the solution ``state_at(base, mode, tau)``. A slide that
    would start against its direction makes the bearing hold the hub. The located time is
    accurate to ``1e-15 h`` when stuck and ``slide_tol h`` when sliding (``stop_on_small_step``
    also ends the iteration once a Newton step is below that). ``log(t, mode)`` is told every
    change. Raises :class:`SimulationError` beyond ``max_events`` changes (chattering).
    """
    x = np.array(x0, float)
    remaining = h
    elapsed = 0.0
    count = 0

    def changed() -> None:
        nonlocal count
        if log is not None:
            log(t0 + elapsed, mode)
        count += 1
        if count > max_events:
            raise SimulationError(
                f"the bearing changed phase more than {max_events} times in one substep near "
                f"t = {t0:.6f} s (stick-slip chattering); refine the substeps or check friction")

    while True:
        stuck = mode == 0
        tol_t = (1e-15 if stuck else slide_tol) * h
        xs = [x, *scan(x, mode, remaining)]
        gs = [guard(xk, mode)[0] for xk in xs]
        bad = [k for k in range(1, n_scan + 1) if gs[k] < 0]
        if not bad:
            return xs[-1], mode, count
        k = bad[0]
        base, width = xs[k - 1], remaining / n_scan
        lo, hi = 0.0, width
        g_lo = gs[k - 1]
        if g_lo <= 0 and guard(base, mode)[1] > 0:
            # on the boundary but leaving it (e.g. just broke away): step off it, then search
            lo = 1e-9 * width
            g_lo = guard(state_at(base, mode, lo), mode)[0]
        if g_lo <= 0:  # on the boundary and not leaving it: the event is right here
            tau_loc = lo
            if not stuck and lo == 0.0 and k == 1:
                # a slide that would start the wrong way: the bearing holds the hub
                x = stop_rate(base)
                mode = 0.0
                changed()
                continue
        else:
            tau_loc = lo + (width - lo) * g_lo / (g_lo - gs[k])
            for _ in range(40):
                gv, dg = guard(state_at(base, mode, tau_loc), mode)
                if gv > 0:
                    lo = tau_loc
                else:
                    hi = tau_loc
                if abs(gv) <= 1e-15 * (abs(g_lo) + 1e-300) or hi - lo <= tol_t:
                    break
                newton = tau_loc - gv / dg if dg != 0 else 0.5 * (lo + hi)
                new = newton if lo < newton < hi else 0.5 * (lo + hi)
                small = abs(new - tau_loc) <= tol_t
                tau_loc = new
                if stop_on_small_step and small:
                    break
        tau = (k - 1) * width + tau_loc
        xe = state_at(base, mode, tau_loc)
        if not stuck:
            xe = stop_rate(xe)
        lam = float(holding_torque(xe))
        mode = 0.0 if (not stuck and abs(lam) <= c1) else -math.copysign(1.0, lam)
        x = xe
        remaining -= tau
        elapsed += tau
        changed()
        if remaining <= 1e-15 * h:
            return x, mode, count


def resolve_events(plant: FrictionPlant, x0: np.ndarray, mode: float, w: float, h: float,
                    max_events: int, t0: float, n_scan: int = 8) -> tuple[np.ndarray, float, int]:
    """:func:`resolve_phase_changes` on the exact linear plant (matrix exponentials)."""
    c1 = plant.c1
    A_slide, A_stuck = plant.A_slide, plant.A_stuck
    c_r, hold, B = plant.c_rate, plant.hold_row, plant.B

    def guard(xt: np.ndarray, mode: float) -> tuple[float, float]:
        if mode == 0:
            lam = -w - float(hold @ xt)
            dlam = -float(hold @ (A_stuck @ xt))
            return c1 - abs(lam), -math.copysign(1.0, lam) * dlam
        v = w - mode * c1
        return float(c_r @ xt) * mode, float(c_r @ (A_slide @ xt + B * v)) * mode

    def scan(x: np.ndarray, mode: float, span: float) -> list[np.ndarray]:
        stuck = mode == 0
        v = w - mode * c1
        step = plant.exact_transition(span / n_scan, stuck)
        xs = [x]
        for _ in range(n_scan):
            xs.append(step.F @ xs[-1] + (0.0 if stuck else step.G * v))
        return xs[1:]

    def state_at(base: np.ndarray, mode: float, tau: float) -> np.ndarray:
        return plant.exact_state(base, w - mode * c1, tau, mode == 0)

    return resolve_phase_changes(
        x0, mode, w, h, c1=c1, max_events=max_events, t0=t0, scan=scan, state_at=state_at,
        guard=guard, stop_rate=plant.stop_rate,
        holding_torque=lambda xe: float(plant.holding_torque(xe, w)), n_scan=n_scan)


def _locate(rc: list[float], stuck: bool, mode: float, w: float, c1: float, wd: float,
            width: float, g_lo: float, g_hi: float, first: bool, h: float) -> tuple[float, bool]:
    """Time of the phase change inside a scan piece, from its guard polynomial.

    ``rc`` are the guard row's coefficients along the exact solution in ``t = tau / wd``,
    highest power first; ``g_lo``, ``g_hi`` the guard at the piece's ends. The same safeguarded
    Newton iteration as :func:`resolve_events`. Returns ``(tau, wrong_way)``, ``wrong_way``
    when a slide would start against its direction (the bearing then holds the hub).
    """

    def guard(tau: float) -> tuple[float, float]:
        t = tau / wd
        p, dp = rc[0], 0.0
        for ck in rc[1:]:
            dp = dp * t + p
            p = p * t + ck
        if stuck:
            lam = -w - p
            return c1 - abs(lam), math.copysign(1.0, lam) * dp / wd
        return mode * p, mode * dp / wd

    lo, hi = 0.0, width
    if g_lo <= 0 and guard(0.0)[1] > 0:
        # on the boundary but leaving it (e.g. just broke away): step off it, then search
        lo = 1e-9 * width
        g_lo = guard(lo)[0]
    if g_lo <= 0:  # on the boundary and not leaving it: the event is right here
        return lo, (not stuck and lo == 0.0 and first)
    tau = lo + (width - lo) * g_lo / (g_lo - g_hi)
    for _ in range(40):
        gv, dg = guard(tau)
        if gv > 0:
            lo = tau
        else:
            hi = tau
        if abs(gv) <= 1e-15 * (abs(g_lo) + 1e-300) or hi - lo <= 1e-15 * h:
            break
        newton = tau - gv / dg if dg != 0 else 0.5 * (lo + hi)
        tau = newton if lo < newton < hi else 0.5 * (lo + hi)
    return tau, False


def _taylor(bs: BatchSteps, ph: np.ndarray, q: np.ndarray, Z: np.ndarray,
            t: np.ndarray, *, stop: bool = False) -> np.ndarray:
    """States ``t * width`` into a scan piece from ``Z = (x, v)`` (rows), by the series
    (``stop``: a sliding member's state with its hub rate set to zero, :attr:`BatchSteps.Ts`)."""
    T = bs.T_stop if stop else bs.T
    S = np.einsum("aij,aj->ai", T[ph, q], Z).reshape(Z.shape[0], bs.n_terms, -1)
    return np.einsum("ak,akn->an", t[:, None] ** bs.powers, S)


# members locating a phase change at once above which the Newton iterations run vectorized
_VECTOR_LOCATE = 12


def locate_many(rc: np.ndarray, stuck: np.ndarray, mode: np.ndarray, w: np.ndarray,
                c1: np.ndarray, wd: float, width: np.ndarray, g_lo: np.ndarray,
                g_hi: np.ndarray, first: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_locate` for many members at once (rows of ``rc``, highest power first, and the
    other arguments per member): the same safeguarded Newton iterations, the polynomial and its
    derivative summed from the powers of ``t`` instead of by Horner's rule (the same times to
    round-off)."""
    n_c = rc.shape[1]
    expo = np.arange(n_c - 1, -1, -1, dtype=float)  # the power of each coefficient
    drc = rc[:, :-1] * expo[:-1]  # the derivative's coefficients (powers expo - 1)

    def guard(idx: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = tau / wd
        tp = t[:, None] ** expo
        p = np.einsum("ak,ak->a", rc[idx], tp)
        dp = np.einsum("ak,ak->a", drc[idx], tp[:, 1:])
        s, md = stuck[idx], mode[idx]
        lam = -w[idx] - p
        return (np.where(s, c1[idx] - np.abs(lam), md * p),
                np.where(s, np.copysign(1.0, lam) * dp / wd, md * dp / wd))

    every = np.arange(rc.shape[0])
    lo, hi = np.zeros(every.size), np.array(width, float)
    g_lo = np.array(g_lo, float)
    edge = np.flatnonzero(g_lo <= 0)
    if edge.size:  # on the boundary but leaving it: step off it, then search
        off = edge[guard(edge, np.zeros(edge.size))[1] > 0]
        if off.size:
            lo[off] = 1e-9 * width[off]
            g_lo[off] = guard(off, lo[off])[0]
    now = g_lo <= 0  # on the boundary and not leaving it: the event is right here
    tau = np.where(now, lo, 0.0)
    wrong = now & ~stuck & (lo == 0.0) & first
    it = np.flatnonzero(~now)
    if it.size:
        tau[it] = lo[it] + (width[it] - lo[it]) * g_lo[it] / (g_lo[it] - g_hi[it])
        for _ in range(40):
            gv, dg = guard(it, tau[it])
            up = gv > 0
            lo[it] = np.where(up, tau[it], lo[it])
            hi[it] = np.where(up, hi[it], tau[it])
            conv = ((np.abs(gv) <= 1e-15 * (np.abs(g_lo[it]) + 1e-300))
                    | (hi[it] - lo[it] <= 1e-15 * h))
            mid = 0.5 * (lo[it] + hi[it])
            newton = np.where(dg != 0, tau[it] - gv / np.where(dg != 0, dg, 1.0), mid)
            inside = (lo[it] < newton) & (newton < hi[it])
            it_next = it[~conv]
            tau[it_next] = np.where(inside, newton, mid)[~conv]
            it = it_next
            if not it.size:
                break
    return tau, wrong


def resolve_batch(bs: BatchSteps, q: np.ndarray, x0: np.ndarray, mode0: np.ndarray,
                   w: np.ndarray, c1: np.ndarray, a: np.ndarray, a2: np.ndarray,
                   hold: np.ndarray, h: float, max_events: int,
                   t0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Propagate several members over one substep, locating every bearing phase change.

    The algorithm of :func:`resolve_events`, vectorized over the members (one phase change
    of every member per round): each phase is scanned in ``n_scan`` exact pieces for a sign
    change of its guard, which is then located by safeguarded Newton iterations (per member,
    :func:`_locate`, or all at once, :func:`locate_many`) on the exact solution written as its
    Taylor series over the piece. As in :func:`resolve_one`, the guard at the scan points comes
    from :attr:`BatchSteps.GE` and only the states needed are formed.

    Parameters
    ----------
    bs : BatchSteps
        Steps of the plants.
    q : ndarray of int
        Each member's plant row in ``bs``.
    x0, mode0, w, c1 : ndarray
        States at the start of the substep, bearing phases, hub torques, Coulomb friction.
    a, a2, hold : ndarray
        Hub rows of the mode shapes, ``a . a``, holding-torque rows of the members.
    t0 : ndarray
        Start time of the substep of each member (for messages).
    """
    A, n = x0.shape
    k_modes = a.shape[1]
    n_scan = bs.n_scan
    wd = bs.width
    tiny = 1e-15 * h
    E5 = bs.E.reshape(*bs.E.shape[:2], n_scan, n, n + 1)  # piece j's transition: E5[:, :, j - 1]
    x = np.array(x0, float)
    mode = np.array(mode0, float)
    pos = np.zeros(A)
    count = np.zeros(A, dtype=int)
    cols = np.arange(n_scan + 2)
    act = np.arange(A)
    while act.size:
        Aa = act.size
        qa, ma, wa, ca = q[act], mode[act], w[act], c1[act]
        st = ma == 0
        ph = st.astype(np.intp)
        v = np.where(st, 0.0, wa - ma * ca)
        # the rest of the substep: nq whole scan pieces, then a shorter one of length f
        r = h - pos[act]
        nq = np.minimum(n_scan, (r / wd).astype(int))
        f = r - nq * wd
        f[f <= tiny] = 0.0
        xa = x[act]
        Z = np.empty((Aa, n + 1))
        Z[:, :n] = xa
        Z[:, n] = v
        # the guard at the start, at the end of every whole piece and of the shorter last one
        raw = np.empty((Aa, n_scan + 2))
        raw[:, 0] = np.einsum("ai,ai->a", xa, bs.guard[ph, qa])
        raw[:, 1:n_scan + 1] = np.einsum("asj,aj->as", bs.GE[ph, qa], Z)
        has_f = f > 0
        fi = np.flatnonzero(has_f)
        Zf = np.array(Z[fi])  # (state, input) at the start of the shorter last piece
        if fi.size:
            wq = np.flatnonzero(nq[fi] > 0)
            if wq.size:
                g_ = fi[wq]
                Zf[wq, :n] = np.einsum("aij,aj->ai", E5[ph[g_], qa[g_], nq[g_] - 1], Z[g_])
            cf = np.einsum("akj,aj->ak", bs.R[ph[fi], qa[fi]], Zf)
            raw[fi, n_scan + 1] = np.einsum("ak,ak->a", (f[fi] / wd)[:, None] ** bs.powers, cf)
        g = np.where(st[:, None], ca[:, None] - np.abs(-wa[:, None] - raw), ma[:, None] * raw)
        valid = (((cols >= 1) & (cols[None, :] <= nq[:, None]))
                 | ((cols == n_scan + 1) & has_f[:, None]))
        bad = valid & (g < 0)
        has_ev = bad.any(axis=1)
        done = np.flatnonzero(~has_ev)
        if done.size:  # to the end of the substep: the last piece's end
            df = has_f[done]
            if df.any():
                d_f = done[df]
                rows = np.searchsorted(fi, d_f)
                x[act[d_f]] = _taylor(bs, ph[d_f], qa[d_f], Zf[rows], f[d_f] / wd)
            d_w = done[~df]
            if d_w.size:
                x[act[d_w]] = np.einsum("aij,aj->ai", E5[ph[d_w], qa[d_w], nq[d_w] - 1], Z[d_w])
        ev = np.flatnonzero(has_ev)
        if not ev.size:
            break
        kc = bad[ev].argmax(axis=1)  # first scan point past the sign change
        part = kc == n_scan + 1
        prev = np.where(part, nq[ev], kc - 1)
        g_lo = g[ev, prev]
        g_hi = g[ev, kc]
        width = np.where(part, f[ev], wd)
        first = np.where(part, nq[ev] == 0, kc == 1)
        phe, qe, ste = ph[ev], qa[ev], st[ev]
        # (state, input) at the start of the piece with the event
        Zb = np.array(Z[ev])
        ep = np.flatnonzero(part)
        if ep.size:
            Zb[ep] = Zf[np.searchsorted(fi, ev[ep])]
        ew = np.flatnonzero(~part & (prev > 0))
        if ew.size:
            e_ = ev[ew]
            Zb[ew, :n] = np.einsum("aij,aj->ai", E5[ph[e_], qa[e_], prev[ew] - 1], Z[e_])
        coef = np.einsum("akj,aj->ak", bs.R[phe, qe], Zb)[:, ::-1]
        if ev.size > _VECTOR_LOCATE:
            tau, wrong = locate_many(coef, ste, ma[ev], wa[ev], ca[ev], wd, width, g_lo, g_hi,
                                     first, h)
        else:
            located = [_locate(rc, s_, m_, w_, c_, wd, wi, lo_, hi_, fi_, h)
                       for rc, s_, m_, w_, c_, wi, lo_, hi_, fi_ in zip(
                           coef.tolist(), ste.tolist(), ma[ev].tolist(), wa[ev].tolist(),
                           ca[ev].tolist(), width.tolist(), g_lo.tolist(), g_hi.tolist(),
                           first.tolist(), strict=True)]
            tau = np.array([lc[0] for lc in located])
            wrong = np.array([lc[1] for lc in located], dtype=bool)
        # the state there; a slide that stops has its hub rate set to zero (beam rates kept)
        xe = np.array(Zb[:, :n])
        moved = np.flatnonzero(tau > 0)
        if moved.size:
            xe[moved] = _taylor(bs, phe[moved], qe[moved], Zb[moved], tau[moved] / wd, stop=True)
        sl0 = np.flatnonzero(~ste & (tau <= 0))
        if sl0.size:
            ai = a[act[ev[sl0]]]
            s = np.einsum("ai,ai->a", xe[sl0, k_modes:], ai) / a2[act[ev[sl0]]]
            xe[sl0, k_modes:] -= s[:, None] * ai
        sl = ~ste
        lam = -wa[ev] - np.einsum("ai,ai->a", xe, hold[act[ev]])
        new_mode = np.where(sl & (np.abs(lam) <= ca[ev]), 0.0, -np.copysign(1.0, lam))
        new_mode[wrong] = 0.0
        idx = act[ev]
        x[idx] = xe
        mode[idx] = new_mode
        pos[idx] += np.where(part, nq[ev], kc - 1) * wd + tau
        count[idx] += 1
        over = np.flatnonzero(count[idx] > max_events)
        if over.size:
            raise SimulationError(
                f"the bearing changed phase more than {max_events} times in one substep near "
                f"t = {t0[idx[over[0]]]:.6f} s (stick-slip chattering); refine the substeps or "
                "check friction")
        act = idx[h - pos[idx] > tiny]
    return x, mode, count


def resolve_one(bs: BatchSteps, q: int, x0: np.ndarray, mode: float, w: float, c1: float,
                 a: np.ndarray, a2: float, hold: np.ndarray, h: float, max_events: int,
                 t0: float) -> tuple[np.ndarray, float, int]:
    """One member over one substep: :func:`resolve_batch` for a single member, without the
    gathers (cheaper when few members meet an event at once). The guard at the scan points
    comes from :attr:`BatchSteps.GE` and only the states needed are formed."""
    n = x0.size
    n_scan = bs.n_scan
    wd = bs.width
    K = bs.n_terms
    tiny = 1e-15 * h
    x = np.array(x0, float)
    z = np.empty(n + 1)
    zq = np.empty(n + 1)
    pos = 0.0
    count = 0
    while True:
        stuck = mode == 0
        ph = 1 if stuck else 0
        v = 0.0 if stuck else w - mode * c1
        E, R, T = bs.E[ph, q], bs.R[ph, q], bs.T[ph, q]
        r = h - pos
        nq = min(n_scan, int(r / wd))
        f = r - nq * wd
        if f <= tiny:
            f = 0.0
        z[:n] = x
        z[n] = v
        # guard row at the start, at the end of every whole piece and of the shorter last one
        raw = [float(x @ bs.guard[ph, q])]
        if nq:
            raw += (bs.GE[ph, q, :nq] @ z).tolist()
        zq[:] = z
        if f > 0:
            if nq:
                zq[:n] = E[(nq - 1) * n:nq * n] @ z
            cf = (R @ zq).tolist()
            t, p = f / wd, 0.0
            for ck in reversed(cf):
                p = p * t + ck
            raw.append(p)
        g = [c1 - abs(-w - c) for c in raw] if stuck else [mode * c for c in raw]
        n_pts = nq + (f > 0)
        k = next((i for i in range(1, n_pts + 1) if g[i] < 0), 0)
        if not k:
            if f > 0:
                return (f / wd) ** bs.powers @ (T @ zq).reshape(K, n), mode, count
            return E[(nq - 1) * n:nq * n] @ z, mode, count
        if k == 1:
            zb = z
        elif k <= nq:
            zb = np.append(E[(k - 2) * n:(k - 1) * n] @ z, v)
        else:  # the shorter last piece starts after nq whole ones
            zb = zq
        rc = (R @ zb).tolist()[::-1]
        width = wd if k <= nq else f
        tau, wrong = _locate(rc, stuck, mode, w, c1, wd, width, g[k - 1], g[k], k == 1, h)
        # the state there; a slide that stops has its hub rate set to zero (beam rates kept)
        if tau > 0:
            xe = (tau / wd) ** bs.powers @ ((T if stuck else bs.Ts[q]) @ zb).reshape(K, n)
        else:
            xe = np.array(zb[:n])
            if not stuck:
                rates = xe[a.size:]
                rates -= (float(rates @ a) / a2) * a
        if wrong:
            mode = 0.0
        else:
            lam = -w - float(xe @ hold)
            mode = 0.0 if (not stuck and abs(lam) <= c1) else -math.copysign(1.0, lam)
        x = xe
        pos += (k - 1) * wd + tau
        count += 1
        if count > max_events:
            raise SimulationError(
                f"the bearing changed phase more than {max_events} times in one substep near "
                f"t = {t0:.6f} s (stick-slip chattering); refine the substeps or check friction")
        if h - pos <= tiny:
            return x, mode, count
