"""Closed-form flows of a modal plant: each mode a 2 x 2 block, no matrix exponential.

A modal plant ``x = (q, p)``, ``q' = p``, ``p' = -omega^2 q - 2 zeta omega p + beta u`` (rigid
modes ``omega = 0`` allowed, ``0 <= zeta < 1``) has, per mode, the transition matrix

``Phi(tau) = e^(-zeta omega tau) [[c + zeta omega s / w_d, s / w_d],
[-omega^2 s / w_d, c - zeta omega s / w_d]]``, ``c, s = cos, sin(w_d tau)``,
``w_d = omega sqrt(1 - zeta^2)`` (``[[1, tau], [0, 1]]`` for a rigid mode), so everything the
costate search needs from a bang-bang control is a sum over its switches, vectorized over
switches and modes at once:

* the impulse response ``v(tau) = expm(A tau) b = beta (Phi_12, Phi_22)``;
* the step response ``F(tau) = int_0^tau v = beta ((1 - Phi_11) / omega^2, Phi_12)``
  (``beta (tau^2 / 2, tau)`` for a rigid mode), written without cancellation for small ``tau``;
* the terminal state ``x(tf) = Phi(tf) x0 + u_0 F(tf) + sum_i (u_i - u_(i-1)) F(tf - t_i)``.

This is a second, independent route to what :func:`slewopt.ocp.bangbang.propagate` computes
from the augmented matrix exponential of each arc (tested against it); the certificate's own
closed-form propagation (:func:`slewopt.ocp.certificate.certify`) steps arc by arc instead.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slewopt.ocp.bangbang import BangBang

__all__ = ["ModalFlow", "modal_structure"]

Array = NDArray[np.float64]


def modal_structure(A: Array) -> tuple[Array, Array] | None:
    """``(omega, zeta)`` if ``A = [[0, I], [-diag(omega^2), -diag(2 zeta omega)]]`` (a modal
    model, rigid modes allowed, ``0 <= zeta < 1``), else ``None``."""
    A = np.asarray(A, float)
    n = A.shape[0]
    if n % 2 or A.shape != (n, n):
        return None
    k = n // 2
    Kd, Dd = -A[k:, :k], -A[k:, k:]
    if (np.any(A[:k, :k]) or not np.array_equal(A[:k, k:], np.eye(k))
            or np.any(Kd - np.diag(np.diag(Kd))) or np.any(Dd - np.diag(np.diag(Dd)))
            or np.any(np.diag(Kd) < 0)):
        return None
    omega = np.sqrt(np.diag(Kd))
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(omega > 0, np.diag(Dd) / (2 * omega), 0.0)
    if np.any((omega == 0) & (np.diag(Dd) != 0)) or np.any(zeta >= 1) or np.any(zeta < 0):
        return None
    return omega, zeta


@dataclass(frozen=True, eq=False)
class ModalFlow:
    """Closed-form responses of a modal plant (see the module's description).

    Attributes
    ----------
    omega, zeta, beta : ndarray, shape (k,)
        Natural frequencies [rad/s] (0 for rigid modes), damping ratios and the input's
        modal participations (``b = (0, beta)``).
    """

    omega: Array
    zeta: Array
    beta: Array
    # per-mode constants (rigid modes get w_d = 1 and are overwritten column-wise)
    _rigid: NDArray[np.intp] = field(init=False, repr=False)
    _wd: Array = field(init=False, repr=False)
    _decay: Array = field(init=False, repr=False)
    _w2: Array = field(init=False, repr=False)
    _damped: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        w = np.asarray(self.omega, float)
        rigid = w == 0
        object.__setattr__(self, "_rigid", np.flatnonzero(rigid))
        object.__setattr__(self, "_wd", np.where(rigid, 1.0, w * np.sqrt(1.0 - self.zeta**2)))
        object.__setattr__(self, "_decay", self.zeta * w)
        object.__setattr__(self, "_w2", np.where(rigid, 1.0, w**2))
        object.__setattr__(self, "_damped", bool(np.any(self._decay)))

    @classmethod
    def of(cls, A: ArrayLike, b: ArrayLike) -> ModalFlow | None:
        """The flow of ``x' = A x + b u`` if ``A`` is modal and ``b`` acts on the velocity rows
        only, else ``None``."""
        A = np.asarray(A, float)
        b = np.asarray(b, float).reshape(-1)
        found = modal_structure(A)
        if found is None or b.size != A.shape[0]:
            return None
        k = b.size // 2
        if np.any(b[:k]):
            return None
        return cls(found[0], found[1], b[k:].copy())

    @property
    def n_modes(self) -> int:
        """Number of modes ``k`` (the state has ``2 k`` entries)."""
        return self.omega.size

    def _trig(self, tau: ArrayLike):
        """``tau`` as a column, ``w_d tau``, ``exp(-zeta omega tau)`` (``None`` if undamped),
        ``cos`` and ``sin(w_d tau) / w_d``, shape ``(len(tau), k)``."""
        tau = np.asarray(tau, float).reshape(-1, 1)
        arg = self._wd * tau
        e = np.exp(-self._decay * tau) if self._damped else None
        return tau, arg, e, np.cos(arg), np.sin(arg) / self._wd

    def transition(self, tau: ArrayLike) -> tuple[Array, Array, Array, Array]:
        """Entries ``Phi_11, Phi_12, Phi_21, Phi_22`` of each mode's transition matrix,
        shape ``(len(tau), k)``."""
        tau, _, e, c, sd = self._trig(tau)
        if e is None:
            f11, f12, f21, f22 = c, sd, -self._w2 * sd, c.copy()
        else:
            a_sd = self._decay * sd
            f11, f12, f21, f22 = e * (c + a_sd), e * sd, -e * self._w2 * sd, e * (c - a_sd)
        r = self._rigid
        if r.size:
            f11[:, r], f12[:, r], f21[:, r], f22[:, r] = 1.0, tau, 0.0, 1.0
        return f11, f12, f21, f22

    def impulse(self, tau: ArrayLike) -> Array:
        """``expm(A tau) b`` for each ``tau``, shape ``(len(tau), 2 k)``."""
        tau, _, e, c, sd = self._trig(tau)
        if e is None:
            f12, f22 = sd, c
        else:
            f12, f22 = e * sd, e * (c - self._decay * sd)
        r = self._rigid
        if r.size:
            f12[:, r], f22[:, r] = tau, 1.0
        return np.hstack([self.beta * f12, self.beta * f22])

    def step(self, tau: ArrayLike) -> Array:
        """``int_0^tau expm(A s) b ds`` for each ``tau``, shape ``(len(tau), 2 k)``."""
        tau, arg, e, _, sd = self._trig(tau)
        # 1 - Phi_11 = (1 - e) + 2 e sin^2(arg / 2) - a e s / w_d, each term without cancellation
        half = 2 * np.sin(0.5 * arg) ** 2
        if e is None:
            one_minus, p = half, sd
        else:
            one_minus = -np.expm1(-self._decay * tau) + e * half - self._decay * e * sd
            p = e * sd
        q = one_minus / self._w2
        r = self._rigid
        if r.size:
            q[:, r], p[:, r] = 0.5 * tau**2, tau
        return np.hstack([self.beta * q, self.beta * p])

    def adjoint(self, lam: ArrayLike, tau: ArrayLike) -> Array:
        """``expm(A^T tau) lam`` for each ``tau`` (the costate ``tau`` before its final value
        ``lam``), shape ``(len(tau), 2 k)``."""
        lam = np.asarray(lam, float)
        k = self.n_modes
        f11, f12, f21, f22 = self.transition(tau)
        lq, lp = lam[:k], lam[k:]
        return np.hstack([f11 * lq + f21 * lp, f12 * lq + f22 * lp])

    def free(self, x0: ArrayLike, tau: float) -> Array:
        """``expm(A tau) x0``, shape ``(2 k,)``."""
        x0 = np.asarray(x0, float)
        k = self.n_modes
        f11, f12, f21, f22 = (f[0] for f in self.transition([tau]))
        q, p = x0[:k], x0[k:]
        return np.concatenate([f11 * q + f12 * p, f21 * q + f22 * p])

    def sigma_envelope(self, lam: ArrayLike) -> tuple[float, float, Array]:
        """Bounds of the switching function ``sigma(tau) = lam^T expm(A tau) b``.

        ``sigma(tau) = c1 tau + c0 + sum_k s_k(tau)``: the rigid modes give the straight line
        (``c1 = sum beta_r lam_q,r``, ``c0 = sum beta_r lam_p,r``) and each flexible mode
        ``s_k = beta_k e^(-zeta omega tau) ((lam_q - zeta omega lam_p) sin(w_d tau) / w_d +
        lam_p cos(w_d tau))``, so ``|s_k^(j)(tau)| <= amp_k omega_k^j`` for ``tau >= 0`` and
        every derivative order ``j`` (the pair of eigenvalues ``-zeta omega +- i w_d`` has
        modulus ``omega``), with ``amp_k = |beta_k| sqrt(((lam_q - zeta omega lam_p) / w_d)^2 +
        lam_p^2)``.

        Returns
        -------
        c1, c0 : float
            The rigid line's slope and value at ``tau = 0``.
        amp : ndarray, shape (k,)
            ``amp_k`` (0 for rigid modes).
        """
        lam = np.asarray(lam, float)
        k = self.n_modes
        lq, lp = lam[:k], lam[k:]
        rigid = self.omega == 0
        c1 = float(np.sum((self.beta * lq)[rigid]))
        c0 = float(np.sum((self.beta * lp)[rigid]))
        amp = np.abs(self.beta) * np.hypot((lq - self._decay * lp) / self._wd, lp)
        return c1, c0, np.where(rigid, 0.0, amp)

    def zero_window(self, lam: ArrayLike, tf: float) -> tuple[float, float] | None:
        """``[t_lo, t_hi]`` in ``[0, tf]`` outside which ``sigma(t) = lam^T expm(A (tf - t)) b``
        provably has no zero, or ``None`` when it has no zero at all: where
        ``|c1 tau + c0| > sum_k amp_k`` (:meth:`sigma_envelope`) the rigid line leaves no room
        for one. The whole interval when there is no rigid mode."""
        c1, c0, amp = self.sigma_envelope(lam)
        bound = float(np.sum(amp))
        if not np.any(self.omega == 0) or not np.isfinite(bound):
            return 0.0, tf
        if c1 == 0:
            return None if abs(c0) > bound else (0.0, tf)
        ta, tb = sorted(((-c0 - bound) / c1, (-c0 + bound) / c1))  # in tau = tf - t
        lo, hi = max(tf - tb, 0.0), min(tf - ta, tf)
        if lo > hi:
            return None
        return lo, hi

    def bang_bang(self, x0: ArrayLike, bang: BangBang) -> tuple[Array, Array, Array, Array]:
        """Everything the costate search needs from the bang-bang control ``bang``.

        Returns
        -------
        x_tf : ndarray, shape (2 k,)
            The terminal state.
        free : ndarray, shape (2 k,)
            ``expm(A tf) x0``.
        v0 : ndarray, shape (2 k,)
            ``expm(A tf) b``.
        V : ndarray, shape (N, 2 k)
            ``expm(A (tf - t_i)) b``, one row per switch.
        """
        tf = bang.tf
        tau = tf - np.array([0.0, *bang.switch_times])
        u = bang.arc_values
        Vall = self.impulse(tau)
        F = self.step(tau)
        jumps = np.concatenate([[u[0]], np.diff(u)])
        free = self.free(x0, tf)
        x_tf = free + jumps @ F
        return x_tf, free, Vall[0], Vall[1:]
