"""Lyapunov tools: U of Eqs 8/18, its rate (Eq 9), the continuous law I loop, mu of Eq 22.

With the a-coefficients implied by the gains (``a2 = a1 g1``, ``a4 = a1 g2``,
``a3 = a1 (1 + g3 / 4)``, for four beams; ``N`` beams in general: ``g3 = N (a3 - a1) / a1``),

    U = a1 T_hub + a2 (theta - theta_f)^2 / 2 + a3 (T_beams + T_tips + V_strain)      (Eq 8)
    dU/dt = theta' [a1 u + a2 (theta - theta_f) + N (a3 - a1) (lo S0 - M0)]        (Eq 9)

and law I makes ``dU/dt = -a4 theta'^2``. Eq 9 holds exactly for the complete discretized model
(every mode kept), where ``lo S0 - M0`` satisfies the hub equation exactly.

Tracking (Eqs 18-22). With ``x_r`` the open-loop flexible response of the design model to
``u_ref`` and ``delta = x - x_r``, Eq 18's U is Eq 8's evaluated on ``delta`` with the fixed-point
term on ``delta theta``. When the design model is the plant, ``delta`` obeys the plant's own
equations driven by ``u - u_ref``, so Eq 9 applied to ``delta`` gives (derived here, not read off
the scan)

    dU/dt = delta theta' [a1 (u - u_ref) + a2 delta theta + N (a3 - a1) (rq - rq_r)]   (Eq 19)

with ``rq_r = C_rq x_r + D_rq u_ref``. Eq 20's law makes it ``-a4 delta theta'^2``; law II,
which tracks the rigid reference instead, leaves (``Delta() = ()_r - ()_ref``)

    dU/dt = -a1 delta theta' [g2 delta theta' + (g1 D theta + g2 D theta' + g3 D rq)]   (Eq 21)

negative wherever ``|delta theta'| > mu`` of Eq 22.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slewopt.loop.laws import Gains, Reference
from slewopt.model.modal import ModalModel, hub_rows
from slewopt.references.profile import Profile
from slewopt.references.response import open_loop_response, propagate_autonomous

__all__ = [
    "ContinuousRun",
    "lyapunov_rate_eq9",
    "lyapunov_rate_eq19",
    "lyapunov_rate_eq21",
    "lyapunov_u",
    "lyapunov_u_tracking",
    "mu_history",
    "simulate_law_i_continuous",
]


def _weights(gains: Gains, n_beams: int, a1: float) -> tuple[float, float, float, float]:
    return gains.lyapunov_weights(a1, n_beams)


def lyapunov_u(modal: ModalModel, gains: Gains, x: np.ndarray, target: float, *,
               a1: float = 1.0) -> np.ndarray:
    """U of Eq 8 along modal states ``x`` (last axis) for law I's fixed point ``target``."""
    model = modal.model
    q, qd = modal.physical(x)
    parts = model.energy(q, qd)
    a1, a2, a3, _ = _weights(gains, model.n_beams, a1)
    theta = q @ model.slewed
    flexible = parts["total"] - parts["hub_kinetic"]
    return a1 * parts["hub_kinetic"] + 0.5 * a2 * (theta - target) ** 2 + a3 * flexible


def lyapunov_rate_eq9(modal: ModalModel, gains: Gains, x: np.ndarray, u: np.ndarray,
                      target: float, *, a1: float = 1.0) -> np.ndarray:
    """dU/dt of Eq 9 from states ``x`` and torque ``u`` (any torque, not only law I's)."""
    model = modal.model
    k = modal.n_modes
    a = modal.Phi.T @ model.slewed
    theta, rate = x[..., :k] @ a, x[..., k:] @ a
    i = modal.output_index("root_quantity")
    rq = x @ modal.C[i] + modal.D[i, 0] * u
    a1, a2, a3, _ = _weights(gains, model.n_beams, a1)
    return rate * (a1 * u + a2 * (theta - target) + model.n_beams * (a3 - a1) * rq)


@dataclass(frozen=True)
class ContinuousRun:
    """Law I in continuous time (ideal: no sampling, sensors, friction or saturation)."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    theta: np.ndarray
    rate: np.ndarray


def simulate_law_i_continuous(modal: ModalModel, gains: Gains, x0: np.ndarray, target: float,
                              t: np.ndarray) -> ContinuousRun:
    """Exact closed loop of Eq 11 (matrix exponential of the affine closed-loop system).

    ``u = -(g1 (theta - theta_f) + g2 theta' + g3 rq)`` with ``rq = C x + D u`` solved for u
    (well posed for ``g3 > -4``: ``1 + g3 D > 0``).
    """
    rows = hub_rows(modal)
    c_th, c_r, c_rq, d_rq = rows.theta, rows.rate, rows.rq, rows.d_rq
    den = 1.0 + gains.g3 * d_rq
    if den <= 0:
        raise ValueError(f"1 + g3 D_rq = {den:.3g} <= 0: the law's algebraic loop is ill posed")
    kx = -(gains.g1 * c_th + gains.g2 * c_r + gains.g3 * c_rq) / den
    k0 = gains.g1 * target / den
    n = modal.n_states
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = modal.A + np.outer(modal.B[:, 0], kx)
    aug[:n, n] = modal.B[:, 0] * k0
    t = np.asarray(t, float)
    xs = propagate_autonomous(aug, np.concatenate([x0, [1.0]]), t)[:, :n]
    u = xs @ kx + k0
    return ContinuousRun(t, xs, u, xs @ c_th, xs @ c_r)


def mu_history(design: ModalModel, profile: Profile, gains: Gains, beam_inertia: float,
               t: np.ndarray) -> tuple[np.ndarray, float]:
    """mu(t) of Eq 22 and its maximum.

    ``Delta() = ()_r - ()_ref``: the open-loop flexible response of the design model to
    ``u_ref`` minus the rigid reference; ``mu = |g1 D theta + g2 D theta' + g3 D rq| / g2``.
    """
    if not gains.g2 > 0:
        raise ValueError(f"g2 = {gains.g2!r}: mu of Eq 22 needs g2 > 0")
    t = np.asarray(t, float)
    r = open_loop_response(design, profile, times=t)
    th_ref, w_ref, acc_ref = profile.states(t)
    name = "theta" if "theta" in design.output_names else "position"
    d_th = r.output(name) - th_ref
    d_w = r.output("rate") - w_ref
    d_rq = (r.output("root_quantity") - beam_inertia * acc_ref
            if "root_quantity" in design.output_names else 0.0)
    mu = np.abs(gains.g1 * d_th + gains.g2 * d_w + gains.g3 * d_rq) / gains.g2
    return mu, float(np.max(mu))


def lyapunov_u_tracking(modal: ModalModel, gains: Gains, x: np.ndarray, x_r: np.ndarray, *,
                        a1: float = 1.0) -> np.ndarray:
    """U of Eq 18 along plant states ``x`` and reference states ``x_r`` (last axis).

    Eq 8's U on the error ``delta = x - x_r``: ``a1 T_hub(delta) + a2 delta theta^2 / 2
    + a3 (T_beams + T_tips + V_strain)(delta)``, with the a-coefficients of the gains.

    Parameters
    ----------
    modal : ModalModel
        The plant (``x_r`` must be a state of the same model: the design model is the plant).
    gains : Gains
        Gains whose weights (:meth:`Gains.lyapunov_weights`) define U.
    x, x_r : ndarray
        Modal states, broadcastable against each other.
    a1 : float
        Scale of U (> 0).

    Returns
    -------
    ndarray
        U, shaped like the leading axes of ``x - x_r``.
    """
    if not a1 > 0:
        raise ValueError(f"a1 = {a1!r}: must be > 0")
    delta = np.asarray(x, float) - np.asarray(x_r, float)
    return lyapunov_u(modal, gains, delta, 0.0, a1=a1)


def lyapunov_rate_eq19(modal: ModalModel, gains: Gains, x: np.ndarray, x_r: np.ndarray,
                       u: np.ndarray, u_ref: np.ndarray, *, a1: float = 1.0) -> np.ndarray:
    """dU/dt of Eq 19 for any torque ``u`` (the reference ``x_r`` driven by ``u_ref``).

    ``delta theta' [a1 (u - u_ref) + a2 delta theta + N (a3 - a1) (rq - rq_r)]`` with
    ``rq = C x + D u`` and ``rq_r = C x_r + D u_ref``; exact for the complete discretized model
    when ``x_r`` is the plant's own response to ``u_ref``.
    """
    rows = hub_rows(modal)
    c_th, c_w, c_rq, d_rq = rows.theta, rows.rate, rows.rq, rows.d_rq
    delta = np.asarray(x, float) - np.asarray(x_r, float)
    du = np.asarray(u, float) - np.asarray(u_ref, float)
    a1, a2, a3, _ = _weights(gains, modal.model.n_beams, a1)
    d_rq_total = delta @ c_rq + d_rq * du
    return (delta @ c_w) * (a1 * du + a2 * (delta @ c_th)
                            + modal.model.n_beams * (a3 - a1) * d_rq_total)


def lyapunov_rate_eq21(modal: ModalModel, gains: Gains, x: np.ndarray, x_r: np.ndarray,
                       reference: Reference, t: np.ndarray, *, a1: float = 1.0) -> np.ndarray:
    """dU/dt of Eq 21 along an unsaturated law II run.

    ``-a1 delta theta' [g2 delta theta' + g1 D theta + g2 D theta' + g3 D rq]`` with
    ``D() = ()_r - ()_ref``: the flexible response ``x_r`` (to the law II reference torque)
    minus the rigid reference of ``reference`` at times ``t``.

    Parameters
    ----------
    modal : ModalModel
        The plant, also the design model of ``x_r``.
    gains : Gains
        Law II's gains.
    x, x_r : ndarray, shape (n_t, n_states)
        Plant and reference states at ``t``.
    reference : Reference
        Law II's rigid reference (``u_ref``, ``theta_ref``, ``theta_ref'``, ``rq_ref``).
    t : ndarray, shape (n_t,)
        Times [s].
    a1 : float
        Scale of U.
    """
    rows = hub_rows(modal)
    c_th, c_w, c_rq, d_rq = rows.theta, rows.rate, rows.rq, rows.d_rq
    x, x_r = np.asarray(x, float), np.asarray(x_r, float)
    u_ref, th_ref, w_ref, rq_ref = (np.asarray(v, float) for v in reference.at(
        np.asarray(t, float)))
    d_th = x_r @ c_th - th_ref
    d_w = x_r @ c_w - w_ref
    d_rq = x_r @ c_rq + d_rq * u_ref - rq_ref
    dw = (x - x_r) @ c_w
    g1, g2, g3 = gains.g1, gains.g2, gains.g3
    return -a1 * dw * (g2 * dw + g1 * d_th + g2 * d_w + g3 * d_rq)
