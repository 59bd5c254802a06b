"""The paper's Fig 7: the tracking bound mu of Eq 22, maximized along each reference, over
(alpha, u_max).

For law II (Eq 17) the rate of the error energy U of Eq 18 is (Eq 21)

    dU/dt = -a1 dtheta' { g2 dtheta' + [g1 D theta + g2 D theta' + g3 D rq] },

with ``D() = ()_r - ()_ref`` the open-loop flexible response to ``u_ref`` minus the rigid
reference. U decreases wherever ``|dtheta'| > mu = |g1 D theta + g2 D theta' + g3 D rq| / g2``
(Eq 22), so ``max_t mu(t)`` measures how nearly the rigid reference satisfies the flexible
equations of motion: the smaller, the more of the state space the Lyapunov argument covers.

The surface is evaluated in closed form for the whole grid at once (:func:`mu_max_batch`): on
each smooth piece of a reference torque (polynomial plus one sinusoid) every mode's response is
a particular solution (polynomial and sinusoid) plus a damped oscillation, and the rigid
reference is one more rigid mode, so ``g . D(t)`` at every sample of every reference is a sum
of a polynomial, one sinusoid and one damped sinusoid per flexible mode, evaluated for all
samples in a few array operations. The per-point path (one exact open-loop response per grid
point, :func:`tracking_deltas`) stays as ``method="per-point"``, the reference the closed form
is benchmarked and tested against.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from slewopt.model.modal import ModalModel
from slewopt.references.profile import Profile
from slewopt.references.response import open_loop_response

__all__ = ["MU_RATE", "MuSurface", "mu_max", "mu_max_batch", "mu_surface", "mu_times",
           "tracking_deltas"]

#: Samples per second along a reference where max mu is taken (Fig 7 and the search alike).
MU_RATE = 1000.0

#: Samples x profiles evaluated per array pass of :func:`mu_max_batch` (memory ~ 50 bytes each).
_CHUNK_SAMPLES = 2_000_000
_BLOCK = 64  # samples per block of the mode sum (one small matrix product per block)
_MAX_GROWTH = 600.0  # largest sigma t_f for which exp(sigma t0) stays far from overflow


def mu_times(tf: float, rate: float = MU_RATE) -> np.ndarray:
    """The grid on ``[0, tf]`` that ``max mu`` is taken on."""
    if not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"rate = {rate!r}: must be a finite number > 0 [Hz]")
    return np.linspace(0.0, tf, _mu_intervals(tf, rate) + 1)


def _mu_intervals(tf: float, rate: float) -> int:
    return max(int(np.ceil(tf * rate)), 2)


def _output_rows(modal: ModalModel) -> tuple[np.ndarray, np.ndarray, bool]:
    """Rows of ``C`` and ``D`` (shape (3, n_states), (3,)) for angle, rate and root quantity,
    and whether the model has a root quantity (its row is zero otherwise)."""
    name = "theta" if "theta" in modal.output_names else "position"
    has_rq = "root_quantity" in modal.output_names
    C = np.zeros((3, modal.n_states))
    D = np.zeros(3)
    for r, nm in enumerate((name, "rate", "root_quantity")):
        if nm == "root_quantity" and not has_rq:
            continue
        i = modal.output_index(nm)
        C[r], D[r] = modal.C[i], modal.D[i, 0]
    return C, D, has_rq


def tracking_deltas(modal: ModalModel, profile: Profile, beam_inertia: float,
                    t: np.ndarray) -> np.ndarray:
    """``D() = ()_r - ()_ref`` at times ``t``: rows angle, rate, root quantity (shape (3, n_t)).

    ``()_r`` is the exact open-loop response of ``modal`` to the profile's torque, ``()_ref``
    the profile's rigid motion with ``(lo S0 - M0)_ref = J_b theta_ref''`` (``beam_inertia``
    ``J_b``; the root row is zero for models without a root quantity).
    """
    t = np.asarray(t, float)
    r = open_loop_response(modal, profile, times=t)
    th, rate, acc = profile.states(t)
    name = "theta" if "theta" in modal.output_names else "position"
    d_rq = (r.output("root_quantity") - beam_inertia * np.asarray(acc)
            if "root_quantity" in modal.output_names else np.zeros(t.size))
    return np.vstack([r.output(name) - np.asarray(th), r.output("rate") - np.asarray(rate),
                      d_rq])


def mu_max(deltas: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """``max_t mu(t)`` of Eq 22 for gain rows ``[g1, g2, g3]`` (inf where ``g2 = 0``)."""
    g = np.atleast_2d(np.asarray(gains, float))
    num = np.max(np.abs(g @ deltas), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(g[:, 1] > 0, num / np.where(g[:, 1] > 0, g[:, 1], 1.0), np.inf)


def _check_gains(gains) -> np.ndarray:
    g = np.asarray(gains, float)
    if g.shape != (3,) or not np.all(np.isfinite(g)) or not g[1] > 0:
        raise ValueError(f"gains = {gains!r}: need three finite numbers with g2 > 0 (Eq 22 "
                         "divides by g2)")
    return g


class _NoClosedFormError(Exception):
    """The closed form does not apply (an overdamped mode or a resonant torque piece)."""


def _segment_pieces(modal: ModalModel, prof: list[Profile], segs: list[tuple], w: np.ndarray,
                    d: float, g: np.ndarray, jb_rq: float) -> dict[str, np.ndarray]:
    """Closed-form coefficients of ``g . D(t)`` on every piece of profiles that share a
    segment structure.

    Returns arrays over (profile, piece): ``t0``, ``L`` (start, length), ``poly`` (ascending
    coefficients in ``tau = t - t0`` of the state part), ``upoly`` (of the torque feedthrough),
    ``nu``, ``trig`` and ``utrig`` (complex amplitude ``Q`` of ``Re(Q exp(i nu tau))``), and
    over (profile, piece, flexible mode) ``hom`` (complex ``H`` of
    ``Re(H exp((-sigma + i omega_d) tau))``).
    """
    k = modal.n_modes
    P, S = len(prof), len(segs[0])
    deg = max(len(s.poly) for s in segs[0])  # polynomial coefficients of the torque pieces
    # modes: the model's (rigid first) and the rigid reference as one more rigid mode,
    # I theta_ref'' = u, entering D() with the opposite sign
    omega = np.append(modal.omega, 0.0)
    zeta = np.append(modal.zeta, 0.0)
    inertia = np.array([p.inertia for p in prof])
    b = np.empty((P, k + 1))
    b[:, :k] = modal.B[k:, 0]
    b[:, k] = 1.0 / inertia
    w_eta = np.append(w[:k], -g[0])
    w_v = np.append(w[k:], -g[1])
    d_tot = d - jb_rq / inertia  # torque feedthrough: D u of the outputs, -g3 J_b u / I of ref
    flex = omega > 0
    if np.any(zeta[flex] >= 1):
        raise _NoClosedFormError
    sig = zeta * omega
    wd = omega * np.sqrt(np.clip(1 - zeta**2, 0.0, None))
    eta = np.zeros((P, k + 1))
    eta[:, :k] = [modal.rest_state(p.start)[:k] for p in prof]
    eta[:, k] = [p.start for p in prof]
    v = np.zeros((P, k + 1))
    n_c = deg + 2
    out = {"t0": np.empty((P, S)), "L": np.empty((P, S)), "poly": np.zeros((P, S, n_c)),
           "upoly": np.zeros((P, S, n_c)), "nu": np.zeros((P, S)),
           "trig": np.zeros((P, S), complex), "utrig": np.zeros((P, S), complex),
           "hom": np.zeros((P, S, int(flex.sum())), complex)}
    om2, fl = omega**2, np.flatnonzero(flex)
    for j in range(S):
        pieces = [s[j] for s in segs]
        t0 = np.array([s.t0 for s in pieces])
        L = np.array([s.t1 - s.t0 for s in pieces])
        c = np.zeros((P, n_c))
        for i, s in enumerate(pieces):
            c[i, :len(s.poly)] = s.poly
        nu = np.array([s.nu for s in pieces])
        camp = np.array([s.cos_amp - 1j * s.sin_amp for s in pieces])
        # particular polynomial of eta: flexible modes from the top coefficient down, rigid
        # modes by integrating twice
        q = np.zeros((P, k + 1, n_c + 2))
        bc = b[:, :, None] * c[:, None, :]
        for i in range(n_c - 1, -1, -1):
            rhs = bc[:, fl, i] - 2 * sig[fl] * (i + 1) * q[:, fl, i + 1] - (
                (i + 2) * (i + 1) * q[:, fl, i + 2])
            q[:, fl, i] = rhs / om2[fl]
        rig = np.flatnonzero(~flex)
        i_ = np.arange(n_c)
        q[:, rig, 2:] = bc[:, rig, :] / ((i_ + 1) * (i_ + 2))
        # particular sinusoid of eta: Q exp(i nu tau)
        den = om2[None, :] - nu[:, None] ** 2 + 2j * sig[None, :] * nu[:, None]
        has_trig = np.abs(camp) > 0
        if np.any(has_trig[:, None] & (np.abs(den) <= 1e-9 * np.maximum(om2, nu[:, None] ** 2
                                                                           + 1e-300))):
            raise _NoClosedFormError
        Q = np.where(has_trig[:, None], b * camp[:, None] / np.where(den == 0, 1.0, den), 0.0)
        # homogeneous part from the state at the start of the piece
        e0 = eta - q[:, :, 0] - Q.real
        e1 = v - q[:, :, 1] - (1j * nu[:, None] * Q).real
        q[:, rig, 0] += e0[:, rig]
        q[:, rig, 1] += e1[:, rig]
        A1 = e0[:, fl]
        A2 = (e1[:, fl] + sig[fl] * A1) / wd[fl]
        # state at the end of the piece
        Lp = L[:, None, None] ** np.arange(n_c + 2)
        dq = q[:, :, 1:] * np.arange(1, n_c + 2)
        eta_n = np.sum(q * Lp, axis=2) + (Q * np.exp(1j * nu[:, None] * L[:, None])).real
        v_n = np.sum(dq * Lp[:, :, :-1], axis=2) + (
            1j * nu[:, None] * Q * np.exp(1j * nu[:, None] * L[:, None])).real
        ex = np.exp(-sig[fl] * L[:, None])
        cs, sn = np.cos(wd[fl] * L[:, None]), np.sin(wd[fl] * L[:, None])
        eta_n[:, fl] += ex * (A1 * cs + A2 * sn)
        v_n[:, fl] += ex * ((-sig[fl] * A1 + wd[fl] * A2) * cs
                            + (-sig[fl] * A2 - wd[fl] * A1) * sn)
        # projections on g . D: w_eta eta + w_v eta'
        dqp = np.zeros_like(q)
        dqp[:, :, :-1] = dq
        poly = np.einsum("k,pki->pi", w_eta, q) + np.einsum("k,pki->pi", w_v, dqp)
        out["poly"][:, j] = poly[:, :n_c]  # degree <= len(torque poly) + 1 < n_c
        out["upoly"][:, j] = d_tot[:, None] * c
        out["trig"][:, j] = np.sum((w_eta + 1j * nu[:, None] * w_v) * Q, axis=1)
        out["utrig"][:, j] = d_tot * camp
        out["nu"][:, j] = nu
        hc = w_eta[fl] * A1 + w_v[fl] * (-sig[fl] * A1 + wd[fl] * A2)
        hs = w_eta[fl] * A2 + w_v[fl] * (-sig[fl] * A2 - wd[fl] * A1)
        out["hom"][:, j] = hc - 1j * hs
        out["t0"][:, j], out["L"][:, j] = t0, L
        eta, v = eta_n, v_n
    out["lam"] = (-sig[fl] + 1j * wd[fl])
    return out


def _take(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    return np.take_along_axis(a, idx, axis=1)


def mu_max_batch(modal: ModalModel, profiles: Sequence[Profile], gains: np.ndarray,
                 beam_inertia: float, *, rate: float = MU_RATE) -> np.ndarray:
    """``max_t mu(t)`` of Eq 22 along each of many profiles at once, in closed form.

    The same numbers as ``mu_max(tracking_deltas(modal, p, beam_inertia, mu_times(p.tf,
    rate)), gains)`` for every profile ``p`` (to round-off), without a per-profile loop over
    its samples: see the module docstring. Models with an overdamped mode, or a torque piece
    whose sinusoid is resonant with an undamped mode, are evaluated per profile instead.

    Parameters
    ----------
    modal : ModalModel
        The flexible model whose open-loop response defines ``()_r``.
    profiles : sequence of Profile
        The rigid references (any family; profiles sharing a piece structure are evaluated
        together).
    gains : array_like
        ``[g1, g2, g3]`` with ``g2 > 0`` (SI).
    beam_inertia : float
        ``J_b`` of the rigid root quantity.
    rate : float
        Samples per second along each reference (``mu_times``).

    Returns
    -------
    ndarray, shape (len(profiles),)
        ``max mu`` [rad/s].
    """
    g = _check_gains(gains)
    if not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"rate = {rate!r}: must be a finite number > 0 [Hz]")
    Crow, Drow, has_rq = _output_rows(modal)
    w = g @ Crow
    d = float(g @ Drow)
    jb_rq = g[2] * beam_inertia if has_rq else 0.0
    out = np.empty(len(profiles))
    segs = [p.segments() for p in profiles]
    groups: dict[tuple, list[int]] = {}
    for i, ss in enumerate(segs):
        key = tuple((len(s.poly), bool(s.cos_amp or s.sin_amp)) for s in ss)
        groups.setdefault(key, []).append(i)
    for members in groups.values():
        members = sorted(members, key=lambda i: profiles[i].tf)  # chunks of similar length
        n_int = np.array([_mu_intervals(profiles[i].tf, rate) for i in members])
        per = max(1, _CHUNK_SAMPLES // int(n_int.max() + 1))
        for lo in range(0, len(members), per):
            mem = members[lo:lo + per]
            try:
                pc = _segment_pieces(modal, [profiles[i] for i in mem], [segs[i] for i in mem],
                                     w, d, g, jb_rq)
                out[mem] = _evaluate(pc, np.array([profiles[i].tf for i in mem]),
                                     n_int[lo:lo + per]) / g[1]
            except _NoClosedFormError:
                for i in mem:
                    p = profiles[i]
                    out[i] = mu_max(tracking_deltas(modal, p, beam_inertia,
                                                    mu_times(p.tf, rate)), g)[0]
    return out


def _evaluate(pc: dict[str, np.ndarray], tf: np.ndarray, n_int: np.ndarray) -> np.ndarray:
    """``max |g . D|`` over each profile's grid ``linspace(0, tf, n_int + 1)``.

    The samples are taken in blocks of ``B``. On a block inside one torque piece the
    polynomial part is Taylor-shifted to the block's first sample (a polynomial in the sample
    number ``r``), and the damped sinusoids are written in global time, ``Re(H exp(lam (t -
    t0))) = Re(H' exp(lam t))`` with ``H' = H exp(-lam t0)`` and ``exp(lam (B b + r) h) =
    exp(lam B b h) exp(lam r h)``: every block is one small matrix product over the modes and
    the powers of ``r``. Samples of a block past a piece boundary, and the last sample (where
    the torque is off), are evaluated one by one with their own piece's coefficients.
    """
    P = tf.size
    h = tf / n_int
    B = _BLOCK
    n_blk = -(-(int(n_int.max()) + 1) // B)
    n_k = n_blk * B
    kk = np.arange(n_k)
    valid = kk[None, :] <= n_int[:, None]
    # first sample of each piece: the smallest k with k h >= t0 (as the per-point grid)
    t0 = pc["t0"]
    k0 = np.ceil(t0 / h[:, None]).astype(np.int64)
    k0 -= ((k0 - 1) * h[:, None] >= t0) & (k0 > 0)
    k0 += k0 * h[:, None] < t0
    jump = np.zeros((P, n_k + 1), np.int64)
    np.add.at(jump, (np.repeat(np.arange(P), t0.shape[1] - 1), np.minimum(k0[:, 1:], n_k)
                     .ravel()), 1)
    idx = np.cumsum(jump[:, :n_k], axis=1)  # the piece of each sample
    first = idx[:, ::B]
    tb = np.arange(n_blk)[None, :] * B * h[:, None] - _take(t0, first)  # tau at block starts
    # polynomial part (state and torque feedthrough) shifted to each block's first sample
    coef = _take_rows(pc["poly"] + pc["upoly"], first)  # (P, n_blk, nc)
    nc = coef.shape[2]
    shifted = np.zeros_like(coef)
    for m in range(nc):  # d_m = p^(m)(tb) h^m / m!
        acc = np.zeros(coef.shape[:2])
        for i in range(nc - 1, m - 1, -1):
            acc = acc * tb + coef[:, :, i] * math.comb(i, m)
        shifted[:, :, m] = acc * (h[:, None] ** m)
    R = np.arange(B, dtype=float)[None, :] ** np.arange(nc)[:, None]  # (nc, B)
    blocks = (shifted.reshape(-1, nc) @ R).reshape(P, n_blk, B)
    lam = pc["lam"]
    if lam.size:
        if np.max(-lam.real) * np.max(tf) > _MAX_GROWTH:  # exp(-lam t0) would overflow
            raise _NoClosedFormError
        Hg = pc["hom"] * np.exp(-lam[None, None, :] * t0[:, :, None])  # (P, S, F)
        Er = np.exp(lam[None, None, :] * (np.arange(B)[None, :, None] * h[:, None, None]))
        Eb = np.exp(lam[None, None, :] * (np.arange(n_blk)[None, :, None] * B
                                          * h[:, None, None]))
        G = _take_rows(Hg, first) * Eb  # (P, n_blk, F)
        left = np.concatenate([G.real, -G.imag], axis=2)
        right = np.concatenate([Er.real, Er.imag], axis=2).transpose(0, 2, 1)
        blocks += np.matmul(left, right)
    s = blocks.reshape(P, n_k)
    trig = bool(np.any(pc["trig"]) or np.any(pc["utrig"]))
    if trig:  # sinusoidal torque pieces: sample by sample
        tau = kk[None, :] * h[:, None] - _take(t0, idx)
        s = s + (_take(pc["trig"] + pc["utrig"], idx)
                 * np.exp(1j * _take(pc["nu"], idx) * tau)).real
    # samples past a piece boundary inside their block, and the last one (t = tf, torque off)
    fix_p, fix_k = np.nonzero(valid & ((idx != np.repeat(first, B, axis=1))
                                       | (kk[None, :] == n_int[:, None])))
    if fix_p.size:
        last = fix_k == n_int[fix_p]
        j = idx[fix_p, fix_k]
        t_s = np.where(last, tf[fix_p], fix_k * h[fix_p])
        tau = t_s - t0[fix_p, j]
        on = (~last)[:, None]
        c = pc["poly"][fix_p, j] + np.where(on, pc["upoly"][fix_p, j], 0.0)
        val = np.zeros(fix_p.size)
        for i in range(c.shape[1] - 1, -1, -1):
            val = val * tau + c[:, i]
        if trig:
            q = pc["trig"][fix_p, j] + np.where(~last, pc["utrig"][fix_p, j], 0.0)
            val += (q * np.exp(1j * pc["nu"][fix_p, j] * tau)).real
        if lam.size:
            val += np.sum(pc["hom"][fix_p, j] * np.exp(lam[None, :] * tau[:, None]),
                          axis=1).real
        s[fix_p, fix_k] = val
    return np.max(np.where(valid, np.abs(s), 0.0), axis=1)


def _take_rows(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``a[p, idx[p, b], :]`` for a (P, S, F) table and (P, n) indices: shape (P, n, F)."""
    return a[np.arange(a.shape[0])[:, None], idx]


@dataclass(frozen=True)
class MuSurface:
    """``max_t mu(t)`` of Eq 22 on a grid of (shape parameter, reference torque).

    Attributes
    ----------
    alpha : ndarray, shape (n_a,)
    u_max : ndarray, shape (n_u,)
        Reference torques [N m].
    mu_max : ndarray, shape (n_a, n_u)
        Largest mu along each reference, over ``[0, t_f]`` [rad/s].
    gains : ndarray, shape (3,)
        The law II gains mu was computed for (SI).
    n_flexible : int
        Flexible modes of the model.
    """

    alpha: np.ndarray
    u_max: np.ndarray
    mu_max: np.ndarray
    gains: np.ndarray
    n_flexible: int

    def plot(self, path=None, *, torque_unit: str = "N*m", torque_scale: float = 1.0,
             rate_unit: str = "deg/s", rate_scale: float | None = None):
        """Fig 7 (log colour scale, default degrees per second): matplotlib figure."""
        from slewopt.design.plots import plot_mu_surface

        return plot_mu_surface(self, path, torque_unit=torque_unit, torque_scale=torque_scale,
                               rate_unit=rate_unit, rate_scale=rate_scale)


def mu_surface(modal: ModalModel, make_profile: Callable[[float, float], Profile],
               alpha: np.ndarray, u_max: np.ndarray, gains: np.ndarray, beam_inertia: float,
               *, rate: float = MU_RATE, method: str = "closed-form") -> MuSurface:
    """Sweep ``max mu`` over ``alpha`` x ``u_max`` (Fig 7).

    Parameters
    ----------
    modal : ModalModel
        The flexible model whose open-loop response defines ``()_r``.
    make_profile : callable
        ``make_profile(alpha, u_max) -> Profile``, the rigid reference.
    alpha, u_max : ndarray
        Grid axes.
    gains : array_like
        ``[g1, g2, g3]`` with ``g2 > 0`` (SI).
    beam_inertia : float
        ``J_b`` of the rigid root quantity.
    rate : float
        Samples per second along each reference (the maximum is taken on this grid; it must
        resolve the highest mode kept, see the convergence test).
    method : {"closed-form", "per-point"}
        The whole grid at once (:func:`mu_max_batch`), or one exact open-loop response per
        grid point (:func:`tracking_deltas`; the slow reference).
    """
    g = _check_gains(gains)
    if method not in ("closed-form", "per-point"):
        raise ValueError(f"method = {method!r}: must be 'closed-form' or 'per-point'")
    alpha = np.asarray(alpha, float)
    u_max = np.asarray(u_max, float)
    profiles = [make_profile(float(a), float(u)) for a in alpha for u in u_max]
    if method == "closed-form":
        flat = mu_max_batch(modal, profiles, g, beam_inertia, rate=rate)
    else:
        flat = np.array([mu_max(tracking_deltas(modal, p, beam_inertia, mu_times(p.tf, rate)),
                                g)[0] for p in profiles])
    return MuSurface(alpha, u_max, flat.reshape(alpha.size, u_max.size), g, modal.n_modes - 1)
