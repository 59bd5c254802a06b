"""Exact open-loop response of a linear modal model to a reference torque profile.

On each smooth piece of the torque (a :class:`~slewopt.references.profile.Segment`: polynomial plus
one sinusoid) the input is itself the output of a small autonomous linear system ``z' = G z``
(``tau^j / j!`` chains and a rotation), so the plant and its input together are autonomous:

    d/dt [x; z] = [[A, B h^T], [0, G]] [x; z]

and ``expm`` of that augmented matrix propagates the state *exactly* (to rounding) over the piece,
or over any step inside it. No general-purpose ODE integrator is involved.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from slewopt.model.modal import ModalModel
from slewopt.references.profile import Profile, Segment

__all__ = [
    "OpenLoopResponse",
    "final_states",
    "final_states_on_plants",
    "open_loop_response",
    "orbit",
    "propagate_autonomous",
    "segment_generator",
]


def segment_generator(seg: Segment) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Generator ``(G, z0, h)`` of a segment's torque: ``u(tau) = h . z(tau)``, ``z' = G z``."""
    d = len(seg.poly)
    trig = bool(seg.cos_amp or seg.sin_amp)
    nz = d + (2 if trig else 0)
    G = np.zeros((nz, nz))
    z0 = np.zeros(nz)
    h = np.zeros(nz)
    if d:
        G[np.arange(1, d), np.arange(d - 1)] = 1.0  # (tau^j/j!)' = tau^(j-1)/(j-1)!
        z0[0] = 1.0
        h[:d] = [c * math.factorial(j) for j, c in enumerate(seg.poly)]
    if trig:
        G[d, d + 1] = -seg.nu
        G[d + 1, d] = seg.nu
        z0[d] = 1.0
        h[d], h[d + 1] = seg.cos_amp, seg.sin_amp
    return G, z0, h


def orbit(E: np.ndarray, x0: np.ndarray, count: int) -> np.ndarray:
    """``[x0, E x0, E^2 x0, ..., E^(count-1) x0]`` by doubling: log2(count) matrix products."""
    out = np.empty((count, x0.size))
    out[0] = x0
    filled, P = 1, E
    while filled < count:
        take = min(filled, count - filled)
        out[filled : filled + take] = out[:take] @ P.T
        filled += take
        P = P @ P
    return out


def propagate_autonomous(aug: np.ndarray, xz: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Exact states ``expm(aug * tau) xz`` at the sorted ``offsets``."""
    if offsets.size > 3:
        step = offsets[2] - offsets[1]
        if step > 0 and np.allclose(np.diff(offsets[1:]), step, rtol=1e-9, atol=0.0):
            first = scipy.linalg.expm(aug * offsets[0]) @ xz
            second = scipy.linalg.expm(aug * offsets[1]) @ xz
            rest = orbit(scipy.linalg.expm(aug * step), second, offsets.size - 1)
            return np.vstack([first[None], rest])
    return np.einsum("kij,j->ki", scipy.linalg.expm(aug[None] * offsets[:, None, None]), xz)


def _augmented(A: np.ndarray, B: np.ndarray, seg: Segment) -> tuple[np.ndarray, np.ndarray]:
    G, z0, h = segment_generator(seg)
    n, nz = A.shape[0], G.shape[0]
    aug = np.zeros((n + nz, n + nz))
    aug[:n, :n] = A
    aug[:n, n:] = np.outer(B, h)
    aug[n:, n:] = G
    return aug, z0


@dataclass(frozen=True)
class OpenLoopResponse:
    """Response of a modal model to a profile, exact at every sample.

    Attributes
    ----------
    profile : Profile
        The torque applied open loop.
    modal : ModalModel
        The plant.
    t : ndarray, shape (n_t,)
        Sample times [s], including ``0`` and ``tf``.
    x : ndarray, shape (n_t, n_states)
        Modal states.
    u : ndarray, shape (n_t,)
        Torque.
    y : ndarray, shape (n_t, n_outputs)
        Outputs (rows of ``modal.C``), named by ``modal.output_names``.
    x_tf : ndarray
        State at ``tf``.
    """

    profile: Profile
    modal: ModalModel
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    y: np.ndarray
    x_tf: np.ndarray

    def output(self, name: str) -> np.ndarray:
        """History of output ``name``."""
        return self.y[:, self.modal.output_index(name)]

    @property
    def energy(self) -> np.ndarray:
        """Total energy (Eq 7) along the response [J]."""
        return self.modal.energy(self.x)

    @property
    def residual_energy(self) -> float:
        """Total energy at ``tf`` [J]: vibration energy, plus any rigid-mode kinetic energy."""
        return float(self.modal.energy(self.x_tf))

    @property
    def slewed_error(self) -> float:
        """Error of the slewed coordinate (hub angle) at ``tf`` against the target [rad]."""
        reached = self.modal.model.slewed @ self.modal.Phi @ self.x_tf[: self.modal.n_modes]
        return float(reached - self.profile.final)

    def peak(self, name: str) -> float:
        """Largest ``|output|`` over the samples."""
        return float(np.max(np.abs(self.output(name))))

    def energy_after(self, times: np.ndarray) -> np.ndarray:
        """Total energy at ``tf + times`` with the torque off (decays only through damping)."""
        times = np.atleast_1d(np.asarray(times, float))
        E = scipy.linalg.expm(self.modal.A[None] * times[:, None, None])
        return self.modal.energy(E @ self.x_tf)


def _sample_times(profile: Profile, modal: ModalModel, after: float, per_period: int,
                  max_samples: int) -> np.ndarray:
    w = float(modal.omega[-1]) if modal.n_modes > 1 else 2 * np.pi / max(profile.tf, 1e-9)
    horizon = profile.tf + after
    n = int(min(max_samples, max(200, math.ceil(horizon * w / (2 * np.pi) * per_period))))
    breaks = [s.t0 for s in profile.segments()] + [profile.tf, horizon]
    return np.unique(np.concatenate([np.linspace(0.0, horizon, n), breaks]))


def open_loop_response(
    modal: ModalModel,
    profile: Profile,
    *,
    x0: np.ndarray | None = None,
    after: float = 0.0,
    times: np.ndarray | None = None,
    per_period: int = 12,
    max_samples: int = 100_000,
) -> OpenLoopResponse:
    """Exact response of ``modal`` to ``profile``'s torque.

    Parameters
    ----------
    modal : ModalModel
        The plant.
    profile : Profile
        The reference torque, applied open loop from ``t = 0`` (zero after ``tf``).
    x0 : ndarray, optional
        Initial modal state; default rest, undeformed, at ``profile.start``.
    after : float
        Also sample this long after ``tf`` [s] (torque off).
    times : ndarray, optional
        Sample times (sorted, >= 0); default a grid resolving the highest mode kept with
        ``per_period`` samples per period, plus every segment boundary and ``tf``.
    per_period, max_samples : int
        Default grid density and cap.

    Returns
    -------
    OpenLoopResponse
    """
    if after < 0:
        raise ValueError(f"after = {after!r}: must be >= 0")
    A, B = modal.A, modal.B[:, 0]
    n = A.shape[0]
    x = modal.rest_state(profile.start) if x0 is None else np.array(x0, float)
    if x.shape != (n,):
        raise ValueError(f"x0 has shape {x.shape}; the model's state has {n} entries")
    t = _sample_times(profile, modal, after, per_period, max_samples) if times is None else (
        np.asarray(times, float))
    if np.any(np.diff(t) < 0) or t[0] < 0:
        raise ValueError("times must be sorted and >= 0")
    X = np.empty((t.size, n))
    U = np.zeros(t.size)
    pieces = [*profile.segments(), None]  # None: torque off after tf
    t_now = 0.0
    x_tf = None
    for seg in pieces:
        t_end = seg.t1 if seg is not None else max(t[-1], profile.tf)
        if seg is None:
            aug, z = A, np.zeros(0)
        else:
            aug, z = _augmented(A, B, seg)
        xz = np.concatenate([x, z])
        inside = (t >= t_now) & ((t < t_end) if seg is not None else (t <= t_end))
        idx = np.flatnonzero(inside)
        if idx.size:
            X[idx] = propagate_autonomous(aug, xz, t[idx] - t_now)[:, :n]
            if seg is not None:
                U[idx] = seg(t[idx])
        xz = scipy.linalg.expm(aug * (t_end - t_now)) @ xz
        x = xz[:n]
        t_now = t_end
        if seg is not None and seg is pieces[-2]:
            x_tf = x.copy()
    if x_tf is None:  # pragma: no cover - every profile has at least one segment
        x_tf = x
    Y = X @ modal.C.T + np.outer(U, modal.D[:, 0])
    return OpenLoopResponse(profile=profile, modal=modal, t=t, x=X, u=U, y=Y, x_tf=x_tf)


def final_states(modal: ModalModel, profiles: Sequence[Profile]) -> np.ndarray:
    """Exact modal states at ``tf`` of many profiles at once (batched matrix exponentials).

    Profiles whose segments share a structure (same count, polynomial degrees and trigonometric
    parts) are propagated together.

    Parameters
    ----------
    modal : ModalModel
        The plant, starting at rest and undeformed at each profile's ``start``.
    profiles : sequence of Profile
        The torques.

    Returns
    -------
    ndarray, shape (len(profiles), n_states)
    """
    A, B = modal.A, modal.B[:, 0]
    n = A.shape[0]
    out = np.empty((len(profiles), n))
    groups: dict[tuple, list[int]] = {}
    segs = [p.segments() for p in profiles]
    for i, ss in enumerate(segs):
        key = tuple((len(s.poly), bool(s.cos_amp or s.sin_amp)) for s in ss)
        groups.setdefault(key, []).append(i)
    for members in groups.values():
        x = np.stack([modal.rest_state(profiles[i].start) for i in members])
        for j in range(len(segs[members[0]])):
            augs, zs = zip(*(_augmented(A, B, segs[i][j]) for i in members), strict=True)
            dts = np.array([segs[i][j].t1 - segs[i][j].t0 for i in members])
            E = scipy.linalg.expm(np.stack(augs) * dts[:, None, None])
            xz = np.concatenate([x, np.stack(zs)], axis=1)
            x = np.einsum("pij,pj->pi", E, xz)[:, :n]
        out[members] = x
    return out


def final_states_on_plants(plants: Sequence[ModalModel], profile: Profile) -> np.ndarray:
    """Exact modal states at ``tf`` of one profile on many plants of the same size (one batched
    matrix exponential per torque piece, e.g. a robustness study's plants).

    Parameters
    ----------
    plants : sequence of ModalModel
        The plants, each starting at rest and undeformed at the profile's ``start``; all with
        the same number of states.
    profile : Profile
        The torque.

    Returns
    -------
    ndarray, shape (len(plants), n_states)
    """
    n = plants[0].A.shape[0]
    if any(pl.A.shape[0] != n for pl in plants):
        raise ValueError("plants must all have the same number of states")
    x = np.stack([pl.rest_state(profile.start) for pl in plants])
    for seg in profile.segments():
        augs, zs = zip(*(_augmented(pl.A, pl.B[:, 0], seg) for pl in plants), strict=True)
        E = scipy.linalg.expm(np.stack(augs) * (seg.t1 - seg.t0))
        xz = np.concatenate([x, np.stack(zs)], axis=1)
        x = np.einsum("pij,pj->pi", E, xz)[:, :n]
    return x
