"""The paper's feedback laws for the single-axis slew: law I (Eq 11), law II (Eq 17), Eq 20.

All three share one structure,

    u = u_r(t) - [g1 (theta - theta_r(t)) + g2 (theta' - theta_r'(t))
                  + g3 ((lo S0 - M0) - (lo S0 - M0)_r(t))],

and differ only in the reference ``r``:

* law I: a fixed point, ``theta_r = theta_f``, everything else zero;
* law II: the torque-shaped *rigid* reference of Eqs 12-16 (any :class:`Profile`), with
  ``(lo S0 - M0)_ref = J_b theta_ref''`` (``J_b`` the inertia of one beam about the hub);
* exact (Eq 20): the open-loop *flexible* response of the design model to ``u_ref``.

The Lyapunov proof (Eqs 8-11) makes law I globally stable for ``g1 >= 0, g2 >= 0, g3 > -4``;
gains outside that region are refused unless the caller asks for them explicitly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from slewopt.model.modal import ModalModel
from slewopt.references.profile import Profile
from slewopt.references.response import open_loop_response

__all__ = [
    "G3_LIMIT",
    "Gains",
    "Reference",
    "ReferenceBatch",
    "check_stable_region",
    "exact_reference",
    "fixed_point_reference",
    "rigid_reference",
]

G3_LIMIT = -4.0


def check_stable_region(g1: float, g2: float, g3: float, *, margin: float = 0.0) -> None:
    """Raise ValueError unless ``g1 >= 0, g2 >= 0, g3 > -4 + margin`` (Eq 11's stable region)."""
    problems = []
    if not g1 >= 0:
        problems.append(f"g1 = {g1!r} must be >= 0")
    if not g2 >= 0:
        problems.append(f"g2 = {g2!r} must be >= 0")
    if not g3 > G3_LIMIT + margin:
        problems.append(f"g3 = {g3!r} must be > {G3_LIMIT + margin:g}")
    if problems:
        raise ValueError("gains outside the Lyapunov-stable region of Eq 11 (g1 >= 0, g2 >= 0, "
                         "g3 > -4): " + "; ".join(problems) +
                         " (pass allow_unstable=True to simulate such a design anyway)")


@dataclass(frozen=True)
class Gains:
    """Feedback gains of Eq 11 in SI: g1 [N m/rad], g2 [N m s/rad], g3 [dimensionless].

    Parameters
    ----------
    g1, g2, g3 : float
        The gains.
    allow_unstable : bool
        Accept gains outside the stable region (for studies of unstable designs).
    """

    g1: float
    g2: float
    g3: float = 0.0
    allow_unstable: bool = False

    def __post_init__(self) -> None:
        for name in ("g1", "g2", "g3"):
            v = getattr(self, name)
            if not isinstance(v, int | float | np.floating) or not math.isfinite(v):
                raise ValueError(f"{name} = {v!r}: must be a finite number")
        if not self.allow_unstable:
            check_stable_region(self.g1, self.g2, self.g3)

    def as_array(self) -> np.ndarray:
        """``[g1, g2, g3]``."""
        return np.array([self.g1, self.g2, self.g3], dtype=float)

    def lyapunov_weights(self, a1: float = 1.0, n_beams: int = 4
                         ) -> tuple[float, float, float, float]:
        """The a-coefficients of Eq 8/10 implied by the gains: ``a2 = a1 g1``, ``a4 = a1 g2``,
        ``a3 = a1 (1 + g3 / N)`` (from ``g3 = N (a3 - a1) / a1``, ``N = 4`` beams in the paper;
        ``a3 > 0`` is the region's ``g3 > -N``)."""
        return a1, a1 * self.g1, a1 * (1.0 + self.g3 / n_beams), a1 * self.g2


def _rigid_signals(profile: Profile, beam_inertia: float, times: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Law II's ``(u_ref, theta_ref, theta_ref', (lo S0 - M0)_ref = J_b theta_ref'')``."""
    th, rate, acc = profile.states(times)
    return (np.asarray(profile.torque(times), float), np.asarray(th, float),
            np.asarray(rate, float), beam_inertia * np.asarray(acc, float))


@dataclass(frozen=True)
class Reference:
    """Reference signals sampled on a time grid (held after the last sample).

    Attributes
    ----------
    name : str
        ``"I"``, ``"II"`` or ``"exact"``.
    t : ndarray
        Times [s] (strictly increasing).
    torque, theta, rate, root_quantity : ndarray
        ``u_r``, ``theta_r``, ``theta_r'``, ``(lo S0 - M0)_r`` at ``t``.
    profile : Profile or None
        The rigid profile it was made from.
    beam_inertia : float
        ``J_b`` of law II's rigid root quantity (evaluated in closed form by :meth:`at`).
    """

    name: str
    t: np.ndarray
    torque: np.ndarray
    theta: np.ndarray
    rate: np.ndarray
    root_quantity: np.ndarray
    profile: Profile | None = None
    beam_inertia: float = 0.0

    def at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(u_r, theta_r, theta_r', rq_r)`` at ``times`` (linear interpolation, held outside)."""
        if self.profile is not None and self.name == "II":  # closed form, no interpolation
            return _rigid_signals(self.profile, self.beam_inertia, times)
        f = [np.interp(times, self.t, v) for v in (self.torque, self.theta, self.rate,
                                                    self.root_quantity)]
        return f[0], f[1], f[2], f[3]


@dataclass(frozen=True)
class ReferenceBatch:
    """Law II references, one rigid profile per member of a batch (e.g. a population of
    candidate torque shapes ``(alpha, u_max)`` in a search).

    :meth:`at` returns arrays of shape ``(n_times, batch)``, which the batched loop broadcasts
    against its members exactly as it does a shared reference's ``(n_times,)`` arrays.

    Attributes
    ----------
    profiles : tuple of Profile
        One rigid profile per member.
    beam_inertia : float
        ``J_b`` of the rigid root quantity (0 for lumped systems).
    """

    profiles: tuple[Profile, ...]
    beam_inertia: float = 0.0
    name: str = field(default="II", init=False)

    def __post_init__(self) -> None:
        if not self.profiles:
            raise ValueError("profiles = (): a reference batch needs at least one profile")
        object.__setattr__(self, "profiles", tuple(self.profiles))

    def __len__(self) -> int:
        return len(self.profiles)

    def member(self, i: int) -> Reference:
        """Member ``i`` as a single :class:`Reference`."""
        return rigid_reference(self.profiles[i], self.beam_inertia)

    def at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(u_r, theta_r, theta_r', rq_r)``, each of shape ``(len(times), batch)``."""
        times = np.asarray(times, float)
        per = [_rigid_signals(p, self.beam_inertia, times) for p in self.profiles]
        out = [np.stack([m[j] for m in per], axis=-1) for j in range(4)]
        return out[0], out[1], out[2], out[3]


def fixed_point_reference(target: float) -> Reference:
    """Law I: regulate to ``theta_f`` (Eq 11)."""
    t = np.array([0.0, 1.0])
    z = np.zeros(2)
    return Reference("I", t, z, np.full(2, float(target)), z, z)


def rigid_reference(profile: Profile, beam_inertia: float, t_grid: np.ndarray | None = None
                    ) -> Reference:
    """Law II (Eq 17): the rigid reference of ``profile``; ``beam_inertia`` is ``J_b`` per beam
    (``rho (l^3 - lo^3) / 3 + m l^2``), 0 for lumped systems."""
    t = np.linspace(0.0, profile.tf, 2001) if t_grid is None else np.asarray(t_grid, float)
    th, rate, acc = profile.states(t)
    return Reference("II", t, np.asarray(profile.torque(t)), np.asarray(th), np.asarray(rate),
                     beam_inertia * np.asarray(acc), profile, float(beam_inertia))


def exact_reference(profile: Profile, design: ModalModel, t_grid: np.ndarray) -> Reference:
    """Eq 20: the open-loop flexible response of the design model to ``profile``'s torque.

    Sampled exactly on ``t_grid`` (the controller's sample times), held after.
    """
    t = np.asarray(t_grid, float)
    r = open_loop_response(design, profile, times=t)
    rq = r.output("root_quantity") if "root_quantity" in design.output_names else np.zeros(t.size)
    th_name = "theta" if "theta" in design.output_names else "position"
    return Reference("exact", t, r.u, r.output(th_name), r.output("rate"), rq, profile)
