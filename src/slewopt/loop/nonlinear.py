"""The closed-loop experiment on the nonlinear (large-slew) hub-beam plant, with stick-slip.

The plant is the CasADi model of :func:`slewopt.model.symbolic.symbolic_model` in modal
coordinates (``x = (eta, eta')`` on the rigid mode and the flexible modes kept; every mode of the
mesh by default, which is an exact change of variables of the finite-element model), with the
large-slew terms (``hot=True``) or without. The loop around it mirrors
:func:`slewopt.loop.simulate.simulate_loop` step for step: the controller at ``sample_rate``
with a zero-order hold, the encoder quantization, the encoder-derived rate through the digital
rate filter, root-quantity gauge samples (noise, low-pass) at the ``substeps``, saturation, a white
disturbance torque held per period, impulses, and the noise drawn from the same seeded stream in
the same order (so a seed gives the same noise as ``simulate_loop`` does for the same batch).

Plant propagation. While the hub slides, the plant is integrated with CVODES (through CasADi,
tolerances ``rtol``/``atol`` on the modal states), in one of two equivalent forms:

* ``"split"`` (default): over each integration interval the exact response ``x_lin(t)`` of the
  linear modal model to the held torque is known in closed form (a damped oscillator per mode);
  CVODES integrates only the deviation ``z = x - x_lin``, driven by the large-slew terms and the
  viscous friction (Encke's method). ``z`` is small, so the same tolerances give far smaller
  errors (measured: ~1e-11 rad against ~2e-10 rad for ``"direct"`` at ``rtol = 1e-10``).
* ``"direct"``: CVODES integrates the full dynamics.

Bearing (Eq 23). Sliding in direction ``s`` the bearing torque is ``-c1 s - c2 theta'``. With the
hub held, ``theta' = 0`` and ``theta'' = 0``: the large-slew terms ``theta'^2 S eta`` and
``2 a theta' (eta^T S eta')`` vanish with the rate, and the mass term ``s a a^T eta''`` with the
hub acceleration, so the held-hub dynamics of the nonlinear model are *exactly* the linear ones,

    eta'' = P (-Omega^2 eta - 2 Z Omega eta'),  P = I - a a^T / a^T a,
    lambda = -w + a^T (Omega^2 eta + 2 Z Omega eta') / a^T a   (holding torque),

(``a`` the hub row of the mode shapes, ``w`` the applied torque). The stuck phase is therefore
propagated exactly by the matrix exponentials of :class:`slewopt.loop.plant.FrictionPlant`, and
the hub sticks when its rate crosses zero with ``|lambda| <= c1`` and breaks away when
``|lambda|`` reaches ``c1`` (both located on the solution, by safeguarded Newton iterations on
the integrated or exact state). :meth:`NonlinearPlant.held_hub` evaluates the held-hub dynamics
from the nonlinear CasADi model itself, and the plant checks at construction that it agrees with
the linear form. The impulsive projection that sets the rate to zero on sticking is also the same
(``(I + s a a^T)^-1 a`` is parallel to ``a``).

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
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from slewopt.loop.laws import Reference
from slewopt.loop.plant import FrictionPlant
from slewopt.loop.sensors import quantize
from slewopt.loop.simulate import LoopConfig, SimulationError, SimulationHistory, _controller
from slewopt.model.base import Model
from slewopt.model.modal import ModalModel
from slewopt.model.symbolic import SymbolicModel, symbolic_model
from slewopt.problem.spec import HubBeamStructure, LumpedStructure, Problem

__all__ = [
    "METHODS",
    "BearingEvent",
    "NonlinearHistory",
    "NonlinearPlant",
    "nonlinear_plant",
    "run_problem_nonlinear",
    "simulate_loop_nonlinear",
]

METHODS = ("split", "direct")
DEFAULT_NONLINEAR_ELEMENTS = 10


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


def _check_nonnegative(name: str, value: float) -> float:
    if not isinstance(value, int | float | np.floating) or not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} = {value!r}: must be a finite number >= 0")
    return float(value)


@dataclass(frozen=True)
class NonlinearPlant:
    """The nonlinear structure in its bearing, compiled for :func:`simulate_loop_nonlinear`.

    Parameters
    ----------
    symbolic : SymbolicModel
        The CasADi model in modal coordinates (``symbolic_model(model, n_flexible, hot=...)``);
        its parameters, if any, are held at their nominal values.
    c1 : float
        Coulomb (and static) bearing friction [N m] (Eq 23), 0 for none.
    c2 : float
        Viscous bearing friction [N m s/rad].
    method : str
        ``"split"`` (integrate the deviation from the exact linear response) or ``"direct"``.
    rtol, atol : float
        CVODES tolerances (``atol`` on the mass-normalized modal states, SI).
    max_steps : int
        CVODES step limit per integration.

    Attributes
    ----------
    modal : ModalModel
        The linear modal model of the same basis (states, metrics, the stuck phase).
    linear : FrictionPlant
        That model in the same bearing: the exact stuck phase and holding torque.
    """

    symbolic: SymbolicModel
    c1: float = 0.0
    c2: float = 0.0
    method: str = "split"
    rtol: float = 1e-10
    atol: float = 1e-12
    max_steps: int = 1_000_000
    modal: ModalModel = field(init=False, repr=False, compare=False)
    linear: FrictionPlant = field(init=False, repr=False, compare=False)
    _fn: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        sym = self.symbolic
        if not isinstance(sym, SymbolicModel):
            raise ValueError(f"symbolic = {type(sym).__name__}: must be a SymbolicModel")
        if sym.modal is None:
            raise ValueError(
                f"symbolic.coordinates = {sym.coordinates!r}: the nonlinear loop runs in modal "
                "coordinates; build it with symbolic_model(model, model.n_dof - 1, hot=...) for "
                "every mode of the mesh (an exact change of variables) or fewer modes")
        c1 = _check_nonnegative("c1", self.c1)
        c2 = _check_nonnegative("c2", self.c2)
        if self.method not in METHODS:
            raise ValueError(f"method = {self.method!r}: must be one of {', '.join(METHODS)}")
        for name in ("rtol", "atol"):
            v = getattr(self, name)
            if not isinstance(v, int | float | np.floating) or not 0 < v < 1:
                raise ValueError(f"{name} = {v!r}: must be a number in (0, 1)")
        if not (isinstance(self.max_steps, int | np.integer) and self.max_steps >= 1):
            raise ValueError(f"max_steps = {self.max_steps!r}: must be an integer >= 1")
        modal = sym.modal
        omega = np.asarray(modal.omega, float)
        zeta = np.asarray(modal.zeta, float)
        if omega[0] != 0 or np.any(omega[1:] <= 0):
            raise ValueError("the modal model must have one rigid mode first and positive "
                             "flexible frequencies")
        if self.method == "split" and np.any(zeta >= 1):
            raise ValueError(f"method = 'split' needs modal damping ratios < 1 (largest is "
                             f"{float(np.max(zeta)):g}); use method = 'direct'")
        linear = FrictionPlant(modal, c1, c2)
        object.__setattr__(self, "c1", c1)
        object.__setattr__(self, "c2", c2)
        object.__setattr__(self, "modal", modal)
        object.__setattr__(self, "linear", linear)
        fn = _compile(self)
        # FrictionPlant computes these on every access; the loop needs them at every substep
        fn.update(c_theta=linear.c_theta, c_rate=linear.c_rate, hold_row=linear.hold_row,
                  A_stuck=linear.A_stuck, stuck_steps={})
        Phi, outs = modal.Phi, sym.model.outputs
        fn.update(Cq=np.array([o.Cq @ Phi for o in outs]), Cv=np.array([o.Cv @ Phi for o in outs]),
                  Ca=np.array([o.Ca @ Phi for o in outs]), Kd=omega**2, Dd=2 * zeta * omega,
                  aa=float(fn["a"] @ fn["a"]))
        object.__setattr__(self, "_fn", fn)
        self._check_against_symbolic()

    # --- plain properties -----------------------------------------------------------------
    @property
    def hot(self) -> bool:
        """Whether the large-slew terms are on."""
        return self.symbolic.hot

    @property
    def n(self) -> int:
        """State dimension."""
        return self.modal.n_states

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the outputs."""
        return self.symbolic.output_names

    def rest_state(self, angle: float) -> np.ndarray:
        """Modal state at rest, undeformed, with the hub at ``angle``."""
        return self.modal.rest_state(angle)

    def theta(self, x: np.ndarray) -> float:
        """Hub angle of state ``x``."""
        return float(self._fn["c_theta"] @ x)

    def rate(self, x: np.ndarray) -> float:
        """Hub rate of state ``x``."""
        return float(self._fn["c_rate"] @ x)

    def hub_hold_torque(self, x: np.ndarray) -> float:
        """Total hub torque that keeps the hub still at state ``x`` (linear form, exact)."""
        return -float(self._fn["hold_row"] @ x)

    # --- dynamics ---------------------------------------------------------------------------
    def xdot(self, x: np.ndarray, u: float) -> np.ndarray:
        """``x'`` of the nonlinear structure under the total hub torque ``u`` (bearing included).

        The compiled CasADi function the integrator uses (checked against ``symbolic.dynamics``
        when the plant is built).
        """
        return np.asarray(self._fn["xdot"](x, u)).ravel()

    def accelerations(self, x: np.ndarray, u: float | np.ndarray) -> np.ndarray:
        """``eta''`` under the total hub torque ``u`` (numpy; states on the last axis, leading
        axes broadcast against ``u``)."""
        f = self._fn
        k = self.modal.n_modes
        x = np.asarray(x, float)
        eta, etad = x[..., :k], x[..., k:]
        uu = np.asarray(u, float)[..., None]
        acc = f["beta"] * uu - f["Kd"] * eta - f["Dd"] * etad
        if self.hot:
            a = f["a"]
            rate = (etad @ a)[..., None]
            Se = eta @ f["S"].T
            s = np.sum(eta * Se, axis=-1)[..., None]
            hot_rhs = rate**2 * Se - 2 * rate * np.sum(Se * etad, axis=-1)[..., None] * a
            r = acc + hot_rhs
            acc = r - s * (r @ a)[..., None] / (1 + s * f["aa"]) * a
        return acc

    def outputs(self, x: np.ndarray, u: float | np.ndarray) -> np.ndarray:
        """Every output under the total hub torque ``u`` (nonlinear accelerations); states on
        the last axis."""
        f = self._fn
        k = self.modal.n_modes
        x = np.asarray(x, float)
        return (x[..., :k] @ f["Cq"].T + x[..., k:] @ f["Cv"].T
                + self.accelerations(x, u) @ f["Ca"].T)

    def held_hub(self, x: np.ndarray) -> tuple[np.ndarray, float]:
        """Held-hub dynamics from the nonlinear CasADi model: ``(x', u_hold)``.

        ``u_hold`` is the total hub torque that keeps ``theta'' = 0`` at state ``x`` (whose hub
        rate should be zero); the bearing's holding torque under an applied torque ``w`` is
        ``u_hold - w``. Computed from ``symbolic.dynamics`` (affine in the torque), independently
        of the linear form the simulation uses.
        """
        return _held_from_symbolic(self.symbolic, np.asarray(x, float))

    def holding_torque(self, x: np.ndarray, w: float) -> float:
        """Bearing torque that holds the hub still at state ``x`` under applied torque ``w``."""
        return -w - float(self._fn["hold_row"] @ x)

    def stuck_step(self, tau: float) -> np.ndarray:
        """Exact transition matrix of the held hub over ``tau``."""
        cache = self._fn["stuck_steps"]
        if tau not in cache:
            F = self.linear.exact_transition(tau, True).F
            if len(cache) > 64:
                cache.clear()
            cache[tau] = F
        return cache[tau]

    def impulse(self, x: np.ndarray, H: float) -> np.ndarray:
        """State just after an angular impulse ``H`` [N m s] on the hub.

        The generalized momentum jumps by ``beta H``, so the rates jump by
        ``(I + s a a^T)^-1 beta H`` (``s = eta^T S eta``, 0 without the large-slew terms).
        """
        k = self.modal.n_modes
        f = self._fn
        beta, a = f["beta"], f["a"]
        s = float(x[:k] @ f["S"] @ x[:k]) if self.hot else 0.0
        dv = beta - s * a * (a @ beta) / (1.0 + s * (a @ a))
        out = np.array(x, float)
        out[k:] += H * dv
        return out

    # --- propagation ------------------------------------------------------------------------
    def slide(self, x0: np.ndarray, v: float, tau: float, n: int = 1) -> np.ndarray:
        """States at ``tau * i / n``, ``i = 1..n``, sliding with constant input ``v``.

        ``v`` is the applied torque less the Coulomb friction, ``w - s c1``; the viscous friction
        acts inside. Returns shape ``(n, n_states)``.
        """
        integ = self._integrator(n)
        x0 = np.asarray(x0, float)
        try:
            if self.method == "direct":
                X = np.asarray(integ(x0=x0, p=np.array([v, tau]))["xf"])
            else:
                Z = np.asarray(integ(x0=np.zeros(self.n), p=np.concatenate([x0, [v, tau]]))["xf"])
                X = self._free(tau * np.arange(1, n + 1) / n, x0, v) + Z
        except RuntimeError as exc:
            raise SimulationError(f"CVODES failed on the sliding hub over {tau:.3e} s: "
                                  f"{str(exc).splitlines()[-1]}") from exc
        return X.T.reshape(n, self.n)

    def _integrator(self, n: int) -> ca.Function:
        cache = self._fn["integrators"]
        if n not in cache:
            f = self._fn
            grid = [i / n for i in range(1, n + 1)]
            opts = {"reltol": float(self.rtol), "abstol": float(self.atol),
                    "max_num_steps": int(self.max_steps)}
            cache[n] = ca.integrator(f"slide{n}", "cvodes", f["dae"], 0.0, grid, opts)
        return cache[n]

    def _free(self, t: np.ndarray, x0: np.ndarray, v: float) -> np.ndarray:
        """Exact linear response (no bearing) at times ``t`` from ``x0`` under torque ``v``:
        shape ``(n_states, len(t))``."""
        f = self._fn
        return _free_response_np(np.asarray(t, float), x0, v, f["omega"], f["zeta"], f["beta"])

    def _check_against_symbolic(self) -> None:
        """The compiled dynamics and outputs are those of the symbolic model, and the held-hub
        dynamics of the nonlinear model are the linear ones (checked at random states)."""
        sym = self.symbolic
        rng = np.random.default_rng(12345)
        k = self.modal.n_modes
        scale = np.concatenate([[1.0], 1e-2 / np.maximum(1.0, self.modal.omega[1:])])
        for _ in range(3):
            x = np.concatenate([scale, scale * self.modal.omega.clip(1.0)]) * rng.normal(
                size=self.n)
            u = float(rng.normal())
            ref = np.asarray(sym.dynamics(x, u, sym.nominal)).ravel()
            tol = 1e-9 * max(np.max(np.abs(ref)), 1e-300)
            if (np.max(np.abs(self.xdot(x, u) - ref)) > tol
                    or np.max(np.abs(self.accelerations(x, u) - ref[k:])) > tol):
                raise RuntimeError("internal error: the compiled nonlinear dynamics differ from "
                                   "symbolic.dynamics")
            yref = np.asarray(sym.outputs(x, u, sym.nominal)).ravel()
            if np.max(np.abs(self.outputs(x, u) - yref)) > 1e-9 * max(np.max(np.abs(yref)),
                                                                        1e-300):
                raise RuntimeError("internal error: the compiled outputs differ from "
                                   "symbolic.outputs")
            xs = self.linear.stop_rate(x)
            xd, u_hold = self.held_hub(xs)
            lin = self.linear
            if (abs(u_hold - self.hub_hold_torque(xs)) > 1e-9 * (abs(u_hold) + 1e-300)
                    or np.max(np.abs(xd[k:] - (lin.A_stuck @ xs)[k:]))
                    > 1e-9 * np.max(np.abs(xd[k:]))):
                raise RuntimeError("the nonlinear model's held-hub dynamics are not the linear "
                                   "ones (a term survives theta' = 0): the stuck phase would be "
                                   "wrong")


def _held_from_symbolic(sym: SymbolicModel, x: np.ndarray) -> tuple[np.ndarray, float]:
    """``(x', u_hold)`` with the hub held, from ``sym.dynamics`` (affine in ``u``)."""
    modal = sym.modal
    k = modal.n_modes if modal is not None else sym.model.n_dof
    a = modal.Phi.T @ sym.model.slewed if modal is not None else np.asarray(sym.model.slewed)
    f0 = np.asarray(sym.dynamics(x, 0.0, sym.nominal)).ravel()
    f1 = np.asarray(sym.dynamics(x, 1.0, sym.nominal)).ravel()
    g = f1 - f0  # d acc / du, exact since the dynamics are affine in u
    u_hold = -float(a @ f0[k:]) / float(a @ g[k:])
    return f0 + u_hold * g, u_hold


def _free_response_np(t: np.ndarray, x0: np.ndarray, v: float, omega: np.ndarray,
                      zeta: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """Closed-form response of ``eta'' + 2 zeta omega eta' + omega^2 eta = beta v``."""
    k = omega.size
    e0, v0 = np.asarray(x0[:k], float)[:, None], np.asarray(x0[k:], float)[:, None]
    t = t[None, :]
    eta = np.empty((k, t.shape[1]))
    vel = np.empty_like(eta)
    eta[0] = e0[0] + v0[0] * t[0] + 0.5 * beta[0] * v * t[0] ** 2
    vel[0] = v0[0] + beta[0] * v * t[0]
    w = omega[1:, None]
    sg = zeta[1:, None] * w
    wd = w * np.sqrt(1.0 - zeta[1:, None] ** 2)
    es = beta[1:, None] * v / w**2
    d = e0[1:] - es
    E, C, S = np.exp(-sg * t), np.cos(wd * t), np.sin(wd * t)
    eta[1:] = es + E * (d * C + (v0[1:] + sg * d) / wd * S)
    vel[1:] = E * (v0[1:] * C - (sg * v0[1:] + w**2 * d) / wd * S)
    return np.vstack([eta, vel])


def _free_response_ca(t: ca.SX, x0: ca.SX, v: ca.SX, omega: np.ndarray, zeta: np.ndarray,
                      beta: np.ndarray) -> ca.SX:
    """The same closed form as a CasADi expression of ``t``, ``x0`` and ``v``."""
    k = omega.size
    e0, v0 = x0[:k], x0[k:]
    rigid_eta = e0[0] + v0[0] * t + 0.5 * beta[0] * v * t**2
    rigid_vel = v0[0] + beta[0] * v * t
    if k == 1:
        return ca.vertcat(rigid_eta, rigid_vel)
    w = ca.DM(omega[1:])
    sg = ca.DM(zeta[1:] * omega[1:])
    wd = ca.DM(omega[1:] * np.sqrt(1.0 - zeta[1:] ** 2))
    es = ca.DM(beta[1:] / omega[1:] ** 2) * v
    d = e0[1:] - es
    E, C, S = ca.exp(-sg * t), ca.cos(wd * t), ca.sin(wd * t)
    eta = ca.vertcat(rigid_eta, es + E * (d * C + (v0[1:] + sg * d) / wd * S))
    vel = ca.vertcat(rigid_vel, E * (v0[1:] * C - (sg * v0[1:] + w**2 * d) / wd * S))
    return ca.vertcat(eta, vel)


def _compile(plant: NonlinearPlant) -> dict:
    """CasADi functions of the plant: the dynamics (Sherman-Morrison form of the symbolic
    model's ``(I + s a a^T) eta'' = ...``) and the sliding ODE of each method."""
    sym, modal = plant.symbolic, plant.modal
    model = sym.model
    k = modal.n_modes
    omega = np.asarray(modal.omega, float)
    zeta = np.asarray(modal.zeta, float)
    Phi = np.asarray(modal.Phi, float)
    a = Phi.T @ model.slewed
    beta = Phi.T @ model.b
    S = Phi.T @ model.S @ Phi if sym.hot else np.zeros((k, k))
    # the modal model's matrices, as symbolic_model projects them (M = I, K, D diagonal)
    Kd, Dd = omega**2, 2 * zeta * omega
    c2 = plant.c2

    def nonlinear_part(x: ca.SX, u: ca.SX) -> ca.SX:
        """``eta'' - (beta u - Kd eta - Dd eta')``: the large-slew accelerations."""
        eta, etad = x[:k], x[k:]
        if not sym.hot:
            return ca.SX.zeros(k)
        aa = ca.DM(a)
        rate = ca.dot(aa, etad)
        Se = ca.mtimes(ca.DM(S), eta)
        s = ca.dot(eta, Se)
        hot_rhs = rate**2 * Se - 2 * aa * rate * ca.dot(Se, etad)
        r = ca.DM(beta) * u - ca.DM(Kd) * eta - ca.DM(Dd) * etad + hot_rhs
        # (I + s a a^T)^-1 r = r - s a (a^T r) / (1 + s a^T a)
        return hot_rhs - aa * (s * ca.dot(aa, r) / (1 + s * float(a @ a)))

    def linear_acc(x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.DM(beta) * u - ca.DM(Kd) * x[:k] - ca.DM(Dd) * x[k:]

    x = ca.SX.sym("x", 2 * k)
    u = ca.SX.sym("u")
    acc_u = linear_acc(x, u) + nonlinear_part(x, u)
    xdot = ca.Function("xdot", [x, u], [ca.vertcat(x[k:], acc_u)])

    # sliding: total torque v - c2 theta' (v = applied torque less Coulomb friction)
    v = ca.SX.sym("v")
    tau = ca.SX.sym("tau")

    def slide_acc(xx: ca.SX) -> ca.SX:
        ut = v - c2 * ca.dot(ca.DM(a), xx[k:])
        return linear_acc(xx, ut) + nonlinear_part(xx, ut)

    if plant.method == "direct":
        dae = {"x": x, "p": ca.vertcat(v, tau), "ode": tau * ca.vertcat(x[k:], slide_acc(x))}
    else:
        # x = x_lin(t) + z: x_lin the exact linear response to v from x0 over the interval;
        # z' = A z + (what the linear model leaves out: viscous friction and large-slew terms)
        s_time = ca.SX.sym("s")
        z = ca.SX.sym("z", 2 * k)
        x0 = ca.SX.sym("x0", 2 * k)
        X = _free_response_ca(tau * s_time, x0, v, omega, zeta, beta) + z
        ut = v - c2 * ca.dot(ca.DM(a), X[k:])
        rest = ca.DM(beta) * (ut - v) + nonlinear_part(X, ut)
        zdot = ca.vertcat(z[k:], -ca.DM(Kd) * z[:k] - ca.DM(Dd) * z[k:] + rest)
        dae = {"t": s_time, "x": z, "p": ca.vertcat(x0, v, tau), "ode": tau * zdot}
    return {"xdot": xdot, "dae": dae, "integrators": {},
            "omega": omega, "zeta": zeta, "beta": beta, "a": a, "S": S}


def nonlinear_plant(
    source: Problem | HubBeamStructure | LumpedStructure | Model | SymbolicModel,
    *,
    n_elements: int | None = None,
    n_flexible: int | None = None,
    hot: bool | None = None,
    c1: float = 0.0,
    c2: float = 0.0,
    method: str = "split",
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> NonlinearPlant:
    """Build the nonlinear plant of a problem, structure, model or symbolic model.

    Parameters
    ----------
    source : Problem, HubBeamStructure, LumpedStructure, Model or SymbolicModel
        What to simulate. A :class:`SymbolicModel` fixes the mesh, the modes and ``hot``.
    n_elements : int, optional
        Hermite-cubic elements per beam when the source is a problem or a structure
        (default 10).
    n_flexible : int, optional
        Flexible modes kept (default: every mode of the mesh, the finite-element model itself).
    hot : bool, optional
        Large-slew terms on (default ``True`` for hub-beam models, ``False`` otherwise).
    c1, c2 : float
        Bearing friction of Eq 23 [N m], [N m s/rad].
    method, rtol, atol
        Integration, see :class:`NonlinearPlant`.

    Returns
    -------
    NonlinearPlant
    """
    if isinstance(source, SymbolicModel):
        given = {k: v for k, v in (("n_elements", n_elements), ("n_flexible", n_flexible),
                                   ("hot", hot)) if v is not None}
        if given:
            raise ValueError(f"{', '.join(f'{k} = {v!r}' for k, v in given.items())}: a "
                             "SymbolicModel already fixes the mesh, the modes and hot; leave "
                             "them out")
        sym = source
    else:
        if isinstance(source, Model):
            if n_elements is not None:
                raise ValueError(f"n_elements = {n_elements!r}: a Model is already meshed; "
                                 "leave it out")
            model = source
        else:
            from slewopt.model import build_model

            ne = DEFAULT_NONLINEAR_ELEMENTS if n_elements is None else n_elements
            if not isinstance(source, Problem | HubBeamStructure | LumpedStructure):
                raise ValueError(f"source = {type(source).__name__}: must be a Problem, a "
                                 "structure, a Model or a SymbolicModel")
            model = build_model(source, ne)
        nf = model.n_dof - 1 if n_flexible is None else n_flexible
        if not isinstance(nf, int | np.integer) or not 0 <= nf < model.n_dof:
            raise ValueError(f"n_flexible = {n_flexible!r}: must be an integer in "
                             f"[0, {model.n_dof - 1}] for a model with {model.n_dof} coordinates")
        use_hot = (model.S is not None) if hot is None else bool(hot)
        sym = symbolic_model(model, int(nf), parameters=[], hot=use_hot)
    return NonlinearPlant(sym, c1, c2, method, rtol, atol)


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


def _resolve_events(plant: NonlinearPlant, x0: np.ndarray, mode: float, w: float, h: float,
                    max_events: int, t0: float, log: Callable[[float, float], None],
                    n_scan: int = 8) -> tuple[np.ndarray, float, int]:
    """Propagate over ``h`` from ``x0``, locating every bearing phase change (as
    ``simulate_loop`` does, with the integrated sliding phase in place of the exact one).

    The event time is located to ``1e-9 h`` in a sliding phase (the integrator's accuracy
    bounds it anyway) and to ``1e-15 h`` in the exact stuck phase.
    """
    c1 = plant.c1
    x = np.array(x0, float)
    remaining = h
    elapsed = 0.0
    count = 0
    while True:
        stuck = mode == 0
        tol_t = (1e-15 if stuck else 1e-9) * h
        xs = [x, *_phase_states(plant, x, mode, w, remaining, n_scan)]
        gs = [_bearing_guard(plant, xk, mode, w)[0] for xk in xs]
        bad = [i for i in range(1, n_scan + 1) if gs[i] < 0]
        if not bad:
            return xs[-1], mode, count
        i = bad[0]
        base, width = xs[i - 1], remaining / n_scan
        lo, hi = 0.0, width
        g_lo = gs[i - 1]
        if g_lo <= 0 and _bearing_guard(plant, base, mode, w)[1] > 0:
            # on the boundary but leaving it (e.g. just broke away): step off it, then search
            lo = 1e-9 * width
            g_lo = _bearing_guard(plant, _phase_state(plant, base, mode, w, lo), mode, w)[0]
        if g_lo <= 0:  # on the boundary and not leaving it: the event is right here
            tau_loc = lo
            if not stuck and lo == 0.0 and i == 1:
                # a slide that would start the wrong way: the bearing holds the hub
                x = plant.linear.stop_rate(base)
                mode = 0.0
                log(t0 + elapsed, mode)
                count += 1
                if count > max_events:
                    raise SimulationError(
                        f"the bearing changed phase more than {max_events} times in one substep"
                        f" near t = {t0:.6f} s (stick-slip chattering)")
                continue
        else:
            tau_loc = lo + (width - lo) * g_lo / (g_lo - gs[i])
            for _ in range(40):
                xt = _phase_state(plant, base, mode, w, tau_loc)
                gv, dg = _bearing_guard(plant, xt, mode, w)
                if gv > 0:
                    lo = tau_loc
                else:
                    hi = tau_loc
                if abs(gv) <= 1e-15 * (abs(g_lo) + 1e-300) or hi - lo <= tol_t:
                    break
                newton = tau_loc - gv / dg if dg != 0 else 0.5 * (lo + hi)
                new = newton if lo < newton < hi else 0.5 * (lo + hi)
                done = abs(new - tau_loc) <= tol_t
                tau_loc = new
                if done:
                    break
        tau = (i - 1) * width + tau_loc
        xe = _phase_state(plant, base, mode, w, tau_loc)
        if not stuck:
            xe = plant.linear.stop_rate(xe)
        lam = plant.holding_torque(xe, w)
        mode = 0.0 if (not stuck and abs(lam) <= c1) else -math.copysign(1.0, lam)
        x = xe
        remaining -= tau
        elapsed += tau
        log(t0 + elapsed, mode)
        count += 1
        if count > max_events:
            raise SimulationError(
                f"the bearing changed phase more than {max_events} times in one substep near "
                f"t = {t0:.6f} s (stick-slip chattering); refine the substeps or check friction")
        if remaining <= 1e-15 * h:
            return x, mode, count


def _draw_noise(config: LoopConfig, P: int, has_rq: bool) -> tuple[np.ndarray, np.ndarray]:
    """The disturbance ``(K, P)`` and gauge noise ``(K, substeps, P)`` of every member.

    Drawn from the seeded stream in the order ``simulate_loop`` consumes it: per period the
    disturbance (when ``disturbance_sigma > 0``), then one gauge sample per substep (when there
    is a root-quantity output and ``gauge_noise > 0``), each for every member of the batch. The
    generator's normal stream does not depend on how the draws are chunked, so one draw of shape
    ``(K, n_per_period, P)`` gives the numbers ``simulate_loop`` uses for the same seed and batch.
    """
    K, m = config.n_samples, config.substeps
    sens = config.sensors
    n_d = 1 if config.disturbance_sigma > 0 else 0
    n_g = m if (has_rq and sens.gauge_noise > 0) else 0
    dist = np.zeros((K, P))
    gauge = np.zeros((K, m, P))
    if n_d + n_g:
        r = np.random.default_rng(config.seed).standard_normal(
            (K, n_d + n_g, 1 if config.common_noise else P))
        r = np.broadcast_to(r, (K, n_d + n_g, P))
        if n_d:
            dist = config.disturbance_sigma * r[:, 0]
        if n_g:
            gauge = sens.gauge_noise * r[:, n_d:]
    return dist, gauge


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
    dist, gauge_noise = _draw_noise(config, P, has_rq)
    ref_all = [np.asarray(v, float) for v in reference.at(np.arange(K) * config.dt)]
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
        refs = [v if v.ndim == 1 else v[:, p] for v in ref_all]  # batch references
        res = _run_member(plant, refs, gains[p], X0[p], config, dist[:, p],
                          gauge_noise[:, :, p], p, log)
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


def _run_member(plant: NonlinearPlant, ref_all: list[np.ndarray], g: np.ndarray,
                x0: np.ndarray, config: LoopConfig, dist: np.ndarray, gauge_noise: np.ndarray,
                member: int, log: list[BearingEvent]) -> dict:
    """One member of :func:`simulate_loop_nonlinear`: the loop of ``simulate_loop``."""
    c1, c2 = plant.c1, plant.c2
    friction = c1 > 0
    frictionless = c1 == 0 and c2 == 0
    sens = config.sensors
    names = plant.output_names
    has_rq = "root_quantity" in names
    i_rq = names.index("root_quantity") if has_rq else -1
    K, m_sub = config.n_samples, config.substeps
    h = config.dt / m_sub
    n_t = K * m_sub + 1
    # the gauge chain only matters through g3 (simulate_loop skips it when g3 = 0 too; the
    # noise was drawn anyway, so the streams stay those of a run that filters it)
    run_gauge = has_rq and (sens.gauge is not None or sens.gauge_noise > 0) and g[2] != 0
    impulses = sorted(config.impulses)
    st = {
        "x": np.array(x0, float), "mode": 1.0, "j": 0, "events": 0, "imp": 0,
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

    def impulse_due(t_start: float) -> bool:
        return st["imp"] < len(impulses) and impulses[st["imp"]][0] < t_start + h - 1e-12

    rate_state = (sens.rate.initial_state(quantize(np.array([plant.theta(st["x"])]),
                                                   sens.encoder_resolution))
                  if sens.rate is not None else None)
    gauge_state = sens.gauge.initial_state(np.zeros(1)) if sens.gauge is not None else None
    rq_meas = 0.0
    # t = 0
    x_0 = st["x"][None, :]
    mode_0 = np.array([st["mode"]])
    st["theta"][0], st["rate"][0] = plant.theta(st["x"]), plant.rate(st["x"])
    st["stuck"][0] = friction and st["mode"] == 0
    st["y"][0] = plant.outputs(x_0, total_torque(x_0, mode_0, 0.0))[0]
    np.maximum(st["peak"], np.abs(st["y"][0]), out=st["peak"])
    # the root quantity the ideal gauge reads at t = 0 (total torque 0, as simulate_loop)
    rq_now = float(plant.outputs(st["x"], 0.0)[i_rq]) if has_rq else 0.0
    for k in range(K):
        t_k = k * config.dt
        x = st["x"]
        # --- measure and compute the control at t_k -------------------------------------
        theta_m = quantize(np.array([plant.theta(x)]), sens.encoder_resolution)
        if sens.rate is not None:
            rate_m, rate_state = sens.rate.step(rate_state, theta_m)
        else:
            rate_m = np.array([plant.rate(x)])
        if has_rq and sens.gauge is None and sens.gauge_noise == 0:
            rq_meas = rq_now
        ref = tuple(v[k:k + 1] for v in ref_all)
        u_cmd = float(_controller(g[None, :], ref, theta_m, rate_m, np.array([rq_meas]))[0])
        u = min(max(u_cmd, -config.u_max), config.u_max)
        w = u + float(dist[k])
        if friction and st["mode"] == 0:
            check_stick_at_rest(w, t_k)
        # --- propagate over the control period --------------------------------------------
        i = 0
        while i < m_sub:
            t0 = st["j"] * h
            while impulse_due(t0):
                st["x"] = plant.impulse(st["x"], impulses[st["imp"]][1])
                if friction:
                    r_now = plant.rate(st["x"])
                    set_mode(1.0 if r_now > 0 else (-1.0 if r_now < 0 else 0.0), t0)
                    if st["mode"] == 0:
                        check_stick_at_rest(w, t0)
                st["imp"] += 1
            # the substeps up to the next impulse go in one integration
            e = i + 1
            while e < m_sub and not impulse_due(t0 + (e - i) * h):
                e += 1
            mode = st["mode"]
            X = _phase_states(plant, st["x"], mode, w, (e - i) * h, e - i)
            modes = np.full(e - i, mode)
            if friction:
                hit = (np.abs(-w - X @ fn["hold_row"]) > c1 if mode == 0
                       else (X @ fn["c_rate"]) * mode < 0)
                if hit.any():
                    b = int(np.argmax(hit))
                    start = st["x"] if b == 0 else X[b - 1]
                    xe, new_mode, ne = _resolve_events(plant, start, mode, w, h,
                                                       config.max_events, (st["j"] + b) * h,
                                                       note)
                    st["events"] += ne
                    X, modes = X[:b + 1].copy(), modes[:b + 1]
                    X[b], modes[b] = xe, new_mode
            y = record_block(X, modes, w, u)
            st["x"], st["mode"] = X[-1], float(modes[-1])
            if has_rq:
                rq_now = float(y[-1, i_rq])
            if run_gauge:
                for r_i in range(X.shape[0]):
                    rq_s = float(y[r_i, i_rq]) + float(gauge_noise[k, i + r_i])
                    if sens.gauge is not None:
                        out, gauge_state = sens.gauge.step(gauge_state, np.array([rq_s]))
                        rq_meas = float(out[0])
                    else:
                        rq_meas = rq_s
            i += X.shape[0]
    return {"theta": st["theta"], "rate": st["rate"], "torque": st["torque"],
            "stuck": st["stuck"], "y": st["y"], "peak": st["peak"], "x": st["x"],
            "events": st["events"]}


def run_problem_nonlinear(problem: Problem, law: str, gains, *, n_elements: int | None = None,
                          n_flexible: int | None = None, hot: bool = True, ideal: bool = False,
                          alpha: float | None = None, u_max: float | None = None, seed: int = 0,
                          duration: float | None = None, band_fraction: float = 0.02,
                          store_outputs: bool = True, method: str = "split",
                          rtol: float = 1e-10, atol: float = 1e-12):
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
    ref = make_reference(problem, plant.modal, law, config, alpha=alpha, u_max=u_max)
    g = gains.as_array() if isinstance(gains, Gains) else np.atleast_2d(gains)
    m = problem.maneuver
    hist = simulate_loop_nonlinear(plant, ref, g, plant.rest_state(m.start), config,
                                   store_outputs=store_outputs)
    metrics = slew_metrics(hist, plant.modal, m.start, m.final, u_max=config.u_max,
                           band_fraction=band_fraction)
    return ClosedLoopRun(hist, metrics, ref, config, np.atleast_2d(g), plant.modal, law)
