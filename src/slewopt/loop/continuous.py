"""The exact continuous ideal closed loop: the paper's laws without sampling, sensors or friction.

The law is applied in continuous time,

    u = sat_umax(u_r(t) - [g1 (theta - theta_r) + g2 (theta' - theta_r') + g3 (rq - rq_r)]),

with ``rq = C_rq x + D_rq u`` (the root quantity ``lo S0 - M0`` feeds the torque through), solved
for ``u``: where the command is not saturated ``u = v / (1 + g3 D_rq)`` with ``v`` the command
with ``D_rq u`` left out, and ``u = clip(v / (1 + g3 D_rq), -u_max, u_max)`` in general (for
``1 + g3 D_rq > 0`` the implicit equation ``u = sat(v - g3 D_rq u)`` has exactly that solution; the
law is ill posed otherwise, and refused).

How it is made exact. The plant is linear, and every reference this package builds is, between
its breakpoints, the output of a small autonomous linear system:

* law I (a fixed point), and any reference given only by samples: the samples' linear
  interpolant (which is what :meth:`Reference.at` returns), ``z = (1, tau)``, with a breakpoint at
  every sample where the interpolant bends (none for a constant reference);
* law II: on each smooth piece of the profile (:meth:`Profile.segments`), the torque generator of
  :func:`~slewopt.references.response.segment_generator` and the rigid double integrator
  ``theta_r'' = u_r / I``; ``rq_r = J_b u_r / I``; the rigid states are re-seeded in closed form
  (:meth:`Profile.states`) at every segment boundary, and checked against it at the next one;
* Eq 20 ("exact"): the reference is *rebuilt* exactly, not interpolated from its grid: the design
  model's open-loop response to the profile's torque is carried along as part of the state
  (``x_r' = A_d x_r + B_d u_r``), re-seeded at every segment boundary from the exact
  (augmented matrix exponential) response of
  :func:`~slewopt.references.response.open_loop_response`.
  The design model is passed as ``design``; without it the plant is taken as the design model
  after checking that it reproduces the reference's samples (else a ValueError asks for
  ``design``). Unlike the sampled reference, which is held after its last sample, the rebuilt
  one keeps vibrating freely after its grid ends.

So between breakpoints and saturation switches the closed loop with its reference is an
autonomous affine LTI system ``s' = M s + c``. It is solved piece by piece, restarting at every
reference breakpoint and at every located switch (the saturation boundary
``|v / (1 + g3 D_rq)| = u_max``), so nothing ever steps across a kink. Two engines:

* ``method="expm"`` (default): the exact solution ``expm(M tau)`` of each phase, scanned for the
  boundary at eight points per period of the fastest closed-loop motion (a sign change, or a
  cubic-Hermite bulge across the boundary between two scan points), the crossing then located by
  Brent's method on the exact solution. Exact to rounding; outputs come from the exact solution
  too.
* ``method="dop853"``: ``solve_ivp`` (DOP853, ``rtol = 1e-10``, tiny ``atol``) with terminal
  events on the boundary. Accurate to the integrator's tolerance, and slow for models with fast
  modes (the explicit method resolves every mode kept: of the order of 10^4 steps per second of
  slew per kHz of the highest mode).

The two agree to about 1e-12 on the test problems, and both with an independent brute-force
integration (tests/loop/test_continuous.py). Resolution limit, by design: an excursion past the
limit that begins and ends between two scan points (expm) or inside one integrator step (DOP853)
and is too shallow to show is not seen. The exponential engine finds, e.g., a 0.6 ms excursion
1e-6 deep between scan points 4.6 ms apart, but not one 1e-8 deep (a torque error of 1e-8 of
the limit for some tens of microseconds); DOP853's steps already miss the 1e-6 one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

from slewopt.loop.laws import Gains, Reference
from slewopt.loop.simulate import SimulationError, SimulationHistory
from slewopt.model.modal import ModalModel, hub_rows
from slewopt.references.response import (
    open_loop_response,
    orbit,
    propagate_autonomous,
    segment_generator,
)

__all__ = [
    "DEFAULT_OUTPUT_STEP",
    "METHODS",
    "ContinuousHistory",
    "closed_loop_matrix",
    "simulate_continuous",
]

DEFAULT_OUTPUT_STEP = 1e-3
"""Spacing of the output grid [s] when none is given."""

METHODS = ("expm", "dop853")
"""Engines: exact matrix exponentials with located switches, or solve_ivp's DOP853 with
terminal events."""


@dataclass(frozen=True)
class ContinuousHistory(SimulationHistory):
    """Histories of continuous closed-loop runs (a :class:`SimulationHistory`, so
    :func:`~slewopt.loop.metrics.slew_metrics` applies unchanged).

    ``t`` is the output grid, ``h`` its (mean) spacing, ``stuck`` all False (no friction) and
    ``events`` the number of saturation switches of all members together (located ones, and
    changes of phase at reference breakpoints where the command jumps across the limit; a
    command that rides exactly on the limit, as Eq 20's does when it tracks its own design model
    without error through a bang phase, may add switches at the rounding level, harmless since
    the torque is the same in both phases there). ``torque`` is the applied torque at the
    output times (at a reference breakpoint where the torque jumps, its value just before).

    Attributes
    ----------
    x : ndarray or None, shape (batch, n_t, n_states)
        Modal states at the output times (only when ``store_states``).
    switch_times : tuple of ndarray
        Per member, the times [s] where the torque entered or left saturation.
    breakpoints : ndarray
        Reference breakpoints inside the run where the integration restarted [s].
    """

    x: np.ndarray | None = None
    switch_times: tuple[np.ndarray, ...] = ()
    breakpoints: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass(frozen=True)
class _Piece:
    """One smooth piece of the reference: ``r' = F r``, ``(u_r, theta_r, theta_r', rq_r) = Q r``
    on ``[t0, t1]``, starting from ``r0`` at ``t0``."""

    t0: float
    t1: float
    F: np.ndarray
    r0: np.ndarray
    Q: np.ndarray
    check: Callable[[np.ndarray], None] | None = None  # validates r at t1 (law II)


def _output_rows(model: ModalModel, name: str, fallback: str | None = None
                 ) -> tuple[np.ndarray, float]:
    names = model.output_names
    use = name if name in names else fallback if fallback in names else None
    if use is None:
        return np.zeros(model.n_states), 0.0
    i = model.output_index(use)
    return np.asarray(model.C[i], float), float(model.D[i, 0])


def _sampled_pieces(ref: Reference, horizon: float) -> list[_Piece]:
    """The linear interpolant of the samples, held outside them (as :meth:`Reference.at`)."""
    t = np.asarray(ref.t, float)
    V = np.vstack([np.asarray(v, float) for v in (ref.torque, ref.theta, ref.rate,
                                                   ref.root_quantity)])
    if t.ndim != 1 or V.shape[1] != t.size or t.size == 0:
        raise ValueError(f"reference {ref.name!r}: its t and signals must be 1-D of one length")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        raise ValueError(f"reference {ref.name!r}: t must be strictly increasing")
    hold = np.zeros((1, 1))
    if t.size == 1 or np.all(V == V[:, :1]):
        return [_Piece(0.0, horizon, hold, np.ones(1), V[:, :1].copy())]
    ramp = np.array([[0.0, 0.0], [1.0, 0.0]])  # z = (1, tau)
    slopes = np.diff(V, axis=1) / np.diff(t)
    pieces: list[_Piece] = []
    start = 0.0
    if t[0] > 0:
        pieces.append(_Piece(0.0, min(t[0], horizon), hold, np.ones(1), V[:, :1].copy()))
        start = t[0]
    for k in range(t.size - 1):
        a, b = max(t[k], start), t[k + 1]
        if b <= 0 or a >= horizon:
            continue
        a = max(a, 0.0)
        value = V[:, k] + slopes[:, k] * (a - t[k])
        Q = np.column_stack([value, slopes[:, k]])
        pieces.append(_Piece(a, min(b, horizon), ramp, np.array([1.0, 0.0]), Q))
    if t[-1] < horizon:
        pieces.append(_Piece(max(t[-1], 0.0), horizon, hold, np.ones(1), V[:, -1:].copy()))
    return pieces


def _rigid_pieces(ref: Reference, horizon: float) -> list[_Piece]:
    """Law II: generator of each profile segment plus the rigid integrator."""
    prof = ref.profile
    inertia, jb = float(prof.inertia), float(ref.beam_inertia)
    pieces: list[_Piece] = []

    def seeded(t: float) -> np.ndarray:
        th, w, _ = prof.states(t)
        return np.array([float(th), float(w)])

    def checker(t1: float) -> Callable[[np.ndarray], None]:
        def check(r: np.ndarray) -> None:
            want = seeded(t1)
            scale = abs(prof.angle) * (1.0 + 1.0 / prof.tf)
            if np.max(np.abs(r[:2] - want)) > 1e-7 * scale:
                raise ValueError(
                    f"reference {ref.name!r}: the profile's states at t = {t1:g} s, {want}, do not"
                    f" integrate its torque segments ({r[:2]}); the profile is inconsistent")
        return check

    for seg in prof.segments():
        if seg.t0 >= horizon:
            break
        G, z0, h = segment_generator(seg)
        nz = G.shape[0]
        F = np.zeros((2 + nz, 2 + nz))
        F[0, 1] = 1.0
        F[1, 2:] = h / inertia
        F[2:, 2:] = G
        Q = np.zeros((4, 2 + nz))
        Q[0, 2:] = h
        Q[1, 0] = 1.0
        Q[2, 1] = 1.0
        Q[3, 2:] = jb * h / inertia
        t1 = min(seg.t1, horizon)
        r0 = np.concatenate([seeded(seg.t0), z0])
        pieces.append(_Piece(seg.t0, t1, F, r0, Q, checker(t1)))
    if prof.tf < horizon:
        F = np.array([[0.0, 1.0], [0.0, 0.0]])
        Q = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
        pieces.append(_Piece(prof.tf, horizon, F, seeded(prof.tf), Q))
    return pieces


def _exact_pieces(ref: Reference, design: ModalModel, horizon: float) -> list[_Piece]:
    """Eq 20: the design model's open-loop response, carried along exactly."""
    prof = ref.profile
    A, B = np.asarray(design.A, float), np.asarray(design.B[:, 0], float)
    nd = A.shape[0]
    hub = hub_rows(design)
    rows = [_output_rows(design, "theta", "position"), _output_rows(design, "rate"),
            (hub.rq, hub.d_rq)]
    segs = [s for s in prof.segments() if s.t0 < horizon]
    starts = [s.t0 for s in segs] + ([prof.tf] if prof.tf < horizon else [])
    x_at = open_loop_response(design, prof, times=np.array(starts)).x
    pieces: list[_Piece] = []
    for k, seg in enumerate(segs):
        G, z0, h = segment_generator(seg)
        nz = G.shape[0]
        F = np.zeros((nd + nz, nd + nz))
        F[:nd, :nd] = A
        F[:nd, nd:] = np.outer(B, h)
        F[nd:, nd:] = G
        Q = np.zeros((4, nd + nz))
        Q[0, nd:] = h
        for j, (c, d) in enumerate(rows, start=1):
            Q[j, :nd] = c
            Q[j, nd:] = d * h
        pieces.append(_Piece(seg.t0, min(seg.t1, horizon), F, np.concatenate([x_at[k], z0]), Q))
    if prof.tf < horizon:
        Q = np.zeros((4, nd))
        for j, (c, _) in enumerate(rows, start=1):
            Q[j] = c
        pieces.append(_Piece(prof.tf, horizon, A, x_at[-1].copy(), Q))
    return pieces


def _check_design(ref: Reference, plant: ModalModel) -> None:
    """Refuse to rebuild an Eq 20 reference from the plant unless the plant made it."""
    t = np.asarray(ref.t, float)
    r = open_loop_response(plant, ref.profile, times=t)
    rq = (r.output("root_quantity") if "root_quantity" in plant.output_names
          else np.zeros(t.size))
    th = r.output("theta" if "theta" in plant.output_names else "position")
    for name, mine, theirs in (("theta", th, ref.theta), ("rate", r.output("rate"), ref.rate),
                               ("root_quantity", rq, ref.root_quantity),
                               ("torque", r.u, ref.torque)):
        theirs = np.asarray(theirs, float)
        scale = max(np.max(np.abs(theirs)), 1e-300)
        if np.max(np.abs(mine - theirs)) > 1e-8 * scale:
            raise ValueError(
                f"reference {ref.name!r}: its {name} is not the open-loop response of this plant "
                "to its profile; pass design= the ModalModel it was made with")


def _reference_pieces(ref: Reference, plant: ModalModel, design: ModalModel | None,
                      horizon: float) -> list[_Piece]:
    if ref.profile is not None and ref.name == "II":
        return _rigid_pieces(ref, horizon)
    if ref.profile is not None and ref.name == "exact":
        if design is None:
            _check_design(ref, plant)
            design = plant
        return _exact_pieces(ref, design, horizon)
    return _sampled_pieces(ref, horizon)


def _output_grid(t_eval: float | ArrayLike | None, duration: float) -> tuple[np.ndarray, float]:
    if t_eval is None or np.ndim(t_eval) == 0:
        step = DEFAULT_OUTPUT_STEP if t_eval is None else float(t_eval)
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"t_eval = {t_eval!r}: an output step must be a finite number > 0")
        n = max(1, round(duration / step))
        return np.linspace(0.0, duration, n + 1), duration / n
    t = np.asarray(t_eval, float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"t_eval has shape {t.shape}: give an output step or a 1-D array")
    if np.any(~np.isfinite(t)) or t[0] < 0 or t[-1] > duration or np.any(np.diff(t) <= 0):
        raise ValueError(f"t_eval must be strictly increasing in [0, duration = {duration:g}] s")
    return t, float(np.mean(np.diff(t))) if t.size > 1 else 0.0


@dataclass
class _Member:
    """What one member's run produced."""

    x: np.ndarray
    u: np.ndarray
    x_final: np.ndarray
    switches: list[float]


class _Loop:
    """The closed loop of one gain set on one reference piece, in its three phases."""

    def __init__(self, modal: ModalModel, c_th, c_w, c_rq, d_rq, g: np.ndarray,
                 piece: _Piece, u_max: float) -> None:
        A, B = np.asarray(modal.A, float), np.asarray(modal.B[:, 0], float)
        n, m = A.shape[0], piece.F.shape[0]
        g1, g2, g3 = g
        den = 1.0 + g3 * d_rq
        Q = piece.Q
        kx = -(g1 * c_th + g2 * c_w + g3 * c_rq) / den
        kr = (Q[0] + g1 * Q[1] + g2 * Q[2] + g3 * Q[3]) / den
        self.K = np.concatenate([kx, kr])
        M_sat = np.zeros((n + m, n + m))
        M_sat[:n, :n] = A
        M_sat[n:, n:] = piece.F
        M_lin = M_sat.copy()
        M_lin[:n] += np.outer(B, self.K)
        self.M = {0: M_lin, 1: M_sat, -1: M_sat}
        c = np.zeros(n + m)
        c[:n] = B * u_max if math.isfinite(u_max) else 0.0
        self.c = {0: np.zeros(n + m), 1: c, -1: -c}
        self.u_max = u_max
        self.n = n

    def phase(self, s: np.ndarray) -> int:
        """Saturation phase at state ``s``: 0 linear, +1/-1 at the upper/lower limit; on the
        boundary, the one the flow enters (the flow is the same for both there)."""
        um = self.u_max
        if not math.isfinite(um):
            return 0
        v = float(self.K @ s)
        tol = 1e-9 * um + 64 * np.finfo(float).eps * float(np.abs(self.K) @ np.abs(s))
        if abs(v) < um - tol:
            return 0
        if abs(v) > um + tol:
            return int(math.copysign(1.0, v))
        sig = int(math.copysign(1.0, v))
        ds = self.M[sig] @ s + self.c[sig]
        dv = float(self.K @ ds)
        small = 1e-12 * float(np.abs(self.K) @ np.abs(ds)) + 1e-300
        if abs(dv) > small:
            return sig if sig * dv > 0 else 0
        ddv = float(self.K @ (self.M[sig] @ ds))
        return sig if sig * ddv > 0 else 0

    def torque(self, s: np.ndarray, phase: int) -> np.ndarray:
        """Applied torque at states ``s`` (columns)."""
        if phase:
            return np.full(s.shape[1], phase * self.u_max)
        return np.clip(self.K @ s, -self.u_max, self.u_max)

    def thresholds(self, phase: int, s: np.ndarray) -> list[tuple[float, float]]:
        """``(b, direction)`` of the events that end ``phase`` entered at state ``s``: the
        command ``K s`` crossing ``b`` upwards (+1) or downwards (-1).

        The boundary is ``+-u_max``, moved by a hair (``1e-13 u_max``) past the entry value
        when the phase was entered on the far side of it (within the decision tolerance), so
        that every event function starts strictly on its non-firing side and a crossing can
        always be seen as a sign change.
        """
        um = self.u_max
        if not math.isfinite(um):
            return []
        v0 = float(self.K @ s)
        hair = 1e-13 * um
        if phase == 0:
            return [(um if v0 < um else v0 + hair, 1.0),
                    (-um if v0 > -um else v0 - hair, -1.0)]
        if phase == 1:
            return [(min(um, v0) - hair, -1.0)]
        return [(max(-um, v0) + hair, 1.0)]

    def events(self, phase: int, s: np.ndarray) -> list:
        """Terminal solve_ivp events that end ``phase`` entered at ``s``."""
        out = []
        for b, d in self.thresholds(phase, s):
            def ev(t, y, K=self.K, b=b):
                return K @ y - b
            ev.terminal, ev.direction = True, d
            out.append(ev)
        return out


_SCAN_MAX = 0.01  # s: longest scan step of the exponential engine
_BLOCK = 2048  # scan steps propagated at once


def _advance_dop853(loop: _Loop, phase: int, t: float, s: np.ndarray, t1: float,
                    grid: np.ndarray, rtol: float, atol: float
                    ) -> tuple[float, np.ndarray, bool, np.ndarray]:
    """Integrate one phase from ``t`` towards ``t1`` with DOP853, stopping at the saturation
    boundary. Returns ``(t_end, s_end, hit_boundary, states at the grid times <= t_end)``."""
    M, c = loop.M[phase], loop.c[phase]
    ask = grid if grid.size and grid[-1] == t1 else np.append(grid, t1)
    sol = solve_ivp(lambda _t, y: M @ y + c, (t, t1), s, method="DOP853", rtol=rtol,
                    atol=atol, t_eval=ask, events=loop.events(phase, s))
    if sol.status == -1:
        raise SimulationError(f"solve_ivp (DOP853) failed at t = {t:.9g} s in saturation "
                              f"phase {phase}: {sol.message}")
    ts = np.asarray(sol.t, float)  # a list when no t_eval point was reached
    ys = np.asarray(sol.y, float).reshape(s.size, ts.size)
    k = min(ts.size, grid.size)
    if sol.status == 1:
        te = next(float(e[0]) for e in sol.t_events if len(e))
        se = next(np.array(e[0], float) for e in sol.y_events if len(e))
        return te, se, True, ys[:, :k]
    return t1, ys[:, -1].copy(), False, ys[:, :k]


class _ExpPhase:
    """One phase of one piece for the exponential engine: ``y' = Ma y``, ``y = (s, 1)``."""

    def __init__(self, loop: _Loop, phase: int) -> None:
        M, c = loop.M[phase], loop.c[phase]
        N = M.shape[0]
        Ma = np.zeros((N + 1, N + 1))
        Ma[:N, :N] = M
        Ma[:N, N] = c
        self.Ma = Ma
        rho = float(np.max(np.abs(np.linalg.eigvals(M)))) if N else 0.0
        # eight scan points per period of the fastest closed-loop motion
        self.scan = min(_SCAN_MAX, math.pi / (4.0 * rho)) if rho > 0 else _SCAN_MAX

    def events(self, loop: _Loop, phase: int, s: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows ``e`` with event function ``e . (s, 1)``, their time derivatives, directions."""
        th = loop.thresholds(phase, s)
        ev = np.array([np.append(loop.K, -b) for b, _ in th]).reshape(len(th), self.Ma.shape[0])
        return ev, ev @ self.Ma, np.array([d for _, d in th])


_HERMITE = np.linspace(0.0, 1.0, 9)[1:-1]
_H = np.array([2 * _HERMITE**3 - 3 * _HERMITE**2 + 1, _HERMITE**3 - 2 * _HERMITE**2 + _HERMITE,
               -2 * _HERMITE**3 + 3 * _HERMITE**2, _HERMITE**3 - _HERMITE**2])


def _first_crossing(Ma: np.ndarray, events: tuple[np.ndarray, np.ndarray, np.ndarray],
                    Y: np.ndarray, step: float) -> tuple[int, float] | None:
    """First scan interval of ``Y`` (rows ``step`` apart) where an event fires, and the time
    into it, located to rounding on the exact solution; None if none fires."""
    ev, dev, dirs = events
    if not dirs.size or Y.shape[0] < 2:
        return None
    G = (Y @ ev.T) * dirs  # fires where G goes from < 0 to >= 0
    dG = (Y @ dev.T) * dirs
    g0, g1 = G[:-1], G[1:]
    cross = (g0 < 0) & (g1 >= 0)
    # a double crossing inside one interval: the cubic Hermite interpolant rises above zero
    herm = (_H[0][:, None, None] * g0 + _H[1][:, None, None] * step * dG[:-1]
            + _H[2][:, None, None] * g1 + _H[3][:, None, None] * step * dG[1:])
    graze = (g0 < 0) & (g1 < 0) & np.any(herm >= 0, axis=0)
    for j in np.flatnonzero(np.any(cross | graze, axis=1)):
        best = None
        theta = np.linspace(0.0, step, 17)
        ys = scipy.linalg.expm(Ma[None] * theta[:, None, None]) @ Y[j]
        gs = (ys @ ev.T) * dirs
        for i in range(dirs.size):
            hit = np.flatnonzero((gs[:-1, i] < 0) & (gs[1:, i] >= 0))
            if not hit.size:
                if cross[j, i]:  # on the boundary at the scan point itself (to rounding)
                    best = step if best is None else min(best, step)
                continue
            a, b = theta[hit[0]], theta[hit[0] + 1]
            row, y = ev[i] * dirs[i], Y[j]

            def f(tau: float, row=row, y=y) -> float:
                return float(row @ (scipy.linalg.expm(Ma * tau) @ y))

            fa, fb = f(a), f(b)
            if fa >= 0 or fb <= 0:  # the sign change is a rounding-level one at an end
                root = a if fa >= 0 else b
            else:
                root = scipy.optimize.brentq(f, a, b, xtol=1e-15 * step,
                                             rtol=4 * np.finfo(float).eps, maxiter=200)
            best = root if best is None else min(best, root)
        if best is not None:
            return int(j), float(best)
    return None


def _advance_expm(loop: _Loop, phase: int, t: float, s: np.ndarray, t1: float,
                  grid: np.ndarray, cache: dict) -> tuple[float, np.ndarray, bool, np.ndarray]:
    """Propagate one phase exactly (matrix exponentials) from ``t`` towards ``t1``, stopping
    at the saturation boundary. Same return as :func:`_advance_dop853`."""
    ph = cache.get(phase)
    if ph is None:
        ph = cache[phase] = _ExpPhase(loop, phase)
    N = s.size
    y0 = np.append(s, 1.0)
    total = t1 - t
    nsteps = max(1, math.ceil(total / ph.scan))
    step = total / nsteps
    events = ph.events(loop, phase, s)
    done, y = 0, y0
    te, ye, hit = t1, None, False
    E = scipy.linalg.expm(ph.Ma * step) if events[2].size else None
    while events[2].size and done < nsteps:  # scan for the saturation boundary
        cnt = min(_BLOCK, nsteps - done)
        Y = orbit(E, y, cnt + 1)
        found = _first_crossing(ph.Ma, events, Y, step)
        if found is not None:
            j, tau = found
            te = t + (done + j) * step + tau
            ye = scipy.linalg.expm(ph.Ma * tau) @ Y[j]
            hit = True
            break
        done += cnt
        y = Y[-1]
    if not hit:  # directly, not through the powers (one step: E is that exponential)
        ye = (E if E is not None and nsteps == 1 else scipy.linalg.expm(ph.Ma * total)) @ y0
    sel = grid[grid <= te]
    out = (propagate_autonomous(ph.Ma, y0, sel - t)[:, :N].T if sel.size
           else np.zeros((N, 0)))
    return te, ye[:N].copy(), hit, out


def _run_member(modal: ModalModel, rows: tuple, g: np.ndarray, x0: np.ndarray,
                pieces: list[_Piece], t_out: np.ndarray, u_max: float, method: str,
                rtol: float, atol: float, max_switches: int) -> _Member:
    n = modal.n_states
    xs = np.empty((t_out.size, n))
    us = np.empty(t_out.size)
    switches: list[float] = []
    nxt = 0  # next output index to fill
    x = np.array(x0, float)
    phase_prev: int | None = None
    for piece in pieces:
        loop = _Loop(modal, *rows, g, piece, u_max)
        cache: dict = {}
        s = np.concatenate([x, piece.r0])
        t = piece.t0
        phase = loop.phase(s)
        if phase_prev is not None and phase != phase_prev:
            switches.append(t)  # the reference jumped across the saturation boundary
        while nxt < t_out.size and t_out[nxt] <= t:  # outputs at the start of the run
            xs[nxt] = x
            us[nxt] = loop.torque(s[:, None], phase)[0]
            nxt += 1
        stalls = 0
        hi = np.searchsorted(t_out, piece.t1, side="right")
        while t < piece.t1:
            grid = t_out[nxt:hi]
            if method == "dop853":
                te, se, hit, ys = _advance_dop853(loop, phase, t, s, piece.t1, grid, rtol, atol)
            else:
                te, se, hit, ys = _advance_expm(loop, phase, t, s, piece.t1, grid, cache)
            k = ys.shape[1]
            if k:
                xs[nxt:nxt + k] = ys[:n].T
                us[nxt:nxt + k] = loop.torque(ys, phase)
                nxt += k
            if hit:  # on the saturation boundary: enter or leave saturation
                # (or, at a graze, touch it and stay: the event's direction then keeps it
                # from firing again as the flow moves away)
                new = loop.phase(se)
                stalls = stalls + 1 if te - t <= 1e-12 * max(1.0, abs(t)) else 0
                if stalls > 8:
                    raise SimulationError(f"the torque chatters on the saturation limit near "
                                          f"t = {te:.9g} s (gains {list(g)})")
                if new != phase:
                    switches.append(te)
                    if len(switches) > max_switches:
                        raise SimulationError(f"more than {max_switches} saturation switches "
                                              f"(gains {list(g)}); last near t = {te:.9g} s")
                phase = new
            t, s = te, se
        if piece.check is not None:
            piece.check(s[n:])
        x = s[:n].copy()
        phase_prev = phase
    if nxt != t_out.size:  # pragma: no cover - every output time lies in some piece
        raise SimulationError(f"{t_out.size - nxt} output times were not reached")
    return _Member(xs, us, x, switches)


def simulate_continuous(
    modal: ModalModel,
    reference: Reference,
    gains: Gains | ArrayLike,
    x0: ArrayLike,
    *,
    u_max: float = math.inf,
    duration: float,
    t_eval: float | ArrayLike | None = None,
    design: ModalModel | None = None,
    method: str = "expm",
    rtol: float = 1e-10,
    atol: float = 1e-14,
    max_switches: int = 10_000,
    store_outputs: bool = True,
    store_states: bool = False,
) -> ContinuousHistory:
    """Fly the continuous ideal loop for every row of ``gains`` (no friction, sensors, noise).

    Parameters
    ----------
    modal : ModalModel
        The plant.
    reference : Reference
        The law's reference (I, II or exact; any sampled reference is taken as its linear
        interpolant).
    gains : Gains or array_like
        One :class:`Gains`, ``[g1, g2, g3]``, or an (n, 3) batch (SI), each needing
        ``1 + g3 D_rq > 0``; members are run one after the other (deterministic).
    x0 : array_like
        Initial modal state, shape (n_states,) or (n, n_states).
    u_max : float
        Torque limit [N m], ``> 0`` (``inf`` for none).
    duration : float
        Simulated time [s], ``> 0``.
    t_eval : float or array_like, optional
        Output step [s] (default :data:`DEFAULT_OUTPUT_STEP`) for a uniform grid from 0 to
        ``duration``, or the output times themselves (increasing, in ``[0, duration]``).
    design : ModalModel, optional
        The design model an Eq 20 reference is the open-loop response of (default: the plant,
        checked against the reference's samples).
    method : {"expm", "dop853"}
        Exact matrix exponentials (default), or solve_ivp's DOP853 (see the module notes).
    rtol, atol : float
        Tolerances of the DOP853 integration (``atol`` on the modal states); unused by
        ``"expm"``.
    max_switches : int
        Saturation switches allowed per member before the run is declared chattering.
    store_outputs, store_states : bool
        Keep every output's history, and the modal states.

    Returns
    -------
    ContinuousHistory

    Raises
    ------
    ValueError
        For an ill-posed law (``1 + g3 D_rq <= 0``) or inadmissible arguments.
    SimulationError
        If the integrator fails (its message is included) or the torque chatters.
    """
    if not (isinstance(duration, int | float | np.floating) and math.isfinite(duration)
            and duration > 0):
        raise ValueError(f"duration = {duration!r}: must be a finite number > 0")
    if not u_max > 0:
        raise ValueError(f"u_max = {u_max!r}: must be > 0 (inf for no limit)")
    for name, v in (("rtol", rtol), ("atol", atol)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r}: must be a finite number > 0")
    if method not in METHODS:
        raise ValueError(f"method = {method!r}: must be one of {', '.join(METHODS)}")
    if not (isinstance(max_switches, int) and max_switches >= 0):
        raise ValueError(f"max_switches = {max_switches!r}: must be an integer >= 0")
    g = gains.as_array()[None] if isinstance(gains, Gains) else np.atleast_2d(
        np.asarray(gains, float))
    if g.ndim != 2 or g.shape[1] != 3 or not np.all(np.isfinite(g)):
        raise ValueError(f"gains has shape {g.shape}: need finite rows [g1, g2, g3]")
    n = modal.n_states
    x0 = np.asarray(x0, float)
    if x0.shape == (n,):
        x0 = np.broadcast_to(x0, (g.shape[0], n))
    elif x0.ndim == 2 and x0.shape[1] == n and g.shape[0] in (1, x0.shape[0]):
        g = np.broadcast_to(g, (x0.shape[0], 3))
    else:
        raise ValueError(f"x0 has shape {x0.shape}: need ({n},) or (batch, {n}) with one gain "
                         "row or one per member")
    hub = hub_rows(modal)
    c_th, c_w, c_rq, d_rq = hub.theta, hub.rate, hub.rq, hub.d_rq
    den = 1.0 + g[:, 2] * d_rq
    if np.any(den <= 0):
        i = int(np.argmin(den))
        raise ValueError(f"gains row {i}: g3 = {g[i, 2]!r} gives 1 + g3 D_rq = {den[i]:.6g} <= 0 "
                         f"(D_rq = {d_rq:.6g}): the law's algebraic loop is ill posed; need "
                         f"g3 > {-1.0 / d_rq if d_rq > 0 else -math.inf:.6g}")
    t_out, h = _output_grid(t_eval, float(duration))
    pieces = _reference_pieces(reference, modal, design, float(duration))
    rows = (c_th, c_w, c_rq, d_rq)
    runs = [_run_member(modal, rows, g[p], x0[p], pieces, t_out, float(u_max), method,
                        rtol, atol, max_switches) for p in range(g.shape[0])]
    X = np.stack([r.x for r in runs])
    U = np.stack([r.u for r in runs])
    C, D = np.asarray(modal.C, float), np.asarray(modal.D[:, 0], float)
    Y = X @ C.T + U[..., None] * D
    names = modal.output_names
    outputs = {nm: Y[..., i].copy() for i, nm in enumerate(names)} if store_outputs else {}
    peaks = {nm: np.max(np.abs(Y[..., i]), axis=1) for i, nm in enumerate(names)}
    breaks = np.array([p.t0 for p in pieces[1:]])
    return ContinuousHistory(
        t=t_out, theta=X @ c_th, rate=X @ c_w, torque=U, outputs=outputs,
        x_final=np.stack([r.x_final for r in runs]),
        stuck=np.zeros(U.shape, dtype=bool), events=sum(len(r.switches) for r in runs),
        peaks=peaks, h=h, x=X if store_states else None,
        switch_times=tuple(np.array(r.switches) for r in runs), breakpoints=breaks)


def closed_loop_matrix(modal: ModalModel, gains: Gains | ArrayLike) -> np.ndarray:
    """``A + B K`` of the unsaturated continuous law (its eigenvalues: the ideal loop's poles)."""
    g = gains.as_array() if isinstance(gains, Gains) else np.asarray(gains, float)
    hub = hub_rows(modal)
    d_rq = hub.d_rq
    den = 1.0 + g[2] * d_rq
    if den <= 0:
        raise ValueError(f"g3 = {g[2]!r}: 1 + g3 D_rq = {den:.6g} <= 0, the law is ill posed")
    kx = -(g[0] * hub.theta + g[1] * hub.rate + g[2] * hub.rq) / den
    return np.asarray(modal.A, float) + np.outer(modal.B[:, 0], kx)

