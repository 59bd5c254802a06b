"""The augmented system the transcriptions see (nominal plant, robust models, and the control
itself when rate-limited) and the initial guess from the rigid-body bang-bang maneuver."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from slewopt.ocp.problem import Dynamics, MinTimeOCP

__all__: list[str] = []


# --------------------------------------------------------------------------------------------
# The augmented system the transcriptions see


@dataclass(frozen=True, eq=False)
class LinearSystem:
    F: ca.Function  # (X, w) -> X'
    nx: int
    n_plant: int
    X0: np.ndarray
    Xf: np.ndarray
    lbX: np.ndarray
    ubX: np.ndarray
    w_bound: float
    G: ca.Function | None  # (X, w) -> y / Y
    path_groups: tuple[str, ...]
    A: np.ndarray | None
    B: np.ndarray | None
    rate: bool
    blocks: tuple[tuple[str, slice], ...]
    plants: tuple[Dynamics, ...]
    u_index: int | None  # row of u in X (rate-limited)


def linear_system(ocp: MinTimeOCP) -> LinearSystem:
    plants = (ocp.plant, *(Dynamics.from_model(m) for m in ocp.robust_models))
    n = ocp.n_states
    nplants = len(plants)
    rate = ocp.rate_limit is not None
    nx = n * nplants + (1 if rate else 0)
    X, w = ca.SX.sym("X", nx), ca.SX.sym("w")
    u = X[nx - 1] if rate else w
    parts = [p.function(X[i * n:(i + 1) * n], u) for i, p in enumerate(plants)]
    if rate:
        parts.append(w)
    F = ca.Function("F", [X, w], [ca.vertcat(*parts)])
    X0 = np.concatenate([ocp.x0, *(a for a, _ in ocp.robust_states), [0.0] if rate else []])
    Xf = np.concatenate([ocp.xf, *(b for _, b in ocp.robust_states), [0.0] if rate else []])
    lbX, ubX = np.full(nx, -np.inf), np.full(nx, np.inf)
    if rate:
        lbX[-1], ubX[-1] = -ocp.u_max, ocp.u_max
    rows, groups = [], []
    for name, Y in ocp.path_bounds.items():
        for i, p in enumerate(plants):
            j = p.output_names.index(name)
            rows.append(p.outputs(X[i * n:(i + 1) * n], u)[j] / Y)
            groups.append(f"path bound {name}" + (f" (robust model {i})" if i else ""))
    G = ca.Function("G", [X, w], [ca.vertcat(*rows)]) if rows else None
    A = B = None
    if all(p.is_linear for p in plants):
        A, B = np.zeros((nx, nx)), np.zeros((nx, 1))
        for i, p in enumerate(plants):
            s = slice(i * n, (i + 1) * n)
            A[s, s] = p.A
            if rate:
                A[s, nx - 1] = p.B[:, 0]
            else:
                B[s, 0] = p.B[:, 0]
        if rate:
            B[-1, 0] = 1.0
    blocks = [("plant", slice(0, n))]
    blocks += [(f"robust model {i}", slice(i * n, (i + 1) * n)) for i in range(1, nplants)]
    if rate:
        blocks.append(("u", slice(nx - 1, nx)))
    return LinearSystem(F, nx, n, X0, Xf, lbX, ubX, ocp.rate_limit if rate else ocp.u_max, G,
                   tuple(groups), A, B, rate, tuple(blocks), plants, nx - 1 if rate else None)


# --------------------------------------------------------------------------------------------
# Initial guess: the rigid-body bang-bang maneuver


def _rigid_profile(ocp: MinTimeOCP) -> tuple[float, Callable[[np.ndarray, float], np.ndarray]]:
    """Rigid-body guess: its time and the control ``u(t, T)`` (bang-bang, ramped when rate-
    limited). Falls back to ``tf`` = 1 (clipped) and ``u = 0`` without a rigid coordinate."""
    umax, r = ocp.u_max, ocp.rate_limit
    best, sign = None, 1.0
    models = [ocp.plant, *(Dynamics.from_model(m) for m in ocp.robust_models)]
    bcs = [(ocp.x0, ocp.xf), *ocp.robust_states]
    for dyn, (a, b) in zip(models, bcs, strict=True):
        rc = dyn.rigid_coordinate(a, b)
        if rc is None:
            continue
        beta, dc, _, _, _ = rc
        if dc == 0:
            continue
        T = 2.0 * math.sqrt(abs(dc) / (abs(beta) * umax))
        s = math.copysign(1.0, dc * beta)
        if r is not None:
            T = _ramped_time(abs(dc), abs(beta) * umax, abs(beta) * r)
        if best is None or T > best:
            best, sign = T, s

    def profile(t: np.ndarray, T: float) -> np.ndarray:
        t = np.asarray(t, float)
        if r is None:
            return sign * umax * np.where(t < 0.5 * T, 1.0, -1.0)
        tr = umax / r
        half = np.minimum(t, 0.5 * T - t) / tr
        up = np.clip(np.where(t <= 0.5 * T, half, -np.minimum(t - 0.5 * T, T - t) / tr), -1, 1)
        return sign * umax * up

    if best is None:
        return 1.0, lambda t, T: np.zeros_like(np.asarray(t, float))
    return best, profile


def _ramped_time(dc: float, amax: float, jmax: float) -> float:
    """Time of the ramped bang-bang rigid maneuver (the guess profile) covering ``dc``."""
    from scipy.optimize import brentq

    tr = amax / jmax

    def reach(T: float) -> float:
        t = np.linspace(0.0, T, 2001)
        half = np.minimum(t, 0.5 * T - t) / tr
        a = amax * np.clip(np.where(t <= 0.5 * T, half, -np.minimum(t - 0.5 * T, T - t) / tr),
                           -1, 1)
        # c(T) = int (T - t) a dt
        g = (T - t) * a
        return float(np.sum(0.5 * (g[1:] + g[:-1]) * np.diff(t))) - dc

    lo = 2.0 * math.sqrt(dc / amax)
    hi = lo + 4.0 * tr + 1e-9
    while reach(hi) < 0:
        hi *= 2.0
    return brentq(reach, lo, hi, xtol=1e-10 * hi)


def omega_max(system: LinearSystem) -> float:
    if system.A is not None:
        A = system.A
    else:
        X, w = ca.SX.sym("X", system.nx), ca.SX.sym("w")
        A = np.array(ca.Function("J", [X, w], [ca.jacobian(system.F(X, w), X)])(system.X0, 0.0))
    ev = np.linalg.eigvals(A)
    return float(np.max(np.abs(ev))) if ev.size else 0.0


def _simulate(system: LinearSystem, w_of_t: Callable[[np.ndarray], np.ndarray], T: float,
              n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """RK4 with the control held at each step's midpoint value: times and states (n+1, nx)."""
    X, w, h = ca.SX.sym("X", system.nx), ca.SX.sym("w"), ca.SX.sym("h")
    k1 = system.F(X, w)
    k2 = system.F(X + 0.5 * h * k1, w)
    k3 = system.F(X + 0.5 * h * k2, w)
    k4 = system.F(X + h * k3, w)
    step = ca.Function("rk4", [X, w, h], [X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    t = np.linspace(0.0, T, n_steps + 1)
    wm = w_of_t(0.5 * (t[1:] + t[:-1]))
    acc = step.mapaccum(n_steps)
    Xs = np.array(acc(system.X0, wm[None, :], T / n_steps), dtype=float)
    return t, np.column_stack([system.X0, Xs]).T


def initial_guess(
    ocp: MinTimeOCP, system: LinearSystem, tf_guess: float | None
) -> tuple[float, Callable[[np.ndarray], np.ndarray], Callable[[np.ndarray], np.ndarray]]:
    """``(tf, X(tau) -> (nx, len), w(tau) -> (len,))`` from the rigid bang-bang maneuver: the
    plant simulated under it, plus a smooth correction so that the terminal state is met."""
    T, profile = _rigid_profile(ocp)
    if tf_guess is not None:
        T = float(tf_guess)
    T = min(max(T, ocp.tf_min), ocp.tf_max if math.isfinite(ocp.tf_max) else T)
    T = max(T, ocp.tf_min)
    if system.rate:
        r = float(ocp.rate_limit or math.inf)

        def w_of_t(t: np.ndarray) -> np.ndarray:
            dt = 1e-6 * T
            return np.clip((profile(t + dt, T) - profile(t - dt, T)) / (2 * dt), -r, r)
    else:
        def w_of_t(t: np.ndarray) -> np.ndarray:
            return profile(t, T)

    n_steps = int(max(400, math.ceil(omega_max(system) * T / 0.05)))
    n_steps = min(n_steps, 20000)
    ts, Xs = _simulate(system, w_of_t, T, n_steps)
    miss = system.Xf - Xs[-1]
    tau_s = ts / T
    if not np.all(np.isfinite(Xs)):
        Xs = np.outer(1 - tau_s, system.X0) + np.outer(tau_s, system.Xf)
        miss = np.zeros(system.nx)

    def X_of_tau(tau: np.ndarray) -> np.ndarray:
        tau = np.asarray(tau, float)
        base = np.array([np.interp(tau, tau_s, Xs[:, i]) for i in range(system.nx)])
        blend = 3 * tau**2 - 2 * tau**3
        return base + miss[:, None] * blend[None, :]

    def w_of_tau(tau: np.ndarray) -> np.ndarray:
        return w_of_t(np.asarray(tau, float) * T)

    return T, X_of_tau, w_of_tau
