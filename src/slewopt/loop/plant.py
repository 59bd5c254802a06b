"""The plant of the closed-loop work: a modal model with bearing friction (Eq 23) and stick-slip.

The bearing torque is ``tau = -c1 sign(theta') - c2 theta'`` while the hub slides; while it sticks
(``theta' = 0``), it is whatever holds the hub, up to ``c1``. Both phases are linear:

* sliding in direction ``s``: ``x' = Af x + B (w - s c1)``, ``Af = A - c2 B c_r^T``;
* stuck: the hub rate and acceleration vanish, ``eta'' = P (A21 eta + A22 eta')`` with
  ``P = I - a a^T / a^T a`` (``a`` the hub row of the mode shapes), the beams vibrating on a held
  hub, and the holding torque ``lambda = -w - a^T (A21 eta + A22 eta') / a^T a``.

So every phase is propagated exactly by matrix exponentials, and phase changes (the rate crossing
zero, the holding torque reaching ``c1``) are located to machine precision on the exact solution.

:class:`BatchSteps` holds what a batched simulation needs of every plant and phase, stacked: the
exact transitions over ``1 .. m`` substeps (one product gives every substep state of a control
period), over ``1 .. n_scan`` scan pieces of a substep, and the Taylor matrices of the exact
solution over one scan piece. Over a piece of length ``w`` the augmented phase matrix ``M`` (state
and held input) has ``|lambda| w`` of order 0.1 to 1 for the substeps this package uses, so
``sum_k (M w t)^k / k!`` reaches round-off in 10 to 25 terms; each series is checked against
``expm(M w)`` when it is built, and a plant whose series does not reproduce it is flagged (its
events are then located with a fresh matrix exponential per trial time).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg

from slewopt.model.modal import ModalModel

__all__ = ["BatchSteps", "FrictionPlant", "ModeMatrices", "PlantBatch"]

N_SCAN = 8  # scan pieces per substep while locating phase changes
_TAYLOR_MAX = 40  # terms of the Taylor series before giving up on it
_TAYLOR_TOL = 1e-13  # relative agreement with expm required of the series at a full piece


@dataclass(frozen=True)
class ModeMatrices:
    """Exact transition over a step ``h``: ``x+ = F x + G v`` (``v`` the constant input)."""

    F: np.ndarray
    G: np.ndarray


def _augmented(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``[[A, B], [0, 0]]``: the dynamics of ``(x, v)`` with ``v`` held constant."""
    n = A.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A
    aug[:n, n] = B
    return aug


def _transition(A: np.ndarray, B: np.ndarray, h: float) -> ModeMatrices:
    n = A.shape[0]
    E = scipy.linalg.expm(_augmented(A, B) * h)
    return ModeMatrices(E[:n, :n], E[:n, n])


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, float)
    a.setflags(write=False)
    return a


def _norm1(M: np.ndarray) -> np.ndarray:
    """1-norm (largest absolute column sum) of every matrix of a stack ``(..., r, c)``."""
    return np.abs(M).sum(axis=-2).max(axis=-1)


@dataclass(frozen=True)
class BatchSteps:
    """Exact steps of ``Q`` distinct plants in both bearing phases, for a substep ``h``.

    Leading axes: phase (0 sliding, 1 stuck), then plant. With ``z = (x, v)`` the state and the
    held hub input (``v`` has no effect while stuck), and ``n`` states:

    * the state after ``j`` substeps is ``S[ph, q, (j-1) n : j n] @ z``;
    * the state after ``j`` scan pieces of length ``width`` is ``E[ph, q, (j-1) n : j n] @ z``
      (after ``n_scan`` pieces: exactly the substep transition);
    * the state after ``t * width``, ``0 <= t <= 1``, is ``sum_k t^k T[ph, q, k n : (k+1) n] @ z``;
    * along it the phase's guard row (hub rate when sliding, holding-torque row when stuck) is
      ``sum_k t^k (R[ph, q, k] @ z)``.

    Attributes
    ----------
    h, width : float
        Substep and scan piece [s].
    S : ndarray, shape (2, Q, m n, n + 1)
        Transitions of 1 .. m substeps (powers of the substep transition).
    E : ndarray, shape (2, Q, n_scan n, n + 1)
        Transitions of 1 .. n_scan scan pieces.
    T : ndarray, shape (2, Q, n_terms n, n + 1)
        ``(M width)^k / k!`` (state rows), ``M`` the augmented phase matrix.
    R : ndarray, shape (2, Q, n_terms, n + 1)
        The guard row times each ``T`` term.
    Ts : ndarray, shape (Q, n_terms n, n + 1)
        The sliding phase's ``T`` followed by setting the hub rate to zero (beam rates kept):
        the state at the end of a slide.
    GE : ndarray, shape (2, Q, n_scan, n + 1)
        The guard row times each ``E`` transition: the guard at the end of every scan piece.
    guard : ndarray, shape (2, Q, n)
        Guard rows: hub rate (sliding), holding-torque row (stuck).
    taylor_ok : ndarray of bool, shape (Q,)
        Whether both phases' series reproduce ``expm(M width)`` to round-off.
    """

    h: float
    width: float
    S: np.ndarray
    E: np.ndarray
    T: np.ndarray
    R: np.ndarray
    Ts: np.ndarray
    GE: np.ndarray
    guard: np.ndarray
    taylor_ok: np.ndarray

    @property
    def n_scan(self) -> int:
        """Scan pieces per substep."""
        return self.E.shape[2] // self.guard.shape[2]

    @property
    def n_terms(self) -> int:
        """Terms of the Taylor series."""
        return self.R.shape[2]

    @cached_property
    def T_stop(self) -> np.ndarray:
        """``T`` with the sliding phase's series replaced by :attr:`Ts`, shape like ``T``: the
        state where a phase change is located (a slide ends with its hub rate set to zero)."""
        return _frozen(np.stack([self.Ts, self.T[1]]))

    @cached_property
    def powers(self) -> np.ndarray:
        """``0, 1, ..., n_terms - 1`` (floats): exponents of the series in ``t``."""
        return np.arange(self.n_terms, dtype=float)

    @classmethod
    def build(cls, aug: np.ndarray, substep: np.ndarray, guard: np.ndarray, hub: np.ndarray,
              h: float, m: int, n_scan: int = N_SCAN, *, events: bool = True) -> BatchSteps:
        """Steps from the augmented phase matrices ``aug`` (2, Q, n + 1, n + 1), their exact
        substep transitions ``substep`` (same shape, ``expm(aug h)``), guard rows ``guard``
        (2, Q, n) and hub rows ``hub`` (Q, n_modes) of the mode shapes; ``m`` substeps per
        period. Without ``events`` only :attr:`S` is built."""
        n = aug.shape[-1] - 1
        lead = aug.shape[:2]
        powers = [substep]
        for _ in range(1, m):
            powers.append(powers[-1] @ substep)
        S = np.stack([pw[..., :n, :] for pw in powers], axis=2).reshape(*lead, m * n, n + 1)
        width = h / n_scan
        if not events:
            empty = _frozen(np.zeros((*lead, 0, n + 1)))
            return cls(h, width, _frozen(S), empty, empty, empty, empty[0], empty,
                       _frozen(guard), np.ones(lead[1], dtype=bool))
        E1 = scipy.linalg.expm(aug * width)
        scan = [E1]
        for _ in range(2, n_scan):
            scan.append(scan[-1] @ E1)
        scan = [*scan, substep] if n_scan > 1 else [substep]
        E = np.stack([sc[..., :n, :] for sc in scan], axis=2).reshape(*lead, n_scan * n, n + 1)
        # Taylor series of exp(aug * width * t), t in [0, 1], term by term
        Mw = aug * width
        terms = [np.broadcast_to(np.eye(n + 1), aug.shape)]
        total = np.array(terms[0])
        ref_x = _norm1(E1[..., :n, :n])
        ref_v = np.abs(E1[..., :n, n]).sum(axis=-1) + 1e-300
        converged = np.zeros(lead, dtype=bool)
        for k in range(1, _TAYLOR_MAX + 1):
            t_k = (terms[-1] @ Mw) / k
            terms.append(t_k)
            total = total + t_k
            converged = ((_norm1(t_k[..., :n, :n]) <= 2.0**-56 * ref_x)
                         & (np.abs(t_k[..., :n, n]).sum(axis=-1) <= 2.0**-56 * ref_v))
            if converged.all():
                break
        err_x = _norm1(total[..., :n, :n] - E1[..., :n, :n]) / ref_x
        err_v = np.abs(total[..., :n, n] - E1[..., :n, n]).sum(axis=-1) / ref_v
        no_input = ~np.any(aug[..., :n, n] != 0, axis=-1)
        ok = converged & (err_x <= _TAYLOR_TOL) & ((err_v <= _TAYLOR_TOL) | no_input)
        T5 = np.stack([tk[..., :n, :] for tk in terms], axis=2)  # (2, Q, K, n, n + 1)
        R = np.einsum("pqi,pqkij->pqkj", guard, T5)
        # sticking: rates -= (rates . a / a . a) a, applied to every term of the sliding series
        k_modes = hub.shape[1]
        Ts5 = np.array(T5[0])
        rates = Ts5[:, :, k_modes:, :]
        rates -= np.einsum("qi,qkij->qkj", hub, rates)[:, :, None, :] * (
            hub / np.einsum("qi,qi->q", hub, hub)[:, None])[:, None, :, None]
        GE = np.einsum("pqi,pqsij->pqsj", guard, E.reshape(*lead, n_scan, n, n + 1))
        T = T5.reshape(*lead, -1, n + 1)
        Ts = Ts5.reshape(lead[1], -1, n + 1)
        return cls(h, width, _frozen(S), _frozen(E), _frozen(T), _frozen(R), _frozen(Ts),
                   _frozen(GE), _frozen(guard), ok.all(axis=0))


@dataclass(frozen=True)
class FrictionPlant:
    """A modal plant whose hub turns in a bearing with Coulomb and viscous friction.

    The derived matrices (phase dynamics, measurement rows) are computed once per plant and
    returned read-only.

    Attributes
    ----------
    modal : ModalModel
        The structure (its input must be the torque on the slewed coordinate).
    c1 : float
        Coulomb (and static) friction torque [N m]; 0 for none.
    c2 : float
        Viscous friction [N m s/rad].
    """

    modal: ModalModel
    c1: float = 0.0
    c2: float = 0.0

    def __post_init__(self) -> None:
        if self.c1 < 0 or self.c2 < 0:
            raise ValueError(f"friction c1 = {self.c1!r}, c2 = {self.c2!r}: must be >= 0")
        m = self.modal.model
        if (self.c1 or self.c2) and not np.allclose(m.b, m.slewed):
            raise ValueError("bearing friction acts on the slewed coordinate, which must be the "
                             "one the control torque drives (b == slewed)")

    @property
    def n(self) -> int:
        """State dimension."""
        return self.modal.n_states

    @cached_property
    def a(self) -> np.ndarray:
        """Hub (slewed-coordinate) row of the mode shapes: ``theta = a . eta``."""
        return _frozen(self.modal.Phi.T @ self.modal.model.slewed)

    @cached_property
    def c_theta(self) -> np.ndarray:
        """``theta = c_theta . x``."""
        return _frozen(np.concatenate([self.a, np.zeros(self.modal.n_modes)]))

    @cached_property
    def c_rate(self) -> np.ndarray:
        """``theta' = c_rate . x``."""
        return _frozen(np.concatenate([np.zeros(self.modal.n_modes), self.a]))

    @cached_property
    def B(self) -> np.ndarray:
        """Input vector of a torque on the hub."""
        return _frozen(self.modal.B[:, 0])

    @cached_property
    def A_slide(self) -> np.ndarray:
        """Sliding dynamics with viscous friction."""
        return _frozen(self.modal.A - self.c2 * np.outer(self.B, self.c_rate))

    @cached_property
    def A_stuck(self) -> np.ndarray:
        """Dynamics with the hub held (rate and acceleration zero)."""
        k = self.modal.n_modes
        a = self.a
        P = np.eye(k) - np.outer(a, a) / (a @ a)
        A = np.array(self.modal.A)
        A[k:, :] = P @ self.modal.A[k:, :]
        return _frozen(A)

    @cached_property
    def hold_row(self) -> np.ndarray:
        """``q`` with ``lambda = -w - q . x``: the holding torque while stuck."""
        k = self.modal.n_modes
        a = self.a
        return _frozen((a @ self.modal.A[k:, :]) / (a @ a))

    def holding_torque(self, x: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Bearing torque needed to keep the hub still, for states ``x`` and hub torque ``w``."""
        return -np.asarray(w) - x @ self.hold_row

    def transitions(self, h: float) -> tuple[ModeMatrices, ModeMatrices]:
        """Exact steps of length ``h``: (sliding, stuck)."""
        slide = _transition(self.A_slide, self.B, h)
        stuck = _transition(self.A_stuck, np.zeros(self.n), h)
        return slide, stuck

    def stop_rate(self, x: np.ndarray) -> np.ndarray:
        """``x`` with the hub rate set exactly to zero (beam rates kept): the state on sticking."""
        k = self.modal.n_modes
        a = self.a
        x = np.array(x, float)
        x[..., k:] -= np.multiply.outer(x[..., k:] @ a / (a @ a), a)
        return x

    def hub_torque_total(self, x: np.ndarray, w: np.ndarray, mode: np.ndarray) -> np.ndarray:
        """Total torque on the hub (control + disturbance + bearing) in each phase."""
        w = np.asarray(w, float)
        slide = w - mode * self.c1 - self.c2 * (x @ self.c_rate)
        stuck = -(x @ self.hold_row)
        return np.where(mode == 0, stuck, slide)

    def exact_transition(self, tau: float, stuck: bool) -> ModeMatrices:
        """Exact step of length ``tau`` in one phase (``x+ = F x + G v`` when sliding)."""
        if stuck:
            return _transition(self.A_stuck, np.zeros(self.n), tau)
        return _transition(self.A_slide, self.B, tau)

    def exact_state(self, x0: np.ndarray, v: float, tau: float, stuck: bool) -> np.ndarray:
        """State after ``tau`` from ``x0`` in one phase (``v`` the constant input when sliding)."""
        if tau == 0:
            return np.array(x0, float)
        A = self.A_stuck if stuck else self.A_slide
        T = _transition(A, self.B if not stuck else np.zeros(self.n), tau)
        return T.F @ x0 + T.G * v


def _mv(M: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Row-wise ``M x``: one shared matrix (2-D) or one per member (3-D)."""
    return x @ M.T if M.ndim == 2 else np.einsum("pij,pj->pi", M, x)


def _vd(v: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Row-wise ``v . x``: one shared vector (1-D) or one per member (2-D)."""
    return x @ v if v.ndim == 1 else np.einsum("pi,pi->p", v, x)


class PlantBatch:
    """One plant shared by every member, or one plant per member (same state size).

    Holds the exact substep transitions and the measurement rows, stacked along a leading
    member axis only when the plants differ, so a shared plant keeps single matrix products;
    and, built on first use, the :class:`BatchSteps` of the distinct plants (a plant object
    that several members fly is computed once).

    Attributes
    ----------
    plant_index : ndarray of int, shape (len(plants),)
        Row of each member's plant in the :class:`BatchSteps` stacks.
    """

    def __init__(self, plants: FrictionPlant | list[FrictionPlant], h: float) -> None:
        plants = [plants] if isinstance(plants, FrictionPlant) else list(plants)
        if not plants:
            raise ValueError("need at least one plant")
        n = plants[0].n
        if any(p.n != n for p in plants):
            raise ValueError("every plant of a batch must have the same number of states")
        names = plants[0].modal.output_names
        if any(p.modal.output_names != names for p in plants):
            raise ValueError("every plant of a batch must have the same outputs")
        self.plants = plants
        self.shared = len(plants) == 1
        self.n = n
        self.h = float(h)
        self.output_names = names
        # distinct plant objects (e.g. a robust set flown by every candidate): computed once
        first: dict[int, int] = {}
        for p in plants:
            first.setdefault(id(p), len(first))
        self.plant_index = np.array([first[id(p)] for p in plants], dtype=np.intp)
        distinct = list({id(p): p for p in plants}.values())
        self._distinct = distinct
        # augmented phase matrices (0 sliding, 1 stuck) and their exact substep transitions:
        # one batched expm, the same numbers as FrictionPlant.transitions plant by plant
        aug = np.zeros((2, len(distinct), n + 1, n + 1))
        for q, p in enumerate(distinct):
            aug[0, q, :n, :n] = p.A_slide
            aug[0, q, :n, n] = p.B
            aug[1, q, :n, :n] = p.A_stuck
        self._aug = aug
        self._substep = scipy.linalg.expm(aug * h)
        self._guard = np.stack([np.stack([p.c_rate for p in distinct]),
                                np.stack([p.hold_row for p in distinct])])
        self._steps: dict[tuple[int, bool], BatchSteps] = {}
        idx = self.plant_index

        def stack(values):
            arr = np.stack([np.asarray(v, float) for v in values])
            return arr[0] if self.shared else arr[idx]

        self.F_slide = stack(self._substep[0, :, :n, :n])
        self.G_slide = stack(self._substep[0, :, :n, n])
        self.F_stuck = stack(self._substep[1, :, :n, :n])
        self.c_theta = stack(p.c_theta for p in distinct)
        self.c_rate = stack(p.c_rate for p in distinct)
        self.hold = stack(p.hold_row for p in distinct)
        # an angular impulse H on the hub: eta' jumps by Phi^T b H
        self.impulse = stack(np.asarray(p.modal.B[:, 0]) for p in distinct)
        self.C = stack(p.modal.C for p in distinct)
        self.D = stack(p.modal.D[:, 0] for p in distinct)
        self.a = stack(p.a for p in distinct)
        self.a_norm2 = stack([p.a @ p.a] for p in distinct).reshape(-1) if not self.shared else (
            np.array(float(plants[0].a @ plants[0].a)))
        self.c1 = stack([p.c1] for p in distinct).reshape(-1) if not self.shared else np.array(
            plants[0].c1)
        self.c2 = stack([p.c2] for p in distinct).reshape(-1) if not self.shared else np.array(
            plants[0].c2)
        self.friction = any(p.c1 > 0 for p in plants)
        self.frictionless = all(p.c1 == 0 and p.c2 == 0 for p in plants)

    def member(self, i: int) -> FrictionPlant:
        """The plant of member ``i``."""
        return self.plants[0 if self.shared else i]

    def steps(self, m: int, *, events: bool = True) -> BatchSteps:
        """:class:`BatchSteps` for ``m`` substeps per control period (built on first use)."""
        key = (m, events)
        st = self._steps.get(key)
        if st is None:
            hub = np.stack([p.a for p in self._distinct])
            st = BatchSteps.build(self._aug, self._substep, self._guard, hub, self.h, m,
                                  events=events)
            self._steps[key] = st
        return st

    def theta(self, x: np.ndarray) -> np.ndarray:
        """Hub angle of each member."""
        return _vd(self.c_theta, x)

    def rate(self, x: np.ndarray) -> np.ndarray:
        """Hub rate of each member."""
        return _vd(self.c_rate, x)

    def holding_torque(self, x: np.ndarray, w: np.ndarray,
                       idx: np.ndarray | None = None) -> np.ndarray:
        """Bearing torque that holds each member's hub still (``idx``: the members that the
        rows of ``x`` and ``w`` belong to, when they are a subset)."""
        hold = self.hold if (self.shared or idx is None) else self.hold[idx]
        return -np.asarray(w) - _vd(hold, x)

    def hub_torque_total(self, x: np.ndarray, w: np.ndarray, mode: np.ndarray) -> np.ndarray:
        """Total torque on each hub (control + disturbance + bearing)."""
        slide = w - mode * self.c1 - self.c2 * self.rate(x)
        return np.where(mode == 0, -_vd(self.hold, x), slide)

    def outputs(self, x: np.ndarray, w_total: np.ndarray) -> np.ndarray:
        """Every output of each member, shape (batch, n_outputs)."""
        return _mv(self.C, x) + w_total[:, None] * self.D

    def step_slide(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Exact sliding substep with constant hub input ``v``."""
        return _mv(self.F_slide, x) + v[:, None] * self.G_slide

    def step_stuck(self, x: np.ndarray) -> np.ndarray:
        """Exact substep with the hub held."""
        return _mv(self.F_stuck, x)
