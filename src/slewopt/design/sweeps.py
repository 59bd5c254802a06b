"""The paper's Fig 7: the tracking bound mu of Eq 22, maximized along each reference, over
(alpha, u_max).

For law II (Eq 17) the rate of the error energy U of Eq 18 is (Eq 21)

    dU/dt = -a1 dtheta' { g2 dtheta' + [g1 D theta + g2 D theta' + g3 D rq] },

with ``D() = ()_r - ()_ref`` the open-loop flexible response to ``u_ref`` minus the rigid
reference. U decreases wherever ``|dtheta'| > mu = |g1 D theta + g2 D theta' + g3 D rq| / g2``
(Eq 22), so ``max_t mu(t)`` measures how nearly the rigid reference satisfies the flexible
equations of motion: the smaller, the more of the state space the Lyapunov argument covers.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from slewopt.model.modal import ModalModel
from slewopt.references.profile import Profile
from slewopt.references.response import open_loop_response

__all__ = ["MU_RATE", "MuSurface", "mu_max", "mu_surface", "mu_times", "tracking_deltas"]

#: Samples per second along a reference where max mu is taken (Fig 7 and the search alike).
MU_RATE = 1000.0


def mu_times(tf: float, rate: float = MU_RATE) -> np.ndarray:
    """The grid on ``[0, tf]`` that ``max mu`` is taken on."""
    if not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"rate = {rate!r}: must be a finite number > 0 [Hz]")
    return np.linspace(0.0, tf, max(int(np.ceil(tf * rate)), 2) + 1)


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

    def plot(self, path=None, *, torque_unit: str = "N*m", torque_scale: float = 1.0):
        """Fig 7 (degrees per second, log colour scale): matplotlib figure."""
        from slewopt.design.plots import plot_mu_surface

        return plot_mu_surface(self, path, torque_unit=torque_unit, torque_scale=torque_scale)


def mu_surface(modal: ModalModel, make_profile: Callable[[float, float], Profile],
               alpha: np.ndarray, u_max: np.ndarray, gains: np.ndarray, beam_inertia: float,
               *, rate: float = MU_RATE) -> MuSurface:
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
    """
    g = np.asarray(gains, float)
    if g.shape != (3,) or not np.all(np.isfinite(g)) or not g[1] > 0:
        raise ValueError(f"gains = {gains!r}: need three finite numbers with g2 > 0 (Eq 22 "
                         "divides by g2)")
    alpha = np.asarray(alpha, float)
    u_max = np.asarray(u_max, float)
    out = np.empty((alpha.size, u_max.size))
    for i, a in enumerate(alpha):
        for j, u in enumerate(u_max):
            p = make_profile(float(a), float(u))
            d = tracking_deltas(modal, p, beam_inertia, mu_times(p.tf, rate))
            out[i, j] = mu_max(d, g)[0]
    return MuSurface(alpha, u_max, out, g, modal.n_modes - 1)
