"""Stability of the sampled loop: the Lyapunov proof covers the continuous loop only.

The 75 Hz loop with its zero-order hold, encoder-derived rate filter and (optionally) one sample
of computation delay is linear between samples, so on the linear model its stability is the
spectral radius of one period's transition map:

    x+ = Phi x + Gamma u,    z+ = Af z + Bf theta,    rate_m = Cf z + Df theta,
    u = -(g1 theta + g2 rate_m + g3 (C_rq x + D_rq u_prev))
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.signal

from slewopt.loop.sensors import DigitalFilter
from slewopt.model.modal import ModalModel, hub_rows, with_damping

__all__ = ["SampledStability", "critical_damping", "sampled_loop_matrices",
           "sampled_loop_stability", "spectral_margins"]


@dataclass(frozen=True)
class SampledStability:
    """Eigenvalues of the sampled closed loop over one control period.

    Attributes
    ----------
    eigenvalues : ndarray
        Discrete-time eigenvalues.
    spectral_radius : float
        Largest magnitude (< 1: asymptotically stable; the rigid mode's integrator makes
        regulation marginal only without position feedback).
    worst_frequency_hz : float
        Frequency of the least stable eigenvalue, ``|angle(z)| / (2 pi T)``.
    """

    eigenvalues: np.ndarray
    spectral_radius: float
    worst_frequency_hz: float

    @property
    def stable(self) -> bool:
        """Spectral radius below one."""
        return self.spectral_radius < 1.0

    @property
    def margin(self) -> float:
        """``1 - spectral_radius``."""
        return 1.0 - self.spectral_radius


def sampled_loop_matrices(modal: ModalModel, sample_rate: float,
                          rate_filter: DigitalFilter | None = None, *,
                          delay: bool = False) -> np.ndarray:
    """The sampled loop's one-period map, affine in the gains: ``M(g) = M[0] + g1 M[1] +
    g2 M[2] + g3 M[3]`` (shape (4, N, N)), so many gain sets on one plant cost one matrix
    exponential (:func:`spectral_margins`).

    Parameters are those of :func:`sampled_loop_stability`.
    """
    T = 1.0 / sample_rate
    n = modal.n_states
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = modal.A
    aug[:n, n] = modal.B[:, 0]
    E = scipy.linalg.expm(aug * T)
    Phi, Gam = E[:n, :n], E[:n, n]
    rows = hub_rows(modal)
    c_th, c_r, c_rq, d_rq = rows.theta, rows.rate, rows.rq, rows.d_rq
    if rate_filter is not None:
        Af, Bf, Cf, Df = scipy.signal.tf2ss(rate_filter.b, rate_filter.a)
        Bf, Cf, Df = Bf[:, 0], Cf[0], float(Df[0, 0])
    else:
        Af, Bf, Cf, Df = np.zeros((0, 0)), np.zeros(0), np.zeros(0), 0.0
    m = Af.shape[0]
    # state s = (x, z, u_prev, u_prev2); u_k = K s. The gauges see the torque acting just before
    # t_k: u_{k-1} without delay, u_{k-2} with it (the command computed at t_{k-1} starts then).
    N = n + m + 2
    i_p1, i_p2 = n + m, n + m + 1
    # K = g1 K1 + g2 K2 + g3 K3
    Ks = np.zeros((3, N))
    Ks[0, :n] = -c_th
    Ks[1, :n] = -(Df * c_th if rate_filter is not None else c_r)
    Ks[1, n:n + m] = -Cf
    Ks[2, :n] = -c_rq
    Ks[2, i_p2 if delay else i_p1] = -d_rq
    out = np.zeros((4, N, N))
    M = out[0]
    M[:n, :n] = Phi
    if delay:
        M[:n, i_p1] += Gam
    if m:
        M[n:n + m, :n] = np.outer(Bf, c_th)
        M[n:n + m, n:n + m] = Af
    M[i_p2, i_p1] = 1.0
    for j in range(3):
        if not delay:
            out[1 + j, :n] = np.outer(Gam, Ks[j])
        out[1 + j, i_p1] = Ks[j]
    return out


def spectral_margins(matrices: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """``1 -`` spectral radius of the sampled loop for every gain row (shape (n, 3)) on the
    plant of ``matrices`` (:func:`sampled_loop_matrices`), one batched eigenvalue call."""
    g = np.atleast_2d(np.asarray(gains, float))
    M = matrices[0] + np.einsum("pj,jab->pab", g, matrices[1:])
    return 1.0 - np.max(np.abs(np.linalg.eigvals(M)), axis=1)


def sampled_loop_stability(modal: ModalModel, gains: np.ndarray, sample_rate: float,
                           rate_filter: DigitalFilter | None = None, *,
                           delay: bool = False) -> SampledStability:
    """Spectral radius of the linear sampled loop of law I/II (references do not matter).

    Parameters
    ----------
    modal : ModalModel
        The plant.
    gains : array_like
        ``[g1, g2, g3]`` (SI).
    sample_rate : float
        Control rate [Hz].
    rate_filter : DigitalFilter, optional
        Encoder-to-rate filter at ``sample_rate`` (None: the true rate is sampled).
    delay : bool
        Apply each command one sample late (computation delay).
    """
    g = np.asarray([float(v) for v in gains])
    T = 1.0 / sample_rate
    mats = sampled_loop_matrices(modal, sample_rate, rate_filter, delay=delay)
    ev = np.linalg.eigvals(mats[0] + np.tensordot(g, mats[1:], axes=1))
    i = int(np.argmax(np.abs(ev)))
    return SampledStability(ev, float(np.abs(ev[i])), float(abs(np.angle(ev[i])) / (2 * np.pi * T)))


def critical_damping(modal: ModalModel, gains: np.ndarray, sample_rate: float,
                     rate_filter: DigitalFilter | None = None, *, delay: bool = False,
                     zeta_max: float = 0.5, tol: float = 1e-4) -> float | None:
    """Least uniform modal damping of the flexible modes that makes the sampled loop stable.

    Bisection on ``zeta`` (the plant's own damping is replaced). Returns 0.0 if the undamped
    plant is already stable and ``None`` if even ``zeta_max`` does not stabilize the loop (the
    instability is then not a lightly damped mode's: e.g. gains too high for the sample rate).
    By construction the returned value is stable and ``value - tol`` is not (stability need not
    be monotone in ``zeta`` in general; it is for a lightly damped mode destabilized by lag).
    """
    if not 0 < zeta_max < 1:
        raise ValueError(f"zeta_max = {zeta_max!r}: must be in (0, 1)")
    if not 0 < tol < zeta_max:
        raise ValueError(f"tol = {tol!r}: must be in (0, zeta_max = {zeta_max!r})")

    def stable(zeta: float) -> bool:
        return sampled_loop_stability(with_damping(modal, zeta), gains, sample_rate,
                                      rate_filter, delay=delay).stable

    if stable(0.0):
        return 0.0
    if not stable(zeta_max):
        return None
    lo, hi = 0.0, zeta_max
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if stable(mid) else (mid, hi)
    return hi
