"""The nonlinear (large-slew) hub-beam plant in its bearing, with stick-slip (Eq 23).

The plant is the CasADi model of :func:`slewopt.model.symbolic.symbolic_model` in modal
coordinates (``x = (eta, eta')`` on the rigid mode and the flexible modes kept; every mode of the
mesh by default, which is an exact change of variables of the finite-element model), with the
large-slew terms (``hot=True``) or without. :func:`nonlinear_plant` builds a
:class:`NonlinearPlant` from a problem, a structure, a model or a symbolic model; the closed loop
around it is :func:`slewopt.loop.nonlinear.simulate_loop_nonlinear`.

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
``|lambda|`` reaches ``c1`` (both located on the solution by the loop,
:mod:`slewopt.loop.nonlinear`). :meth:`NonlinearPlant.held_hub` evaluates the held-hub dynamics
from the nonlinear CasADi model itself, and the plant checks at construction that it agrees with
the linear form. The impulsive projection that sets the rate to zero on sticking is also the same
(``(I + s a a^T)^-1 a`` is parallel to ``a``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from slewopt.loop.plant import FrictionPlant
from slewopt.loop.simulate import SimulationError
from slewopt.model.base import Model
from slewopt.model.modal import ModalModel
from slewopt.model.symbolic import SymbolicModel, symbolic_model
from slewopt.problem.spec import HubBeamStructure, LumpedStructure, Problem

__all__ = [
    "METHODS",
    "NonlinearPlant",
    "nonlinear_plant",
]

METHODS = ("split", "direct")
DEFAULT_NONLINEAR_ELEMENTS = 10


def _check_nonnegative(name: str, value: float) -> float:
    if not isinstance(value, int | float | np.floating) or not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} = {value!r}: must be a finite number >= 0")
    return float(value)


@dataclass(frozen=True)
class NonlinearPlant:
    """The nonlinear structure in its bearing, compiled for the nonlinear loop.

    See :func:`slewopt.loop.nonlinear.simulate_loop_nonlinear`.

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
