"""Closed-loop simulation of the digital loop: exact between events, batched over gain sets.

The controller runs at ``sample_rate`` with a zero-order hold. Inside each control period the
plant is propagated in ``substeps`` exact steps (matrix exponentials of the sliding or stuck
phase, see :mod:`slewopt.loop.plant`); strain gauges are sampled at the substeps. Phase changes of
the bearing (stick, break-away, reversal) are detected at every substep and located to machine
precision on the exact solution, so the simulation is event-accurate. Many gain sets (or plants)
run at once, along the leading axis of every array.

A control period is processed as a block. Every member's states after each of its substeps come
from one product with the powers of the substep transition of its phase
(:class:`~slewopt.loop.plant.BatchSteps`), and the block is measured at once (angle, rate,
holding torque, every output). Members whose guard changed sign at some substep are taken back to
the first such substep, their phase changes located there, and the rest of their period
propagated again in the new phase.

A phase change is located by scanning its substep in ``N_SCAN`` exact pieces (precomputed
transitions) and, inside the first piece whose end has the guard's sign changed, by safeguarded
Newton iterations on the exact solution written as its Taylor series over the piece (precomputed
matrices, checked against the matrix exponential to round-off when built; a plant whose series
would not converge falls back to a fresh matrix exponential per trial time,
:func:`_resolve_events`). A few simultaneous events are located member by member, many at once in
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

from slewopt.loop.events import (
    SimulationError,
    _resolve_batch,
    _resolve_events,
    _resolve_one,
    resolve_phase_changes,
)
from slewopt.loop.laws import Reference
from slewopt.loop.plant import FrictionPlant, PlantBatch
from slewopt.loop.sensors import Sensors, quantize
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

    def __post_init__(self) -> None:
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


def _controller(gains: np.ndarray, ref: tuple, theta_m, rate_m, rq_m) -> np.ndarray:
    u_r, th_r, w_r, rq_r = ref
    return u_r - (gains[:, 0] * (theta_m - th_r) + gains[:, 1] * (rate_m - w_r)
                  + gains[:, 2] * (rq_m - rq_r))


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
    rng = np.random.default_rng(config.seed)
    has_rq = "root_quantity" in names
    i_rq = names.index("root_quantity") if has_rq else None
    friction = pb.friction
    frictionless = pb.frictionless
    shared = pb.shared
    c1, c2 = pb.c1, pb.c2
    sens = config.sensors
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
    impulses = sorted(config.impulses)
    imp_i = 0

    # measurement chain state
    rate_state = (sens.rate.initial_state(quantize(pb.theta(x), sens.encoder_resolution))
                  if sens.rate is not None else None)
    gauge_state = (sens.gauge.initial_state(np.zeros(P)) if sens.gauge is not None else None)
    rq_meas = np.zeros(P)
    gauge_chain = has_rq and (sens.gauge is not None or sens.gauge_noise > 0)
    gauge_noise = gauge_chain and sens.gauge_noise > 0
    # with g3 = 0 for every member the gauge reading is multiplied by zero: skip the filter
    run_gauge = gauge_chain and bool(np.any(gains[:, 2] != 0))
    exact_rq = has_rq and sens.gauge is None and sens.gauge_noise == 0

    # Random numbers of a period, in the order the loop consumes them: the disturbance, then one
    # gauge-noise sample per substep. Drawn for many periods at once (the same stream).
    n_d = 1 if config.disturbance_sigma > 0 else 0
    n_rand = n_d + (m_sub if gauge_noise else 0)
    P_rand = 1 if config.common_noise else P  # one realization broadcast to every member
    chunk = max(1, min(K, 2**20 // max(1, n_rand * P_rand)))
    rand = np.empty((0, n_rand, P_rand))

    peak = np.zeros((P, len(names)))
    y_hist = np.empty((n_t, P, len(names))) if store_outputs else None

    def vdb(vec: np.ndarray, X: np.ndarray) -> np.ndarray:
        """Row-wise ``vec . x`` of a block of states (batch, m, n): shape (batch, m)."""
        if shared:  # one product over every row (a 3-D matmul would loop over the members)
            return (X.reshape(-1, n) @ vec).reshape(X.shape[:2])
        return np.einsum("pmi,pi->pm", X, vec)

    def col(v: np.ndarray) -> np.ndarray:
        """A per-member array (or a shared scalar) broadcast against (batch, m)."""
        return v[:, None] if v.ndim else v

    def check_stick_at_rest(idx: np.ndarray, w: np.ndarray) -> None:
        """Members with zero hub rate: stick if the bearing can hold them, else start sliding."""
        lam = pb.holding_torque(x[idx], w[idx], idx)
        lim = c1 if c1.ndim == 0 else c1[idx]
        mode[idx] = np.where(np.abs(lam) <= lim, 0.0, -np.sign(lam))

    # transitions over 1 .. m substeps of each phase: one product gives a period's states
    bs = pb.steps(m_sub, events=friction)
    q_of = pb.plant_index if not shared else np.zeros(P, dtype=np.intp)
    if shared:
        ST_slide, ST_stuck = bs.S[0, 0].T, bs.S[1, 0].T
    else:
        S_cur = bs.S[0, q_of]  # each member's stack in its current phase
        cur_stuck = np.zeros(P, dtype=bool)
    c1_m = np.broadcast_to(c1, (P,))
    a_m = np.broadcast_to(pb.a, (P, pb.a.shape[-1]))
    a2_m = np.broadcast_to(pb.a_norm2, (P,))
    hold_m = np.broadcast_to(pb.hold, (P, n))
    ok_m = bs.taylor_ok[q_of]

    def sync_phase() -> None:
        """Per-member plants: point each member's stack at its current phase."""
        chg = np.flatnonzero((mode == 0) != cur_stuck)
        if chg.size:
            st = mode[chg] == 0
            S_cur[chg] = bs.S[st.astype(np.intp), q_of[chg]]
            cur_stuck[chg] = st

    def resolve(p: np.ndarray, xs: np.ndarray, md: np.ndarray, wp: np.ndarray,
                t0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Members ``p`` over one substep from ``xs``, every phase change located."""
        fast = ok_m[p]
        if fast.all():
            return _resolve_batch(bs, q_of[p], xs, md, wp, c1_m[p], a_m[p], a2_m[p], hold_m[p],
                                  h, config.max_events, t0)
        xe, me, ne = np.array(xs), np.array(md), np.zeros(p.size, dtype=int)
        if fast.any():
            f = np.flatnonzero(fast)
            xe[f], me[f], ne[f] = _resolve_batch(bs, q_of[p[f]], xs[f], md[f], wp[f],
                                                 c1_m[p[f]], a_m[p[f]], a2_m[p[f]],
                                                 hold_m[p[f]], h, config.max_events, t0[f])
        for i in np.flatnonzero(~fast):  # series not usable: a matrix exponential per trial
            xe[i], me[i], ne[i] = _resolve_events(pb.member(int(p[i])), xs[i], float(md[i]),
                                                  float(wp[i]), h, config.max_events,
                                                  float(t0[i]))
        return xe, me, ne

    Xb = np.empty((P, m_sub, n))  # states after each substep of the period
    Xb2 = Xb.reshape(P, m_sub * n)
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
                xe, md, ne = _resolve_one(bs, qa, xs, md, wp, cp, a_m[pa], float(a2_m[pa]),
                                          hold_m[pa], h, config.max_events, (j0 + i) * h)
            else:  # series not usable: a matrix exponential per trial time
                xe, md, ne = _resolve_events(pb.member(pa), xs, md, wp, h, config.max_events,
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
        whole = L == m_sub  # the whole period (no impulse inside): products straight into Xb
        if shared:
            if whole:
                np.matmul(Z, ST_slide, out=Xb2)
            else:
                Xb[:, s:e] = (Z @ ST_slide[:, :L * n]).reshape(P, L, n)
            if friction:
                stk = np.flatnonzero(mode == 0)
                if stk.size:
                    Xb[stk, s:e] = (Z[stk] @ ST_stuck[:, :L * n]).reshape(stk.size, L, n)
        else:
            if friction:
                sync_phase()
            if whole:
                np.matmul(S_cur, Z[:, :, None], out=Xb2[:, :, None])
            else:
                Xb[:, s:e] = np.matmul(S_cur[:, :L * n], Z[:, :, None]).reshape(P, L, n)
        if not friction:
            x = Xb[:, e - 1].copy()
            return
        Mb[:, s:e] = mode[:, None]
        X = Xb[:, s:e]
        r_b = vdb(pb.c_rate, X)
        lam_b = -w[:, None] - vdb(pb.hold, X)
        hit = np.where((mode != 0)[:, None], r_b * mode[:, None] < 0, np.abs(lam_b) > col(c1))
        p = np.flatnonzero(hit.any(axis=1))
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
        x = Xb[:, e - 1].copy()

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
    if exact_rq:
        rq_meas = pb.outputs(x, np.zeros(P))[:, i_rq]
    d = np.zeros(P)
    D_b = pb.D if shared else pb.D[:, None, :]
    n_ref = len(reference) if hasattr(reference, "profiles") else None
    if n_ref is not None and n_ref != P:
        raise ValueError(f"reference batch of {n_ref} profiles for {P} members: one per member")
    ref_all = [np.asarray(v, float) for v in reference.at(np.arange(K) * config.dt)]
    for k in range(K):
        j0 = k * m_sub
        # --- measure and compute the control at t_k (the state just recorded) ------------
        theta_m = quantize(theta_h[:, j0], sens.encoder_resolution)
        if sens.rate is not None:
            rate_m, rate_state = sens.rate.step(rate_state, theta_m)
        else:
            rate_m = rate_h[:, j0].copy()
        ref = tuple(v[k] for v in ref_all)
        u_cmd = _controller(gains, ref, theta_m, rate_m, rq_meas)
        u = np.clip(u_cmd, -config.u_max, config.u_max)
        if n_rand:
            if k % chunk == 0:
                rand = rng.standard_normal((min(chunk, K - k), n_rand, P_rand))
            rr = rand[k % chunk]
            if n_d:
                d = config.disturbance_sigma * rr[0]
        w = u + d
        if friction:
            rest = np.flatnonzero(mode == 0)
            if rest.size:
                check_stick_at_rest(rest, w)
        # --- propagate over the control period in exact substeps ------------------------
        i = 0
        while i < m_sub:
            t0 = (j0 + i) * h
            while imp_i < len(impulses) and impulses[imp_i][0] < t0 + h - 1e-12:
                x += impulses[imp_i][1] * pb.impulse
                if friction:
                    r_now = pb.rate(x)
                    mode[:] = np.where(r_now > 0, 1.0, np.where(r_now < 0, -1.0, 0.0))
                    check_stick_at_rest(np.flatnonzero(mode == 0), w)
                imp_i += 1
            e = i + 1  # the segment runs to the next substep an impulse hits
            while e < m_sub and not (imp_i < len(impulses)
                                     and impulses[imp_i][0] < (j0 + e) * h + h - 1e-12):
                e += 1
            advance(i, e, w, j0)
            i = e
        # --- record the period's substeps -------------------------------------------------
        blk = slice(j0 + 1, j0 + 1 + m_sub)
        r_b = vdb(pb.c_rate, Xb)
        theta_h[:, blk] = vdb(pb.c_theta, Xb)
        rate_h[:, blk] = r_b
        torque_h[:, blk] = u[:, None]
        if friction:
            stuck_h[:, blk] = Mb == 0
        Cx = ((Xb2.reshape(-1, n) @ pb.C.T).reshape(P, m_sub, -1) if shared
              else np.matmul(Xb, pb.C.transpose(0, 2, 1)))
        if frictionless:
            y = Cx + w[:, None, None] * D_b
        else:
            w_tot = np.where(Mb == 0, -vdb(pb.hold, Xb), w[:, None] - Mb * col(c1) - col(c2) * r_b)
            y = Cx + w_tot[:, :, None] * D_b
        np.maximum(peak, np.abs(y).max(axis=1) if m_sub > 1 else np.abs(y[:, 0]), out=peak)
        if y_hist is not None:
            y_hist[blk] = y.transpose(1, 0, 2)
        if exact_rq:
            rq_meas = y[:, -1, i_rq].copy()
        elif run_gauge:
            for i in range(m_sub):
                rq_s = y[:, i, i_rq] + (sens.gauge_noise * rr[n_d + i] if gauge_noise else 0.0)
                if sens.gauge is not None:
                    rq_meas, gauge_state = sens.gauge.step(gauge_state, rq_s)
                else:
                    rq_meas = rq_s
    outs = ({name: y_hist[:, :, i].T.copy() for i, name in enumerate(names)}
            if y_hist is not None else {})
    peaks = {name: peak[:, i] for i, name in enumerate(names)}
    return SimulationHistory(t, theta_h, rate_h, torque_h, outs, x.copy(), stuck_h, events,
                             peaks, h)
