"""The closed-loop experiment on the nonlinear (large-slew) hub-beam plant, with stick-slip.

The plant is :class:`NonlinearPlant` (built by :func:`nonlinear_plant`; both live in
:mod:`slewopt.loop.nonlinear_plant`, which describes the model, its propagation and the exact
held-hub phase, and are re-exported here): the CasADi model of
:func:`slewopt.model.symbolic.symbolic_model` in modal coordinates, with the large-slew terms
(``hot=True``) or without. The digital side of the loop is the one
:func:`slewopt.loop.simulate.simulate_loop` uses,
:class:`~slewopt.loop.controller.SampledController`: the controller at ``sample_rate`` with a
zero-order hold, the encoder quantization, the encoder-derived rate through the digital rate
filter, root-quantity gauge samples (noise, low-pass) at the ``substeps``, saturation, a white
disturbance torque held per period, the noise drawn from the same seeded stream in the same
order (so a seed gives the same noise as ``simulate_loop`` does for the same batch), and the
same :class:`~slewopt.loop.controller.ImpulseSchedule`; only the propagation between samples
differs.

Bearing events. The hub sticks when its rate crosses zero with ``|lambda| <= c1`` (``lambda``
the bearing's holding torque, :meth:`NonlinearPlant.holding_torque`) and breaks away when
``|lambda|`` reaches ``c1``; both are located on the solution, by safeguarded Newton iterations
on the integrated or exact state.

Outputs and metrics. The outputs are the model's own, ``y = Cq q + Cv q' + Ca q''`` with the
accelerations of the nonlinear model (those of :attr:`SymbolicModel.outputs`); the root quantity
fed to the gauges is that output. The histories' ``x_final`` is the modal state of
:attr:`NonlinearPlant.modal`, the linear modal model of the same basis, so
:func:`slewopt.loop.metrics.slew_metrics` applies with ``modal=plant.modal``; its residual energy
is the linear (quadratic) vibration energy, to which the large-slew kinetic term
``1/2 theta'^2 eta^T S eta`` adds nothing once the hub is at rest.

Resolution limits are those of ``simulate_loop``: phase changes are detected at the substep ends
(and at ``n_scan`` points inside a substep while events are being located).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from slewopt.loop.controller import ImpulseSchedule, SampledController
from slewopt.loop.events import resolve_phase_changes
from slewopt.loop.laws import Reference
from slewopt.loop.nonlinear_plant import METHODS, NonlinearPlant, nonlinear_plant
from slewopt.loop.simulate import LoopConfig, SimulationHistory
from slewopt.problem.spec import Problem

__all__ = [
    "METHODS",
    "BearingEvent",
    "NonlinearHistory",
    "NonlinearPlant",
    "nonlinear_plant",
    "run_problem_nonlinear",
    "simulate_loop_nonlinear",
]


@dataclass(frozen=True)
class BearingEvent:
    """One phase change of the bearing.

    Attributes
    ----------
    member : int
        Batch member.
    time : float
        When it happened [s].
    mode : float
        The new phase: ``0`` stuck, ``+1`` / ``-1`` sliding in that direction.
    """

    member: int
    time: float
    mode: float


@dataclass(frozen=True)
class NonlinearHistory(SimulationHistory):
    """A :class:`SimulationHistory` of the nonlinear loop, with its bearing log.

    Attributes
    ----------
    bearing_events : tuple of BearingEvent
        Every bearing phase change, in time order per member (including the break-aways decided
        at a control sample, which ``events`` does not count, as in ``simulate_loop``).
    """

    bearing_events: tuple[BearingEvent, ...] = ()

    def event_times(self, member: int = 0, mode: float | None = None) -> np.ndarray:
        """Times [s] of ``member``'s phase changes (only those into ``mode`` if given)."""
        return np.array([e.time for e in self.bearing_events
                         if e.member == member and (mode is None or e.mode == mode)])


def _bearing_guard(plant: NonlinearPlant, x: np.ndarray, mode: float, w: float
                   ) -> tuple[float, float]:
    """Guard of the current phase and its time derivative: the hub rate in the sliding
    direction, or the bearing's reserve ``c1 - |lambda|`` while stuck."""
    f = plant._fn
    if mode == 0:
        lam = -w - float(f["hold_row"] @ x)
        dlam = -float(f["hold_row"] @ (f["A_stuck"] @ x))
        return plant.c1 - abs(lam), -math.copysign(1.0, lam) * dlam
    rate = plant.rate(x)
    acc = plant.accelerations(x, w - mode * plant.c1 - plant.c2 * rate)
    return rate * mode, float(f["a"] @ acc) * mode


def _phase_states(plant: NonlinearPlant, x0: np.ndarray, mode: float, w: float, tau: float,
                  n: int) -> np.ndarray:
    """States at ``tau i / n`` (``i = 1..n``) in one bearing phase, shape ``(n, n_states)``."""
    if mode == 0:
        F = plant.stuck_step(tau / n)
        out = np.empty((n, plant.n))
        x = np.asarray(x0, float)
        for i in range(n):
            x = F @ x
            out[i] = x
        return out
    return plant.slide(x0, w - mode * plant.c1, tau, n)


def _phase_state(plant: NonlinearPlant, x0: np.ndarray, mode: float, w: float,
                 tau: float) -> np.ndarray:
    if tau == 0:
        return np.array(x0, float)
    if mode == 0:
        return plant.linear.exact_state(x0, 0.0, tau, True)
    return plant.slide(x0, w - mode * plant.c1, tau, 1)[0]


def resolve_events(plant: NonlinearPlant, x0: np.ndarray, mode: float, w: float, h: float,
                    max_events: int, t0: float, log: Callable[[float, float], None],
                    n_scan: int = 8) -> tuple[np.ndarray, float, int]:
    """Propagate over ``h`` from ``x0``, locating every bearing phase change: the algorithm of
    :func:`~slewopt.loop.simulate.resolve_phase_changes`, with the integrated sliding phase in
    place of the exact one.

    The event time is located to ``1e-9 h`` in a sliding phase (the integrator's accuracy
    bounds it anyway) and to ``1e-15 h`` in the exact stuck phase.
    """
    return resolve_phase_changes(
        x0, mode, w, h, c1=plant.c1, max_events=max_events, t0=t0,
        scan=lambda x, m, span: list(_phase_states(plant, x, m, w, span, n_scan)),
        state_at=lambda base, m, tau: _phase_state(plant, base, m, w, tau),
        guard=lambda x, m: _bearing_guard(plant, x, m, w),
        stop_rate=plant.linear.stop_rate, holding_torque=lambda xe: plant.holding_torque(xe, w),
        slide_tol=1e-9, stop_on_small_step=True, log=log, n_scan=n_scan)


def simulate_loop_nonlinear(
    plant: NonlinearPlant,
    reference: Reference,
    gains: np.ndarray,
    x0: np.ndarray,
    config: LoopConfig,
    *,
    store_outputs: bool = True,
) -> NonlinearHistory:
    """Run the sampled-data loop on the nonlinear plant for every row of ``gains``.

    Parameters
    ----------
    plant : NonlinearPlant
        Structure and bearing (see :func:`nonlinear_plant`).
    reference : Reference
        Reference of the law (I, II or exact), or a batch of references whose ``at`` returns
        one column per member.
    gains : ndarray
        ``[g1, g2, g3]`` per member, shape (batch, 3) or (3,) (SI).
    x0 : ndarray
        Initial modal state of ``plant.modal``, shape (n_states,) or (batch, n_states).
    config : LoopConfig
        Digital loop, sensors, disturbances, duration (as for ``simulate_loop``).
    store_outputs : bool
        Keep every output's history.

    Returns
    -------
    NonlinearHistory
        Histories as ``simulate_loop`` returns them (``x_final`` the modal states of
        ``plant.modal``), with the bearing's event log. Members run one after the other.
    """
    if not isinstance(plant, NonlinearPlant):
        raise ValueError(f"plant = {type(plant).__name__}: must be a NonlinearPlant (see "
                         "nonlinear_plant)")
    if not isinstance(config, LoopConfig):
        raise ValueError(f"config = {type(config).__name__}: must be a LoopConfig")
    gains = np.atleast_2d(np.asarray(gains, float))
    if gains.ndim != 2 or gains.shape[1] != 3:
        raise ValueError(f"gains has shape {np.shape(gains)}: must be (3,) or (batch, 3)")
    P = gains.shape[0]
    n = plant.n
    x0 = np.asarray(x0, float)
    if x0.shape not in ((n,), (P, n)):
        raise ValueError(f"x0 has shape {x0.shape}: must be ({n},) or ({P}, {n}) for this "
                         "plant and batch")
    X0 = np.broadcast_to(x0, (P, n))
    names = plant.output_names
    has_rq = "root_quantity" in names
    K, m_sub = config.n_samples, config.substeps
    h = config.dt / m_sub
    n_t = K * m_sub + 1
    i_rq = names.index("root_quantity") if has_rq else -1
    theta_h = np.empty((P, n_t))
    rate_h = np.empty((P, n_t))
    torque_h = np.zeros((P, n_t))
    stuck_h = np.zeros((P, n_t), dtype=bool)
    y_h = np.empty((P, n_t, len(names))) if store_outputs else None
    peak = np.zeros((P, len(names)))
    x_final = np.empty((P, n))
    log: list[BearingEvent] = []
    events = 0
    for p in range(P):
        # the digital side of simulate_loop, on member p's column of the batch's streams
        rq0 = np.array([plant.outputs(X0[p], 0.0)[i_rq]]) if has_rq else None
        ctrl = SampledController(config, gains[p:p + 1], reference,
                                 np.array([plant.theta(X0[p])]), rq0, batch=P, member=p)
        res = _run_member(plant, ctrl, X0[p], config, p, log)
        theta_h[p], rate_h[p], torque_h[p], stuck_h[p] = res["theta"], res["rate"], res[
            "torque"], res["stuck"]
        if y_h is not None:
            y_h[p] = res["y"]
        peak[p] = res["peak"]
        x_final[p] = res["x"]
        events += res["events"]
    outs = {name: y_h[:, :, i].copy() for i, name in enumerate(names)} if y_h is not None else {}
    peaks = {name: peak[:, i] for i, name in enumerate(names)}
    return NonlinearHistory(np.arange(n_t) * h, theta_h, rate_h, torque_h, outs, x_final,
                            stuck_h, events, peaks, h, tuple(log))


def _run_member(plant: NonlinearPlant, ctrl: SampledController, x0: np.ndarray,
                config: LoopConfig, member: int, log: list[BearingEvent]) -> dict:
    """One member of :func:`simulate_loop_nonlinear`: ``ctrl`` computes the torque at each
    sample, the plant is integrated in between (the linear plant's loop is
    :func:`~slewopt.loop.simulate.simulate_loop`)."""
    c1, c2 = plant.c1, plant.c2
    friction = c1 > 0
    frictionless = c1 == 0 and c2 == 0
    names = plant.output_names
    has_rq = "root_quantity" in names
    i_rq = names.index("root_quantity") if has_rq else -1
    K, m_sub = config.n_samples, config.substeps
    h = config.dt / m_sub
    n_t = K * m_sub + 1
    schedule = ImpulseSchedule(config.impulses, h)
    st = {
        "x": np.array(x0, float), "mode": 1.0, "j": 0, "events": 0,
        "theta": np.empty(n_t), "rate": np.empty(n_t), "torque": np.zeros(n_t),
        "stuck": np.zeros(n_t, dtype=bool), "y": np.empty((n_t, len(names))),
        "peak": np.zeros(len(names)),
    }
    if friction:
        r0 = plant.rate(st["x"])
        st["mode"] = 1.0 if r0 > 0 else (-1.0 if r0 < 0 else 0.0)

    def note(t: float, new_mode: float) -> None:
        log.append(BearingEvent(member, float(t), float(new_mode)))

    def set_mode(new_mode: float, t: float) -> None:
        if new_mode != st["mode"]:
            note(t, new_mode)
        st["mode"] = new_mode

    fn = plant._fn

    def total_torque(X: np.ndarray, modes: np.ndarray, w: float) -> np.ndarray:
        """Control + disturbance + bearing torque on the hub at states ``X`` in ``modes``."""
        if frictionless:
            return np.full(X.shape[0], w)
        return np.where(modes == 0, -(X @ fn["hold_row"]),
                        w - modes * c1 - c2 * (X @ fn["c_rate"]))

    def record_block(X: np.ndarray, modes: np.ndarray, w: float, u: float) -> np.ndarray:
        """Store the substeps ending at states ``X`` (rows); returns their outputs."""
        j0, n_b = st["j"] + 1, X.shape[0]
        blk = slice(j0, j0 + n_b)
        st["theta"][blk] = X @ fn["c_theta"]
        st["rate"][blk] = X @ fn["c_rate"]
        st["torque"][blk] = u
        st["stuck"][blk] = friction & (modes == 0)
        y = plant.outputs(X, total_torque(X, modes, w))
        np.maximum(st["peak"], np.abs(y).max(axis=0), out=st["peak"])
        st["y"][blk] = y
        st["j"] += n_b
        return y

    def check_stick_at_rest(w: float, t: float) -> None:
        """Zero hub rate: stick if the bearing can hold the hub, else start sliding."""
        lam = plant.holding_torque(st["x"], w)
        set_mode(0.0 if abs(lam) <= c1 else -math.copysign(1.0, lam), t)

    # t = 0
    x_0 = st["x"][None, :]
    mode_0 = np.array([st["mode"]])
    st["theta"][0], st["rate"][0] = plant.theta(st["x"]), plant.rate(st["x"])
    st["stuck"][0] = friction and st["mode"] == 0
    st["y"][0] = plant.outputs(x_0, total_torque(x_0, mode_0, 0.0))[0]
    np.maximum(st["peak"], np.abs(st["y"][0]), out=st["peak"])
    for k in range(K):
        t_k = k * config.dt
        x = st["x"]
        # --- measure and compute the control at t_k -------------------------------------
        u_k, w_k = ctrl.command(k, np.array([plant.theta(x)]), np.array([plant.rate(x)]))
        u, w = float(u_k[0]), float(w_k[0])
        if friction and st["mode"] == 0:
            check_stick_at_rest(w, t_k)
        # --- propagate over the control period --------------------------------------------
        i = 0
        rq_rows = []
        while i < m_sub:
            t0 = st["j"] * h
            for magnitude in schedule.pop_due(t0):
                st["x"] = plant.impulse(st["x"], magnitude)
                if friction:
                    r_now = plant.rate(st["x"])
                    set_mode(1.0 if r_now > 0 else (-1.0 if r_now < 0 else 0.0), t0)
                    if st["mode"] == 0:
                        check_stick_at_rest(w, t0)
            # the substeps up to the next impulse go in one integration
            e = schedule.segment_end(k * m_sub, i, m_sub)
            mode = st["mode"]
            X = _phase_states(plant, st["x"], mode, w, (e - i) * h, e - i)
            modes = np.full(e - i, mode)
            if friction:
                hit = (np.abs(-w - X @ fn["hold_row"]) > c1 if mode == 0
                       else (X @ fn["c_rate"]) * mode < 0)
                if hit.any():
                    b = int(np.argmax(hit))
                    start = st["x"] if b == 0 else X[b - 1]
                    xe, new_mode, ne = resolve_events(plant, start, mode, w, h,
                                                       config.max_events, (st["j"] + b) * h,
                                                       note)
                    st["events"] += ne
                    X, modes = X[:b + 1].copy(), modes[:b + 1]
                    X[b], modes[b] = xe, new_mode
            y = record_block(X, modes, w, u)
            st["x"], st["mode"] = X[-1], float(modes[-1])
            if has_rq:
                rq_rows.append(y[:, i_rq])
            i += X.shape[0]
        if has_rq:  # the gauge chain reads the period's substeps
            ctrl.read_gauges(np.concatenate(rq_rows)[None, :])
    return {"theta": st["theta"], "rate": st["rate"], "torque": st["torque"],
            "stuck": st["stuck"], "y": st["y"], "peak": st["peak"], "x": st["x"],
            "events": st["events"]}


def run_problem_nonlinear(problem: Problem, law: str, gains, *, n_elements: int | None = None,
                          n_flexible: int | None = None, hot: bool = True, ideal: bool = False,
                          alpha: float | None = None, u_max: float | None = None, seed: int = 0,
                          duration: float | None = None, band_fraction: float = 0.02,
                          store_outputs: bool = True, method: str = "split",
                          rtol: float = 1e-10, atol: float = 1e-12, profile=None,
                          flexible=None):
    """Fly the problem's slew on the nonlinear plant (``run_problem`` on the large-slew model).

    Parameters
    ----------
    problem : Problem
        The problem (its plant structure, e.g. from :func:`slewopt.loop.experiment.plant_problem`).
    law : str
        ``"I"``, ``"II"`` or ``"exact"``.
    gains : Gains or ndarray
        One :class:`slewopt.loop.laws.Gains`, or a (batch, 3) array already checked.
    n_elements : int, optional
        Elements per beam (default 10).
    n_flexible : int, optional
        Flexible modes kept (default: all of the mesh).
    hot : bool
        Large-slew terms on.
    ideal, alpha, u_max, seed, duration, band_fraction, store_outputs
        As for :func:`slewopt.loop.experiment.run_problem`.
    method, rtol, atol
        Integration, see :class:`NonlinearPlant`.
    profile, flexible : Profile, optional
        Another reference than the torque-shaped one, see
        :func:`slewopt.loop.experiment.make_reference`.

    Returns
    -------
    ClosedLoopRun
        Its ``modal`` is the plant's linear modal model (for metrics and plots), its history a
        :class:`NonlinearHistory`.
    """
    from slewopt.loop.experiment import ClosedLoopRun, loop_config, make_reference
    from slewopt.loop.laws import Gains
    from slewopt.loop.metrics import slew_metrics

    config = loop_config(problem, ideal=ideal, u_max=u_max, seed=seed, duration=duration)
    e = problem.experiment
    plant = nonlinear_plant(problem, n_elements=n_elements, n_flexible=n_flexible, hot=hot,
                            c1=0.0 if ideal else e.friction_coulomb,
                            c2=0.0 if ideal else e.friction_viscous,
                            method=method, rtol=rtol, atol=atol)
    ref = make_reference(problem, plant.modal, law, config, alpha=alpha,
                         u_max=u_max if profile is None and flexible is None else None,
                         profile=profile, flexible=flexible)
    g = gains.as_array() if isinstance(gains, Gains) else np.atleast_2d(gains)
    m = problem.maneuver
    hist = simulate_loop_nonlinear(plant, ref, g, plant.rest_state(m.start), config,
                                   store_outputs=store_outputs)
    metrics = slew_metrics(hist, plant.modal, m.start, m.final, u_max=config.u_max,
                           band_fraction=band_fraction)
    return ClosedLoopRun(hist, metrics, ref, config, np.atleast_2d(g), plant.modal, law)
