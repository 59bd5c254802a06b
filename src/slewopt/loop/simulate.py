"""Closed-loop simulation of the digital loop: exact between events, batched over gain sets.

The controller runs at ``sample_rate`` with a zero-order hold. Inside each control period the
plant is propagated in ``substeps`` exact steps (matrix exponentials of the sliding or stuck
phase, see :mod:`slewopt.loop.plant`); strain gauges are sampled at the substeps. Phase changes of
the bearing (stick, break-away, reversal) are detected at every substep and located to machine
precision on the exact solution, so the simulation is event-accurate. Many gain sets (or plants)
run at once, along the leading axis of every array.

A control period is processed as a block. What the loop measures after each substep (hub rate,
holding-torque row, angle, every output) comes straight from the period's start state in one
product with the measured rows times the powers of the substep transition of each member's phase
(from :class:`~slewopt.loop.plant.BatchSteps`), and the end state in another; the states of every
substep are formed only for the members whose guard changed sign at some substep: those are
taken back to the first such substep, their phase changes located there, the rest of their
period propagated again in the new phase, and their substeps measured again.

A phase change is located by scanning its substep in ``N_SCAN`` exact pieces (precomputed
transitions) and, inside the first piece whose end has the guard's sign changed, by safeguarded
Newton iterations on the exact solution written as its Taylor series over the piece (precomputed
matrices, checked against the matrix exponential to round-off when built; a plant whose series
would not converge falls back to a fresh matrix exponential per trial time,
:func:`resolve_events`). A few simultaneous events are located member by member, many at once in
vectorized rounds.

Resolution limits, by design: a phase change is detected when the guard has changed sign at the
end of a substep (or at one of the ``N_SCAN`` points inside it while events are being located),
so a stick-and-break-away pair shorter than that, or a double zero crossing of the rate inside it,
is not seen (refine ``substeps`` to resolve them); impulses are applied at the start of the
substep that contains their time.

When no member has a gauge gain (``g3 = 0`` for all), the strain-gauge filter cannot reach the
control and is not run; its noise samples are still drawn, so the random streams (and with them
the disturbances) are those of a run that filters them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from slewopt.loop.controller import ImpulseSchedule, SampledController
from slewopt.loop.events import (
    SimulationError,
    resolve_batch,
    resolve_events,
    resolve_one,
    resolve_phase_changes,
)
from slewopt.loop.laws import Reference
from slewopt.loop.plant import FrictionPlant, PlantBatch
from slewopt.loop.sensors import Sensors
from slewopt.problem.spec import MAX_RUN_POINTS

__all__ = ["LoopConfig", "SimulationError", "SimulationHistory", "resolve_phase_changes",
           "simulate_loop"]

# members meeting an event at once above which the vectorized event location pays off
_FEW_EVENTS = 8


@dataclass(frozen=True)
class LoopConfig:
    """The digital loop and its environment (SI units).

    Attributes
    ----------
    sample_rate : float
        Control rate [Hz].
    substeps : int
        Exact plant steps (and gauge samples) per control period.
    duration : float
        Simulated time [s].
    u_max : float
        Actuator saturation [N m] (``inf`` for none).
    sensors : Sensors
        Measurement chain.
    disturbance_sigma : float
        1-sigma white disturbance torque, held over each control period [N m].
    impulses : tuple of (float, float)
        ``(time [s], angular impulse [N m s])`` applied to the hub.
    seed : int
        Seed of the noise generator (gauge noise, disturbances).
    common_noise : bool
        Every member of a batch sees the same noise realization (common random numbers: what
        a search comparing candidates needs, and a member's result then does not depend on
        its row or the batch size). False: each member draws its own (Monte Carlo).
    max_events : int
        Bearing phase changes allowed in one substep before the run is declared chattering.
    member_seeds : tuple of int, optional
        One noise seed per member (instead of ``seed``): member ``i`` then sees exactly the
        noise of a one-member run with ``seed = member_seeds[i]``, whatever the batch (Monte
        Carlo draws that must not depend on how they are chunked). Not with ``common_noise``.
    """

    sample_rate: float = 75.0
    substeps: int = 10
    duration: float = 20.0
    u_max: float = math.inf
    sensors: Sensors = field(default_factory=Sensors)
    disturbance_sigma: float = 0.0
    impulses: tuple[tuple[float, float], ...] = ()
    seed: int = 0
    max_events: int = 50
    common_noise: bool = False
    member_seeds: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        if self.member_seeds is not None and self.common_noise:
            raise ValueError("member_seeds: not with common_noise (one realization for all)")
        if not self.sample_rate > 0:
            raise ValueError(f"sample_rate = {self.sample_rate!r}: must be > 0")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ValueError(f"substeps = {self.substeps!r}: must be an integer >= 1")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration = {self.duration!r}: must be a finite number > 0 [s]")
        points = self.duration * self.sample_rate
        if points > MAX_RUN_POINTS:
            raise ValueError(
                f"duration = {self.duration:g} s: {points:.3g} control samples at "
                f"{self.sample_rate:g} Hz; at most {MAX_RUN_POINTS:g} are allowed "
                f"(duration <= {MAX_RUN_POINTS / self.sample_rate:g} s)")
        if not self.u_max > 0:
            raise ValueError(f"u_max = {self.u_max!r}: must be > 0")
        if self.disturbance_sigma < 0:
            raise ValueError(f"disturbance_sigma = {self.disturbance_sigma!r}: must be >= 0")

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return 1.0 / self.sample_rate

    @property
    def n_samples(self) -> int:
        """Control samples in the run."""
        return round(self.duration * self.sample_rate)


@dataclass(frozen=True)
class SimulationHistory:
    """Histories of a batch of closed-loop runs.

    Attributes
    ----------
    t : ndarray, shape (n_t,)
        Substep times [s] (``t[0] = 0``).
    theta, rate, torque : ndarray, shape (batch, n_t)
        Hub angle [rad], hub rate [rad/s], applied (saturated) control torque [N m].
    outputs : dict of str to ndarray
        Every modal-model output, shape (batch, n_t) (only when ``store_outputs``).
    x_final : ndarray, shape (batch, n_states)
        Final modal states.
    stuck : ndarray of bool, shape (batch, n_t)
        Whether the hub was stuck in its bearing.
    events : int
        Bearing phase changes located.
    peaks : dict of str to ndarray
        Largest ``|output|`` over the run per member, for every output (tracked even when the
        histories are not stored).
    h : float
        Substep length [s].
    """

    t: np.ndarray
    theta: np.ndarray
    rate: np.ndarray
    torque: np.ndarray
    outputs: dict[str, np.ndarray]
    x_final: np.ndarray
    stuck: np.ndarray
    events: int
    peaks: dict[str, np.ndarray] = field(default_factory=dict)
    h: float = 0.0


def simulate_loop(
    plant: FrictionPlant | list[FrictionPlant],
    reference: Reference,
    gains: np.ndarray,
    x0: np.ndarray,
    config: LoopConfig,
    *,
    store_outputs: bool = True,
) -> SimulationHistory:
    """Run the sampled-data loop for every row of ``gains`` (shape (batch, 3) or (3,)).

    Parameters
    ----------
    plant : FrictionPlant or list of FrictionPlant
        Structure and bearing, shared by every member, or one per member (Monte Carlo draws;
        same state size and outputs). With several plants, ``gains`` may be one row.
    reference : Reference
        Reference of the law (I, II or exact), or a batch of references whose :meth:`at`
        returns one column per member.
    gains : ndarray
        ``[g1, g2, g3]`` per member (SI), already checked against the stable region.
    x0 : ndarray
        Initial modal state (shared, or one per member: needed when the plants differ, since
        their mode shapes do).
    config : LoopConfig
        Digital loop, sensors, disturbances, duration.
    store_outputs : bool
        Keep every output's history (memory ~ batch x substeps x outputs).

    Returns
    -------
    SimulationHistory
        Histories at every substep, final states, peaks of every output.

    Raises
    ------
    SimulationError
        If the bearing changes phase more than ``config.max_events`` times in one substep.
    """
    gains = np.atleast_2d(np.asarray(gains, float))
    m_sub = config.substeps
    h = config.dt / m_sub
    pb = PlantBatch(plant, h)
    P = gains.shape[0]
    if not pb.shared:
        if P == 1:
            gains = np.repeat(gains, len(pb.plants), axis=0)
            P = gains.shape[0]
        if P != len(pb.plants):
            raise ValueError(f"{len(pb.plants)} plants but {P} gain rows: give one row, or one "
                             "per plant")
    n = pb.n
    names = pb.output_names
    x = np.broadcast_to(np.asarray(x0, float), (P, n)).copy()
    has_rq = "root_quantity" in names
    i_rq = names.index("root_quantity") if has_rq else None
    friction = pb.friction
    frictionless = pb.frictionless
    shared = pb.shared
    c1, c2 = pb.c1, pb.c2
    K = config.n_samples
    n_t = K * m_sub + 1
    t = np.arange(n_t) * h
    theta_h = np.empty((P, n_t))
    rate_h = np.empty((P, n_t))
    torque_h = np.zeros((P, n_t))
    stuck_h = np.zeros((P, n_t), dtype=bool)

    # Bearing phase per member: +1 / -1 sliding, 0 stuck; without Coulomb friction always "+1"
    # (the sign only multiplies c1 = 0).
    mode = np.ones(P)
    if friction:
        r0 = pb.rate(x)
        mode = np.where(r0 > 0, 1.0, np.where(r0 < 0, -1.0, 0.0))
    events = 0
    schedule = ImpulseSchedule(config.impulses, h)
    # the digital side (encoder, filters, noise streams, law, limit), shared with the nonlinear
    # plant's loop
    ctrl = SampledController(config, gains, reference, pb.theta(x),
                             pb.outputs(x, np.zeros(P))[:, i_rq] if has_rq else None)

    peak = np.zeros((P, len(names)))
    y_hist = np.empty((n_t, P, len(names))) if store_outputs else None

    def col(v: np.ndarray) -> np.ndarray:
        """A per-member array (or a shared scalar) broadcast against (batch, m)."""
        return v[:, None] if v.ndim else v

    def check_stick_at_rest(idx: np.ndarray, w: np.ndarray) -> None:
        """Members with zero hub rate: stick if the bearing can hold them, else start sliding."""
        lam = pb.holding_torque(x[idx], w[idx], idx)
        lim = c1 if c1.ndim == 0 else c1[idx]
        mode[idx] = np.where(np.abs(lam) <= lim, 0.0, -np.sign(lam))

    # transitions over 1 .. m substeps of each phase (the measured rows of a period below)
    bs = pb.steps(m_sub, events=friction)
    q_of = pb.plant_index if not shared else np.zeros(P, dtype=np.intp)
    c1_m = np.broadcast_to(c1, (P,))
    a_m = np.broadcast_to(pb.a, (P, pb.a.shape[-1]))
    a2_m = np.broadcast_to(pb.a_norm2, (P,))
    hold_m = np.broadcast_to(pb.hold, (P, n))
    ok_m = bs.taylor_ok[q_of]

    def resolve(p: np.ndarray, xs: np.ndarray, md: np.ndarray, wp: np.ndarray,
                t0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Members ``p`` over one substep from ``xs``, every phase change located."""
        fast = ok_m[p]
        if fast.all():
            return resolve_batch(bs, q_of[p], xs, md, wp, c1_m[p], a_m[p], a2_m[p], hold_m[p],
                                  h, config.max_events, t0)
        xe, me, ne = np.array(xs), np.array(md), np.zeros(p.size, dtype=int)
        if fast.any():
            f = np.flatnonzero(fast)
            xe[f], me[f], ne[f] = resolve_batch(bs, q_of[p[f]], xs[f], md[f], wp[f],
                                                 c1_m[p[f]], a_m[p[f]], a2_m[p[f]],
                                                 hold_m[p[f]], h, config.max_events, t0[f])
        for i in np.flatnonzero(~fast):  # series not usable: a matrix exponential per trial
            xe[i], me[i], ne[i] = resolve_events(pb.member(int(p[i])), xs[i], float(md[i]),
                                                  float(wp[i]), h, config.max_events,
                                                  float(t0[i]))
        return xe, me, ne

    Xb = np.empty((P, m_sub, n))  # states after each substep of the period
    # every measured row of the substep states in one product: hub rate, holding-torque row,
    # hub angle, then every output (C x; the feedthrough D is added with the hub torque)
    n_y = 3 + len(names)
    if shared:
        CT = np.ascontiguousarray(np.vstack([pb.c_rate, pb.hold, pb.c_theta, pb.C]).T)
    else:
        CT = np.ascontiguousarray(np.concatenate(
            [pb.c_rate[:, None], pb.hold[:, None], pb.c_theta[:, None], pb.C],
            axis=1).transpose(0, 2, 1))
    Yb = np.empty((P, m_sub, n_y))  # those rows after each substep of the period
    Yb2 = Yb.reshape(P, m_sub * n_y)
    # A period's measured rows straight from its start (the rows times the powers of the
    # substep transition, SY) and its end state (SL), per distinct plant and phase; the states
    # of every substep are formed only for the members whose bearing changes phase.
    n_q = bs.S.shape[1]
    S5 = bs.S.reshape(2, n_q, m_sub, n, n + 1)
    rows_q = (CT.T[None] if shared else CT[np.unique(q_of, return_index=True)[1]]
              .transpose(0, 2, 1))
    SY = np.einsum("qyi,pqmij->pqmyj", rows_q, S5).reshape(2, n_q, m_sub * n_y, n + 1)
    SL = S5[:, :, -1]
    if shared:
        SYT = np.ascontiguousarray(SY[:, 0].transpose(0, 2, 1))  # (phase, n + 1, m n_y)
        SLT = np.ascontiguousarray(SL[:, 0].transpose(0, 2, 1))
    else:
        SY_cur, SL_cur = SY[0, q_of], SL[0, q_of]  # each member's stacks in its phase
        cur_stuck = np.zeros(P, dtype=bool)

    def sync_phase() -> None:
        """Per-member plants: point each member's stacks at its current phase."""
        chg = np.flatnonzero((mode == 0) != cur_stuck)
        if chg.size:
            st = (mode[chg] == 0).astype(np.intp)
            SY_cur[chg] = SY[st, q_of[chg]]
            SL_cur[chg] = SL[st, q_of[chg]]
            cur_stuck[chg] = st == 1

    def measure(s: int, e: int, rows: np.ndarray) -> None:
        """``Yb`` of substeps ``s .. e - 1`` of members ``rows`` from their states ``Xb``."""
        if shared:
            Yb[rows, s:e] = (Xb[rows, s:e].reshape(-1, n) @ CT).reshape(rows.size, e - s, n_y)
        else:
            Yb[rows, s:e] = np.matmul(Xb[rows, s:e], CT[rows])
    Mb = np.ones((P, m_sub))  # phases after each substep (all "+1" without friction)
    Z = np.empty((P, n + 1))  # (state, held hub input) at the start of a segment

    def events_one(pa: int, i: int, s: int, e: int, w: np.ndarray, j0: int) -> None:
        """Member ``pa`` from substep ``i`` (its first with a guard sign change) to the end
        ``e`` of the segment that starts at substep ``s``."""
        nonlocal events
        qa = int(q_of[pa])
        md, wp, cp = float(mode[pa]), float(w[pa]), float(c1_m[pa])
        xs = x[pa] if i == s else Xb[pa, i - 1]
        zt = np.empty(n + 1)
        while True:
            if ok_m[pa]:
                xe, md, ne = resolve_one(bs, qa, xs, md, wp, cp, a_m[pa], float(a2_m[pa]),
                                          hold_m[pa], h, config.max_events, (j0 + i) * h)
            else:  # series not usable: a matrix exponential per trial time
                xe, md, ne = resolve_events(pb.member(pa), xs, md, wp, h, config.max_events,
                                             (j0 + i) * h)
            events += ne
            Xb[pa, i] = xe
            Mb[pa, i] = md
            i += 1
            if i == e:
                break
            # the rest of the segment in the new phase, in one product
            ph = 1 if md == 0 else 0
            zt[:n] = xe
            zt[n] = 0.0 if md == 0 else wp - md * cp
            Y = (bs.S[ph, qa, :(e - i) * n] @ zt).reshape(e - i, n)
            gY = Y @ bs.guard[ph, qa]
            bad = np.abs(-wp - gY) > cp if md == 0 else gY * md < 0
            jh = int(bad.argmax()) if bad.any() else e - i
            Xb[pa, i:i + jh] = Y[:jh]
            Mb[pa, i:i + jh] = md
            if jh == e - i:
                break
            xs = Y[jh - 1] if jh else xe
            i += jh
        mode[pa] = md

    def advance(s: int, e: int, w: np.ndarray, j0: int) -> None:
        """Substeps ``s .. e - 1`` of the period starting at substep ``j0``: every member's
        states at once, then the members whose guard changed sign are taken back to their
        first such substep, their events located, and the rest of their substeps redone."""
        nonlocal x, events
        L = e - s
        Z[:, :n] = x
        Z[:, n] = w - mode * c1
        whole = L == m_sub  # the whole period (no impulse inside): products straight into Yb
        if shared:
            if whole:
                np.matmul(Z, SYT[0], out=Yb2)
                x_end = Z @ SLT[0]
            else:
                Yb[:, s:e] = (Z @ SYT[0, :, :L * n_y]).reshape(P, L, n_y)
                x_end = Z @ bs.S[0, 0, (L - 1) * n:L * n].T
            if friction:
                stk = np.flatnonzero(mode == 0)
                if stk.size:
                    Yb[stk, s:e] = (Z[stk] @ SYT[1, :, :L * n_y]).reshape(stk.size, L, n_y)
                    x_end[stk] = Z[stk] @ (SLT[1] if whole else
                                           bs.S[1, 0, (L - 1) * n:L * n].T)
        else:
            if friction:
                sync_phase()
            if whole:
                np.matmul(SY_cur, Z[:, :, None], out=Yb2[:, :, None])
                x_end = np.matmul(SL_cur, Z[:, :, None])[:, :, 0]
            else:
                Yb[:, s:e] = np.matmul(SY_cur[:, :L * n_y], Z[:, :, None]).reshape(P, L, n_y)
                x_end = np.einsum("aij,aj->ai", bs.S[cur_stuck.astype(np.intp), q_of,
                                                     (L - 1) * n:L * n], Z)
        if not friction:
            x = x_end
            return
        Mb[:, s:e] = mode[:, None]
        r_b = Yb[:, s:e, 0]
        lam_b = -w[:, None] - Yb[:, s:e, 1]
        hit = np.where((mode != 0)[:, None], r_b * mode[:, None] < 0, np.abs(lam_b) > col(c1))
        p = np.flatnonzero(hit.any(axis=1))
        touched = p
        if p.size:  # their states at every substep of the segment, in their phase
            ph_p = (mode[p] == 0).astype(np.intp)
            Xb[p, s:e] = np.einsum("aij,aj->ai", bs.S[ph_p, q_of[p], :L * n],
                                   Z[p]).reshape(p.size, L, n)
        if 0 < p.size <= _FEW_EVENTS:
            first = s + hit[p].argmax(axis=1)
            for pa, ia in zip(p.tolist(), first.tolist(), strict=True):
                events_one(pa, ia, s, e, w, j0)
        elif p.size:
            i = s + hit[p].argmax(axis=1)  # first substep whose end has the guard changed
            xs = np.where((i == s)[:, None], x[p], Xb[p, np.maximum(i - 1, s)])
            md, wp = mode[p], w[p]
            while p.size:
                xe, md, ne = resolve(p, xs, md, wp, (j0 + i) * h)
                events += int(ne.sum())
                Xb[p, i] = xe
                Mb[p, i] = md
                i = i + 1
                # the rest of the segment in the new phase, in one product per member
                rest = e - i
                more = rest > 0
                mode[p[~more]] = md[~more]
                p, i, xe, md, wp, rest = p[more], i[more], xe[more], md[more], wp[more], rest[more]
                if not p.size:
                    break
                n_rest = int(rest.max())
                st = md == 0
                Zt = np.empty((p.size, n + 1))
                Zt[:, :n] = xe
                Zt[:, n] = np.where(st, 0.0, wp - md * c1_m[p])
                Y = np.einsum("aij,aj->ai", bs.S[st.astype(np.intp), q_of[p], :n_rest * n],
                              Zt).reshape(p.size, n_rest, n)
                gY = np.einsum("asi,ai->as", Y, bs.guard[st.astype(np.intp), q_of[p]])
                bad = np.where(st[:, None], np.abs(-wp[:, None] - gY) > c1_m[p][:, None],
                               gY * md[:, None] < 0)
                bad &= np.arange(n_rest) < rest[:, None]
                jh = np.where(bad.any(axis=1), bad.argmax(axis=1), rest)
                for a_, (pa, ia, ja) in enumerate(zip(p.tolist(), i.tolist(), jh.tolist(),
                                                     strict=True)):
                    Xb[pa, ia:ia + ja] = Y[a_, :ja]
                    Mb[pa, ia:ia + ja] = md[a_]
                again = jh < rest
                mode[p[~again]] = md[~again]
                sel = np.flatnonzero(again)
                xs = np.where((jh[sel] == 0)[:, None], xe[sel],
                              Y[sel, np.maximum(jh[sel] - 1, 0)])
                p, i, md, wp = p[sel], i[sel] + jh[sel], md[sel], wp[sel]
        if touched.size:  # their substeps were redone: measure them again
            measure(s, e, touched)
            x_end[touched] = Xb[touched, e - 1]
        x = x_end

    # --- t = 0 -------------------------------------------------------------------------
    u = np.zeros(P)
    theta_h[:, 0] = pb.theta(x)
    rate_h[:, 0] = pb.rate(x)
    if friction:
        stuck_h[:, 0] = mode == 0
    y0 = pb.outputs(x, u if frictionless else pb.hub_torque_total(x, u, mode))
    np.maximum(peak, np.abs(y0), out=peak)
    if y_hist is not None:
        y_hist[0] = y0
    D_b = pb.D if shared else pb.D[:, None, :]
    for k in range(K):
        j0 = k * m_sub
        # --- measure and compute the control at t_k (the state just recorded) ------------
        u, w = ctrl.command(k, theta_h[:, j0], rate_h[:, j0])
        if friction:
            rest = np.flatnonzero(mode == 0)
            if rest.size:
                check_stick_at_rest(rest, w)
        # --- propagate over the control period in exact substeps ------------------------
        i = 0
        while i < m_sub:
            for magnitude in schedule.pop_due((j0 + i) * h):
                x += magnitude * pb.impulse
                if friction:
                    r_now = pb.rate(x)
                    mode[:] = np.where(r_now > 0, 1.0, np.where(r_now < 0, -1.0, 0.0))
                    check_stick_at_rest(np.flatnonzero(mode == 0), w)
            e = schedule.segment_end(j0, i, m_sub)  # to the next substep an impulse hits
            advance(i, e, w, j0)
            i = e
        # --- record the period's substeps -------------------------------------------------
        blk = slice(j0 + 1, j0 + 1 + m_sub)
        r_b = Yb[:, :, 0]
        theta_h[:, blk] = Yb[:, :, 2]
        rate_h[:, blk] = r_b
        torque_h[:, blk] = u[:, None]
        if friction:
            stuck_h[:, blk] = Mb == 0
        Cx = Yb[:, :, 3:]
        if frictionless:
            y = Cx + w[:, None, None] * D_b
        else:
            w_tot = np.where(Mb == 0, -Yb[:, :, 1], w[:, None] - Mb * col(c1) - col(c2) * r_b)
            y = Cx + w_tot[:, :, None] * D_b
        np.maximum(peak, np.abs(y).max(axis=1) if m_sub > 1 else np.abs(y[:, 0]), out=peak)
        if y_hist is not None:
            y_hist[blk] = y.transpose(1, 0, 2)
        if has_rq:
            ctrl.read_gauges(y[:, :, i_rq])
    outs = ({name: y_hist[:, :, i].T.copy() for i, name in enumerate(names)}
            if y_hist is not None else {})
    peaks = {name: peak[:, i] for i, name in enumerate(names)}
    return SimulationHistory(t, theta_h, rate_h, torque_h, outs, x.copy(), stuck_h, events,
                             peaks, h)
