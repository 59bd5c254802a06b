"""Minimum-time three-axis reorientation of a rigid body (Euler's equations, quaternion
kinematics, per-axis torque bounds), rest to rest.

The pipeline, for each of several starting guesses:

1. **Collocation.** Radau IIA (three points per interval, order 5 for smooth arcs) on a uniform
   mesh of the scaled time ``tau = t / tf``, free ``tf``, the torque constant on each interval
   and bounded per axis. The state is ``x = (beta, w)``: the Euler parameters (unit quaternion,
   scalar first, Hamilton product, the convention of :mod:`slewopt.attitude.kinematics`) and the
   body rates. The unit norm is kept **by the kinematics**: it is an invariant of
   ``beta' = beta (x) (0, w) / 2``, and the collocated kinematics carry the restoring term
   ``eta (1 - |beta|^2) beta`` (zero on the unit sphere), so the discretization drift is pulled
   back instead of accumulating; no norm constraint is imposed (it would duplicate the
   invariant). The target is the attitude error's vector part,
   ``vec(beta_f^* (x) beta(tf)) = 0``, which holds for ``beta(tf) = beta_f`` **and**
   ``beta(tf) = -beta_f`` (the same attitude); the guesses rotate both ways round the eigenaxis
   so both are tried.
2. **Structure.** Each axis's torque sequence on the mesh is read as bang-bang: saturated runs
   separated by switches, a switch placed where the interval averages put it. The union of the
   switch times cuts ``[0, tf]`` into arcs on which every torque is constant at a bound.
3. **Switch-time refinement.** The arcs' durations are the unknowns (``tf`` their sum); each arc
   is integrated by classical RK4 with a fixed number of steps (``refine_steps`` over the
   slew, shared among the arcs by length); IPOPT (limited-memory Hessian, exact Jacobian,
   tolerance 1e-14) minimizes ``tf`` subject to the six terminal conditions. Stationarity in the
   durations is the vanishing of the switching functions at the switches. The best start is
   solved again with twice the steps, which gives the answer and the RK4 error estimate
   ``|tf(2n) - tf(n)|`` (``tf_error_estimate``).
4. **Verification.** An independent re-simulation (SciPy DOP853, ``rtol = 1e-12``, restarted at
   every switch) of the refined torques gives the terminal attitude error (principal angle) and
   rate; the costates are integrated backward from the refinement's terminal multipliers
   (``lambda(tf) = psi_x^T nu``) and the **first-order check** compares, on every arc, the sign
   of each switching function ``sigma_i = (J^-T lambda_w)_i`` with the torque
   (``u_i = -u_max,i sign sigma_i``), and reports the Hamiltonian, which is zero for a
   free-time extremal.

The eigenaxis bang-bang time (rotation about the fixed Euler axis at the largest constant
acceleration the bounds allow) is reported beside the optimum.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

__all__ = [
    "RigidBodySlew",
    "RigidCandidate",
    "RigidMinTimeResult",
    "eigenaxis_time",
    "quaternion_error",
    "solve_rigid_min_time",
]

#: a torque within this fraction of its bound counts as saturated when reading the structure
SATURATED = 0.02
#: intervals an isolated switch may take on the mesh before its axis is called not bang-bang
MAX_SWITCH_INTERVALS = 3
#: a switching function (relative to its largest value) of the wrong sign by more than this
#: fails the first-order check
SIGN_TOL = 1e-6


def _qmul(a, b):
    """Hamilton product ``a (x) b`` of scalar-first quaternions (NumPy or CasADi)."""
    a0, a1, a2, a3 = a[0], a[1], a[2], a[3]
    b0, b1, b2, b3 = b[0], b[1], b[2], b[3]
    return [a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
            a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0]


def _conj(q):
    return [q[0], -q[1], -q[2], -q[3]]


def quaternion_error(target: ArrayLike, beta: ArrayLike) -> float:
    """Principal angle [rad] of the rotation from ``target`` to ``beta`` (both scalar first;
    ``beta`` and ``-beta`` are the same attitude)."""
    d = np.array(_qmul(_conj(np.asarray(target, float)), np.asarray(beta, float)))
    d = d / np.linalg.norm(d)
    return float(2.0 * math.atan2(np.linalg.norm(d[1:]), abs(d[0])))


@dataclass(frozen=True)
class RigidBodySlew:
    """A rest-to-rest reorientation, SI.

    Parameters
    ----------
    inertia : array_like, shape (3, 3) or (3,)
        Inertia tensor in body axes [kg m^2] (principal moments if a vector); symmetric positive
        definite.
    torque_limit : array_like, shape (3,)
        ``|u_i| <= torque_limit[i]`` [N m], each >= 0 (0: the axis is not actuated), one > 0.
    start, target : array_like, shape (4,)
        Unit quaternions, scalar first.
    """

    inertia: np.ndarray
    torque_limit: np.ndarray
    start: np.ndarray
    target: np.ndarray

    def __post_init__(self) -> None:
        J = np.asarray(self.inertia, dtype=float)
        J = np.diag(J) if J.shape == (3,) else J
        if J.shape != (3, 3) or not np.all(np.isfinite(J)) or not np.allclose(J, J.T) or \
                np.linalg.eigvalsh(0.5 * (J + J.T)).min() <= 0:
            raise ValueError(f"RigidBodySlew.inertia = {self.inertia!r}: must be 3 positive "
                             "moments or a symmetric positive definite 3x3 matrix")
        u = np.asarray(self.torque_limit, dtype=float)
        if u.shape != (3,) or not np.all(np.isfinite(u)) or np.any(u < 0) or not np.any(u > 0):
            raise ValueError(f"RigidBodySlew.torque_limit = {self.torque_limit!r}: must be 3 "
                             "finite numbers >= 0, one > 0")
        qs = []
        for name in ("start", "target"):
            q = np.asarray(getattr(self, name), dtype=float)
            if q.shape != (4,) or not np.all(np.isfinite(q)) or abs(np.linalg.norm(q) - 1) > 1e-6:
                raise ValueError(f"RigidBodySlew.{name} = {getattr(self, name)!r}: must be a "
                                 "unit quaternion (4 numbers, scalar first)")
            qs.append(q / np.linalg.norm(q))
        for name, value in (("inertia", 0.5 * (J + J.T)), ("torque_limit", u),
                            ("start", qs[0]), ("target", qs[1])):
            value = np.array(value, dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def relative(self) -> np.ndarray:
        """``start^* (x) target`` with a nonnegative scalar part: the rotation to make, in the
        start's body axes."""
        d = np.array(_qmul(_conj(self.start), self.target))
        return d if d[0] >= 0 else -d

    @property
    def angle(self) -> float:
        """Principal angle of the slew, in [0, pi] [rad]."""
        return quaternion_error(self.start, self.target)

    @property
    def axis(self) -> np.ndarray:
        """Euler axis of the slew in body axes (unit; x for a zero slew)."""
        v = self.relative[1:]
        n = np.linalg.norm(v)
        return v / n if n > 0 else np.array([1.0, 0.0, 0.0])


def eigenaxis_time(slew: RigidBodySlew, angle: float | None = None) -> float:
    """Rest-to-rest bang-bang time about the fixed Euler axis ``e``: acceleration ``+a`` then
    ``-a``, ``t = 2 sqrt(angle / a)``.

    ``a`` is the largest constant acceleration whose torque ``J e a + w^2 e x J e`` (the
    gyroscopic part vanishes about a principal axis) stays within the bounds up to the peak
    rate ``w^2 = a angle``: for a principal axis ``a = min_i u_i / |(J e)_i|``.
    """
    phi = slew.angle if angle is None else abs(angle)
    e, J, umax = slew.axis, slew.inertia, slew.torque_limit
    Je = J @ e
    g = np.cross(e, Je)

    def ok(a: float) -> bool:
        return bool(np.all(np.abs(Je) * a + np.abs(g) * a * phi <= umax * (1 + 1e-12)))

    lo, hi = 0.0, float(np.min([umax[i] / abs(Je[i]) for i in range(3) if abs(Je[i]) > 0]))
    if ok(hi):
        a = hi
    else:
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        a = lo
    if a <= 0:
        return math.inf
    return 2.0 * math.sqrt(phi / a)


# --------------------------------------------------------------------------------------------
# symbolic dynamics


def _dynamics(J: np.ndarray, eta: float = 0.0) -> ca.Function:
    """``f(x, u)``: quaternion kinematics (+ the norm-restoring term ``eta``) and Euler's
    equations, physical units."""
    x, u = ca.SX.sym("x", 7), ca.SX.sym("u", 3)
    b, w = x[:4], x[4:]
    bd = 0.5 * ca.vertcat(*_qmul([b[i] for i in range(4)], [0, w[0], w[1], w[2]]))
    if eta:
        bd = bd + eta * (1 - ca.dot(b, b)) * b
    Jc = ca.DM(J)
    wd = ca.solve(Jc, u - ca.cross(w, ca.mtimes(Jc, w)))
    return ca.Function("f", [x, u], [ca.vertcat(bd, wd)])


def _terminal(target: np.ndarray, wscale: float) -> ca.Function:
    """``psi(x) = (vec(target^* (x) beta), w / wscale)``: zero at the target at rest."""
    x = ca.SX.sym("x", 7)
    d = _qmul(_conj(list(target)), [x[i] for i in range(4)])
    return ca.Function("psi", [x], [ca.vertcat(d[1], d[2], d[3], x[4:] / wscale)])


# --------------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class RigidCandidate:
    """One starting guess and what became of it.

    Attributes
    ----------
    label : str
        The guess (``"eigenaxis +"``, ``"eigenaxis -"`` (the other way round), ``"perturbed k"``).
    tf_collocation : float
        ``tf`` of the collocation solve [s] (nan if it failed).
    tf : float
        Refined ``tf`` [s] (nan if the refinement failed).
    switches : tuple of int
        Switches per axis of the refined solution.
    status : str
        ``"ok"`` or why the start failed.
    """

    label: str
    tf_collocation: float
    tf: float
    switches: tuple[int, ...]
    status: str


@dataclass(frozen=True)
class RigidMinTimeResult:
    """The minimum-time reorientation and its evidence (SI, rad).

    Attributes
    ----------
    slew : RigidBodySlew
        The problem.
    tf : float
        Minimum time [s] (the refined one of the best start).
    tf_collocation : float
        The best start's collocation ``tf`` [s].
    tf_error_estimate : float
        ``|tf(2n) - tf(n)|`` of the refinement's RK4 (``n`` steps, then twice as many) [s].
    tf_eigenaxis : float
        Eigenaxis bang-bang time [s].
    durations : ndarray
        Arc durations [s].
    signs : ndarray, shape (K, 3)
        Torque on each arc as a fraction of each axis's bound (+-1, 0 on an unactuated axis).
    switch_times : tuple of ndarray
        Switch times per axis [s].
    terminal_angle_error : float
        Principal angle [rad] from the target of the re-simulated end attitude.
    terminal_rate_error : float
        ``max |w_i(tf)|`` of the re-simulation [rad/s].
    norm_error : float
        ``| |beta(tf)| - 1 |`` of the re-simulation.
    hamiltonian : float
        ``max |H|`` along the refined solution (0 for a free-time extremal, ``lambda_0 = 1``).
    sign_agreement : bool
        Every switching function has the sign the torque needs on every arc (away from the
        switches), and changes sign at each switch.
    sigma_at_switches : float
        ``max |sigma_i(t_switch)| / max |sigma_i|``: the switching functions vanish there.
    t, x, u, sigma : ndarray
        Re-simulated histories: time [s], state (beta, w) (n, 7), torque (n, 3) [N m] and the
        switching functions (n, 3).
    candidates : tuple of RigidCandidate
        Every start.
    local_optima : tuple of float
        The distinct refined ``tf`` found (relative spacing > 1e-7), ascending [s].
    mesh : int
        Collocation intervals.
    refine_steps : int
        RK4 steps of the final refinement (twice those of the starts').
    solve_seconds : float
        Wall time of the whole pipeline [s].
    verified : bool
        Terminal attitude and rate errors below ``tolerance`` and the first-order check passed.
    tolerance : float
        The re-simulation's acceptance threshold [rad, rad/s].
    reasons : tuple of str
        What failed, if anything.
    """

    slew: RigidBodySlew
    tf: float
    tf_collocation: float
    tf_error_estimate: float
    tf_eigenaxis: float
    durations: np.ndarray
    signs: np.ndarray
    switch_times: tuple[np.ndarray, ...]
    terminal_angle_error: float
    terminal_rate_error: float
    norm_error: float
    hamiltonian: float
    sign_agreement: bool
    sigma_at_switches: float
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    sigma: np.ndarray
    candidates: tuple[RigidCandidate, ...]
    local_optima: tuple[float, ...]
    mesh: int
    refine_steps: int
    solve_seconds: float
    verified: bool
    tolerance: float
    reasons: tuple[str, ...] = field(default=())

    def plot(self, file=None, *, torque_unit: str = "N*m", torque_scale: float = 1.0):
        """Torques, rates, quaternion and switching functions against time.

        Parameters
        ----------
        file : str or Path, optional
            Also write the figure here.
        torque_unit : str
            Label of the torque axis.
        torque_scale : float
            Display torque per N m.

        Returns
        -------
        matplotlib.figure.Figure
        """
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(4, 1, figsize=(7, 9), sharex=True)
        names = ("1", "2", "3")
        for i in range(3):
            ax[0].plot(self.t, self.u[:, i] * torque_scale, label=f"u{names[i]}")
            ax[1].plot(self.t, np.degrees(self.x[:, 4 + i]), label=f"w{names[i]}")
            s = np.max(np.abs(self.sigma[:, i])) or 1.0
            ax[3].plot(self.t, self.sigma[:, i] / s, label=f"sigma{names[i]} (scaled)")
        for i in range(4):
            ax[2].plot(self.t, self.x[:, i], label=f"beta{i}")
        ax[0].set_ylabel(f"torque [{torque_unit}]")
        ax[1].set_ylabel("rate [deg/s]")
        ax[2].set_ylabel("quaternion")
        ax[3].set_ylabel("switching fn")
        ax[3].axhline(0.0, color="k", lw=0.5)
        ax[3].set_xlabel("t [s]")
        for a in ax:
            a.legend(loc="best", fontsize=7)
            a.grid(alpha=0.3)
        fig.suptitle(f"minimum-time reorientation: tf = {self.tf:.9f} s "
                     f"(eigenaxis {self.tf_eigenaxis:.6f} s)")
        fig.tight_layout()
        if file is not None:
            fig.savefig(file)
        return fig


# --------------------------------------------------------------------------------------------
# guesses


def _eigenaxis_guess(slew: RigidBodySlew, tau: np.ndarray, angle: float, axis: np.ndarray):
    """States (len(tau), 7) of the bang-bang rotation by ``angle`` about the body axis
    ``axis``, on the unit time ``tau``, and its duration."""
    sub = RigidBodySlew(slew.inertia, slew.torque_limit, slew.start,
                        np.array([math.cos(angle / 2), *(axis * math.sin(angle / 2))]))
    T = eigenaxis_time(sub, angle)
    a = 4.0 * angle / T**2
    t = tau * T
    th = np.where(t <= T / 2, 0.5 * a * t**2, angle - 0.5 * a * (T - t) ** 2)
    om = np.where(t <= T / 2, a * t, a * (T - t))
    X = np.zeros((tau.size, 7))
    for k in range(tau.size):
        rel = [math.cos(th[k] / 2), *(axis * math.sin(th[k] / 2))]
        X[k, :4] = _qmul(list(slew.start), rel)
        X[k, 4:] = om[k] * axis
    return X, T


# --------------------------------------------------------------------------------------------
# collocation


class _Collocation:
    """The Radau collocation NLP of one slew on ``N`` uniform intervals (built once, solved
    from several guesses)."""

    def __init__(self, slew: RigidBodySlew, N: int, tscale: float, wscale: float) -> None:
        self.N, self.tscale, self.wscale = N, tscale, wscale
        d = 3
        tau = np.append(0, ca.collocation_points(d, "radau"))
        C = np.zeros((d + 1, d + 1))
        for j in range(d + 1):
            p = np.poly1d([1.0])
            for r in range(d + 1):
                if r != j:
                    p *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
            dp = np.polyder(p)
            for r in range(d + 1):
                C[j, r] = dp(tau[r])
        self.tau = tau
        f = _dynamics(slew.inertia, eta=1.0 / tscale)
        psi = _terminal(slew.target, wscale)
        umax = slew.torque_limit
        T = ca.SX.sym("T")  # scaled: tf = tscale * T
        V = [T]
        lbv, ubv = [0.05], [20.0]
        g, lbg, ubg = [], [], []
        Xk = ca.SX.sym("X0", 7)
        V.append(Xk)
        x0 = np.concatenate([slew.start, np.zeros(3)])
        lbv += list(x0)
        ubv += list(x0)
        sx = np.concatenate([np.ones(4), wscale * np.ones(3)])  # state scaling
        h = T * tscale / N
        self.layout = []  # for unpacking: (offset of U_k, offsets of collocation states)
        for k in range(N):
            Uk = ca.SX.sym(f"U{k}", 3)  # fraction of the bound
            V.append(Uk)
            lbv += [-1.0 if m > 0 else 0.0 for m in umax]
            ubv += [1.0 if m > 0 else 0.0 for m in umax]
            Xc = [ca.SX.sym(f"X{k}_{j}", 7) for j in range(d)]
            for X in Xc:
                V.append(X)
                lbv += [-1.5] * 4 + [-50.0] * 3
                ubv += [1.5] * 4 + [50.0] * 3
            pts = [Xk, *Xc]
            u = Uk * umax
            for j in range(1, d + 1):
                xp = sum(C[r, j] * pts[r] for r in range(d + 1))
                g.append((h * f(pts[j] * sx, u) - xp * sx) / sx)
                lbg += [0.0] * 7
                ubg += [0.0] * 7
            Xk = Xc[-1]  # Radau: the last point is the interval's end
        g.append(psi(Xk * sx))
        lbg += [0.0] * 6
        ubg += [0.0] * 6
        nlp = {"x": ca.vertcat(*V), "f": T, "g": ca.vertcat(*g)}
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.tol": 1e-8, "ipopt.max_iter": 400, "ipopt.mu_strategy": "adaptive"}
        self.solver = ca.nlpsol("colloc", "ipopt", nlp, opts)
        self.lbv, self.ubv, self.lbg, self.ubg = lbv, ubv, lbg, ubg
        self.sx = sx
        self.nv = int(ca.vertcat(*V).numel())

    def pack(self, T: float, X: Callable[[np.ndarray], np.ndarray],
             U: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        """A guess vector from ``T`` (scaled) and state / control functions of unit time."""
        v = [T, *(X(np.array([0.0]))[0] / self.sx)]
        for k in range(self.N):
            v += list(U(np.array([(k + 0.5) / self.N]))[0])
            for j in range(1, 4):
                v += list(X(np.array([(k + self.tau[j]) / self.N]))[0] / self.sx)
        return np.array(v)

    def unpack(self, v: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """``tf`` [s], node states (N+1, 7) and interval controls (N, 3) (fractions)."""
        T = float(v[0]) * self.tscale
        X = [v[1:8] * self.sx]
        U = []
        i = 8
        for _ in range(self.N):
            U.append(v[i:i + 3])
            i += 3
            X.append(v[i + 14:i + 21] * self.sx)
            i += 21
        return T, np.array(X), np.array(U)

    def solve(self, guess: np.ndarray) -> tuple[bool, np.ndarray, str]:
        sol = self.solver(x0=guess, lbx=self.lbv, ubx=self.ubv, lbg=self.lbg, ubg=self.ubg)
        stats = self.solver.stats()
        return bool(stats["success"]), np.array(sol["x"]).ravel(), str(stats["return_status"])


# --------------------------------------------------------------------------------------------
# structure


def _axis_switches(v: np.ndarray, h: float, active: bool) -> tuple[list[float], int, str]:
    """Switch times of one axis from its interval fractions ``v`` (uniform step ``h``): the
    times, the sign of the first arc, and "" or why the axis is not bang-bang."""
    if not active:
        return [], 0, ""
    sat = np.where(v > 1 - SATURATED, 1, np.where(v < -(1 - SATURATED), -1, 0))
    if not np.any(sat):
        return [], 0, "never saturated (a singular arc?)"
    runs = []  # (sign, first index, last index) of saturated runs
    for k, s in enumerate(sat):
        if s == 0:
            continue
        if runs and runs[-1][0] == s and runs[-1][2] == k - 1:
            runs[-1][2] = k
        elif runs and runs[-1][0] == s:
            # same sign after a gap: a short opposite pulse or a dip
            a, b = runs[-1][2] + 1, k - 1
            pulse = float(np.sum((1 - s * v[a:b + 1]) / 2) * h)
            if b - a + 1 > MAX_SWITCH_INTERVALS:
                return [], 0, f"unsaturated for {b - a + 1} intervals (a singular arc?)"
            runs[-1][2] = k
            if pulse > 1e-6 * h * v.size:
                mid = (a + b + 1) / 2 * h
                runs[-1].append((mid - pulse / 2, mid + pulse / 2))
        else:
            runs.append([s, k, k])
    times: list[float] = []
    for i, run in enumerate(runs):
        for pair in run[3:]:
            times += list(pair)
        if i + 1 < len(runs):
            a, b = run[2] + 1, runs[i + 1][1] - 1
            if b - a + 1 > MAX_SWITCH_INTERVALS:
                return [], 0, f"unsaturated for {b - a + 1} intervals (a singular arc?)"
            s = run[0]
            times.append(a * h + float(np.sum((1 + s * v[a:b + 1]) / 2) * h))
    return sorted(times), int(runs[0][0]), ""


def _arcs(U: np.ndarray, tf: float, umax: np.ndarray):
    """Arc durations and signs (K, 3) from the collocation's interval controls, or a reason."""
    N = U.shape[0]
    h = tf / N
    events, first = [], []
    for i in range(3):
        times, s0, why = _axis_switches(U[:, i], h, umax[i] > 0)
        if why:
            return None, None, f"axis {i + 1}: {why}"
        events += [(t, i) for t in times]
        first.append(s0)
    events.sort()
    bounds = [0.0] + [t for t, _ in events] + [tf]
    signs = [np.array(first, dtype=float)]
    for _, i in events:
        s = signs[-1].copy()
        s[i] = -s[i]
        signs.append(s)
    return np.maximum(np.diff(bounds), 0.0), np.array(signs), ""


# --------------------------------------------------------------------------------------------
# refinement


def _rk4_arc(f: ca.Function, n: int) -> ca.Function:
    x, u, d = ca.MX.sym("x", 7), ca.MX.sym("u", 3), ca.MX.sym("d")
    h = d / n
    k1 = f(x, u)
    k2 = f(x + h / 2 * k1, u)
    k3 = f(x + h / 2 * k2, u)
    k4 = f(x + h * k3, u)
    step = ca.Function("step", [x, u, d], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    if n == 1:
        return step
    many = step.fold(n)  # the step n times; u and d given once per step
    return ca.Function(f"arc{n}", [x, u, d], [many(x, ca.repmat(u, 1, n), ca.repmat(d, 1, n))])


def _refine(slew: RigidBodySlew, d0: np.ndarray, signs: np.ndarray, steps: int,
            tscale: float, wscale: float):
    """Durations minimizing ``tf`` with the arcs' torques fixed; returns (durations, nu,
    success, status) with ``nu`` the terminal multipliers of ``psi`` for the physical ``tf``."""
    f = _dynamics(slew.inertia)
    psi = _terminal(slew.target, wscale)
    umax = slew.torque_limit
    K = d0.size
    total = max(float(d0.sum()), 1e-12)
    D = ca.MX.sym("D", K)  # scaled durations
    x = ca.DM(np.concatenate([slew.start, np.zeros(3)]))
    cache: dict[int, ca.Function] = {}
    for k in range(K):
        n = max(4, round(steps * d0[k] / total))
        if n not in cache:
            cache[n] = _rk4_arc(f, n)
        arc = cache[n]
        x = arc(x, ca.DM(signs[k] * umax), D[k] * tscale)
    g = psi(x)
    # terminal conditions the arcs cannot move and that already hold (an unactuated axis that
    # stays at rest) are left out: IPOPT needs independent constraints
    jac = ca.Function("terminal_jacobian", [D], [g, ca.jacobian(g, D)])
    g0, j0 = (np.array(v) for v in jac(d0 / tscale))
    rows = [i for i in range(g0.shape[0])
            if np.max(np.abs(j0[i])) > 1e-13 or abs(float(g0[i, 0])) > 1e-13]
    g = g[rows]
    nlp = {"x": D, "f": ca.sum1(D), "g": g}
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.tol": 1e-14, "ipopt.constr_viol_tol": 1e-14, "ipopt.max_iter": 200,
            "ipopt.acceptable_iter": 0, "ipopt.hessian_approximation": "limited-memory"}
    solver = ca.nlpsol("refine", "ipopt", nlp, opts)
    sol = solver(x0=d0 / tscale, lbx=0.0, ubx=np.inf, lbg=0.0, ubg=0.0)
    stats = solver.stats()
    # at tol 1e-14 IPOPT may stop a converged solve for a too small step: accepted when the
    # terminal conditions hold (the re-simulation and first-order check judge it after)
    ok = bool(stats["success"]) or (
        stats["return_status"] in ("Solved_To_Acceptable_Level",
                                   "Search_Direction_Becomes_Too_Small")
        and float(np.max(np.abs(np.array(sol["g"])))) < 1e-11)
    # physical tf = tscale * sum(D): the multipliers of the same constraints scale with it
    nu = np.zeros(6)
    nu[rows] = np.array(sol["lam_g"]).ravel() * tscale
    return np.array(sol["x"]).ravel() * tscale, nu, ok, str(stats["return_status"])


def _merge(durations: np.ndarray, signs: np.ndarray, tol: float):
    """Drop arcs shorter than ``tol`` and join neighbours with the same torques."""
    keep = durations > tol
    d, s = list(durations[keep]), list(signs[keep])
    i = 1
    while i < len(d):
        if np.array_equal(s[i], s[i - 1]):
            d[i - 1] += d.pop(i)
            s.pop(i)
        else:
            i += 1
    return np.array(d), np.array(s)


# --------------------------------------------------------------------------------------------
# verification


def _resimulate(slew: RigidBodySlew, durations: np.ndarray, signs: np.ndarray,
                points: int = 40):
    """DOP853 (rtol 1e-12) through the arcs, restarted at every switch."""
    J = slew.inertia
    Jinv = np.linalg.inv(J)

    def rhs(_t, x, u):
        b, w = x[:4], x[4:]
        bd = 0.5 * np.array(_qmul(b, [0.0, *w]))
        return np.concatenate([bd, Jinv @ (u - np.cross(w, J @ w))])

    x = np.concatenate([slew.start, np.zeros(3)])
    t0 = 0.0
    T, X, Uh = [], [], []
    for d, s in zip(durations, signs, strict=True):
        u = s * slew.torque_limit
        ts = np.linspace(t0, t0 + d, points)
        sol = solve_ivp(rhs, (t0, t0 + d), x, method="DOP853", rtol=1e-12, atol=1e-14,
                        t_eval=ts, args=(u,))
        T.append(sol.t)
        X.append(sol.y.T)
        Uh.append(np.tile(u, (sol.t.size, 1)))
        x = sol.y[:, -1]
        t0 += d
    return np.concatenate(T), np.vstack(X), np.vstack(Uh)


def _costates(slew: RigidBodySlew, durations: np.ndarray, signs: np.ndarray,
              xf: np.ndarray, nu: np.ndarray, wscale: float, points: int = 40):
    """Costates integrated backward from ``lambda(tf) = psi_x^T nu``: times, states,
    costates (forward order)."""
    f = _dynamics(slew.inertia)
    xs, us, ls = ca.SX.sym("x", 7), ca.SX.sym("u", 3), ca.SX.sym("l", 7)
    fx = f(xs, us)
    A = ca.jacobian(fx, xs)
    aug = ca.Function("aug", [xs, us, ls], [ca.vertcat(fx, -ca.mtimes(A.T, ls))])
    psi = _terminal(slew.target, wscale)
    px = ca.Function("px", [xs], [ca.jacobian(psi(xs), xs)])
    lf = np.array(px(xf)).T @ nu
    z = np.concatenate([xf, lf])
    tf = float(durations.sum())
    t1 = tf
    T, Z = [], []
    for d, s in zip(durations[::-1], signs[::-1], strict=True):
        u = s * slew.torque_limit

        def rhs(_t, z, u=u):
            return np.array(aug(z[:7], u, z[7:])).ravel()

        ts = np.linspace(t1, t1 - d, points)
        sol = solve_ivp(rhs, (t1, t1 - d), z, method="DOP853", rtol=1e-12, atol=1e-14,
                        t_eval=ts)
        T.append(sol.t[::-1])
        Z.append(sol.y.T[::-1])
        z = sol.y[:, -1]
        t1 -= d
    T, Z = np.concatenate(T[::-1]), np.vstack(Z[::-1])
    return T, Z[:, :7], Z[:, 7:], aug


def _first_order(slew: RigidBodySlew, durations, signs, t, x, lam, points: int):
    """Switching functions, the sign check, their values at the switches and max |H|."""
    J = slew.inertia
    Jinv = np.linalg.inv(J)
    sigma = lam[:, 4:] @ Jinv  # (J^-T lambda_w)_i, J symmetric
    u = np.repeat(signs, points, axis=0) * slew.torque_limit
    f = _dynamics(J)
    H = np.array([1.0 + lam[k] @ np.array(f(x[k], u[k])).ravel() for k in range(t.size)])
    scale = np.max(np.abs(sigma), axis=0)
    scale[scale == 0] = 1.0
    agree = True
    at_switch = 0.0
    for k in range(durations.size):
        seg = slice(k * points, (k + 1) * points)
        inner = slice(k * points + 1, (k + 1) * points - 1)  # every sample but the switches
        for i in range(3):
            if slew.torque_limit[i] == 0:
                continue
            want = -signs[k, i]
            s = sigma[inner, i] / scale[i]
            # a wrong sign beyond rounding anywhere on the arc (sigma -> 0 at its ends, and a
            # vanishing arc between simultaneous switches has sigma ~ 0 on it: no
            # contradiction within SIGN_TOL of the function's scale)
            if np.any(want * s < -SIGN_TOL):
                agree = False
        if k + 1 < durations.size:
            changed = np.flatnonzero(signs[k] != signs[k + 1])
            for i in changed:
                at_switch = max(at_switch, abs(sigma[seg, i][-1]) / scale[i])
    return sigma, float(np.max(np.abs(H))), agree, at_switch


# --------------------------------------------------------------------------------------------
# the pipeline


def _guesses(slew: RigidBodySlew, starts: int, seed: int):
    """(label, angle, axis, perturbation amplitude, rng seed) of each start."""
    phi, e = slew.angle, slew.axis
    # the eigenaxis rotation itself is a stationary point of the NLP (the off-axis torques'
    # gradients vanish by symmetry), so even the eigenaxis guesses carry a small perturbation
    out = [("eigenaxis +", phi, e, 0.1, seed), ("eigenaxis -", phi - 2 * math.pi, e, 0.1, seed)]
    for k in range(max(0, starts - 2)):
        out.append((f"perturbed {k + 1}", phi, e, 0.6, seed + k + 1))
    return out[:max(1, starts)]


def solve_rigid_min_time(
    slew: RigidBodySlew,
    *,
    mesh: int = 60,
    starts: int = 4,
    refine_steps: int = 500,
    seed: int = 0,
    tolerance: float = 1e-8,
    progress: Callable[[str], None] | None = None,
) -> RigidMinTimeResult:
    """Minimum-time rest-to-rest reorientation (see the module docstring for the pipeline).

    Parameters
    ----------
    slew : RigidBodySlew
        The body, bounds and attitudes.
    mesh : int
        Collocation intervals (>= 10).
    starts : int
        Starting guesses: the eigenaxis rotation both ways round, then perturbed ones (>= 1).
    refine_steps : int
        RK4 steps over the whole slew in the switch-time refinement (>= 100).
    seed : int
        Seed of the perturbed guesses.
    tolerance : float
        Re-simulation acceptance threshold for the terminal attitude [rad] and rates [rad/s].
    progress : callable, optional
        Called with a line of text at each stage.

    Returns
    -------
    RigidMinTimeResult
        ``verified`` says whether the answer passed the re-simulation and first-order check;
        ``reasons`` says why not.

    Raises
    ------
    ValueError
        On bad arguments, or if no start gave a refined solution.
    """
    for name, value, lo in (("mesh", mesh, 10), ("starts", starts, 1),
                            ("refine_steps", refine_steps, 100)):
        if isinstance(value, bool) or not isinstance(value, int) or value < lo:
            raise ValueError(f"{name} = {value!r}: must be an integer >= {lo}")
    if slew.angle == 0.0:
        raise ValueError("the target attitude equals the start: nothing to slew")
    say = progress or (lambda _m: None)
    clock = time.perf_counter()
    t_eig = eigenaxis_time(slew)
    if not math.isfinite(t_eig):
        raise ValueError("the eigenaxis slew is impossible with these torque bounds (an "
                         "unactuated axis is needed)")
    wscale = 2.0 * slew.angle / t_eig
    col = _Collocation(slew, mesh, t_eig, wscale)
    umax = slew.torque_limit
    candidates: list[RigidCandidate] = []
    seen: dict[tuple[bytes, float], RigidCandidate] = {}
    best = None
    for label, angle, axis, amp, rseed in _guesses(slew, starts, seed):
        Xg, Tg = _eigenaxis_guess(slew, np.linspace(0, 1, 401), angle, axis)
        tau_g = np.linspace(0, 1, 401)
        rng = np.random.default_rng(rseed)
        coef = rng.uniform(-amp, amp, (3, 3))
        Je = slew.inertia @ axis

        def U(tau, Je=Je, coef=coef, Tg=Tg, angle=angle):
            base = np.sign(0.5 - tau)[:, None] * np.sign(angle) * Je[None, :]
            base = base / np.max(np.abs(Je) / np.where(umax > 0, umax, np.inf))
            frac = np.where(umax > 0, base / np.where(umax > 0, umax, 1.0), 0.0)
            pert = sum(coef[:, m][None, :] * np.sin((m + 1) * np.pi * tau)[:, None]
                       for m in range(3))
            return np.clip(frac + pert * (umax > 0), -1, 1)

        def X(tau, Xg=Xg, tau_g=tau_g):
            return np.array([np.interp(tau, tau_g, Xg[:, i]) for i in range(7)]).T

        guess = col.pack(Tg / t_eig, X, U)
        ok, v, status = col.solve(guess)
        tf_c, _, Uc = col.unpack(v)
        say(f"{label}: collocation tf = {tf_c:.6f} s ({status})")
        if not ok:
            candidates.append(RigidCandidate(label, math.nan, math.nan, (), f"collocation: "
                                             f"{status}"))
            continue
        d0, signs, why = _arcs(Uc, tf_c, umax)
        if d0 is None:
            candidates.append(RigidCandidate(label, tf_c, math.nan, (), why))
            continue
        key = (signs.tobytes(), round(tf_c / t_eig, 6))
        if key in seen:  # the same collocation optimum as an earlier start: refined already
            candidates.append(dataclasses.replace(seen[key], label=label,
                                                  tf_collocation=tf_c))
            say(f"{label}: the same optimum as {seen[key].label}")
            continue
        d, nu, ok, status = _refine(slew, d0, signs, refine_steps, t_eig, wscale)
        if ok:
            d2, s2 = _merge(d, signs, 1e-9 * float(d.sum()))
            if d2.size != d.size:
                d, nu, ok, status = _refine(slew, d2, s2, refine_steps, t_eig, wscale)
                signs = s2
        if not ok:
            candidates.append(RigidCandidate(label, tf_c, math.nan, (), f"refinement: "
                                             f"{status}"))
            continue
        sw = tuple(int(np.sum(signs[1:, i] != signs[:-1, i])) for i in range(3))
        say(f"{label}: refined tf = {d.sum():.10f} s, switches per axis {sw}")
        candidates.append(RigidCandidate(label, tf_c, float(d.sum()), sw, "ok"))
        seen[key] = candidates[-1]
        if best is None or d.sum() < best[0].sum() * (1 - 1e-9):
            best = (d, signs, nu, tf_c)
    if best is None:
        why = "; ".join(f"{c.label}: {c.status}" for c in candidates)
        raise ValueError(f"no start gave a refined minimum-time slew ({why})")
    d, signs, nu, tf_c = best
    # the refinement's own error: again with twice the steps
    d2, nu2, ok2, _ = _refine(slew, d, signs, 2 * refine_steps, t_eig, wscale)
    err = abs(float(d2.sum() - d.sum())) if ok2 else math.nan
    if ok2:
        d, nu = d2, nu2
    points = 40
    t, x, u = _resimulate(slew, d, signs, points)
    ang = quaternion_error(slew.target, x[-1, :4])
    rate = float(np.max(np.abs(x[-1, 4:])))
    tc, xc, lam, _ = _costates(slew, d, signs, x[-1], nu, wscale, points)
    sigma, hmax, agree, at_sw = _first_order(slew, d, signs, tc, xc, lam, points)
    reasons = []
    if ang > tolerance or rate > tolerance:
        reasons.append(f"re-simulation misses the target: angle {ang:.2e} rad, rate "
                       f"{rate:.2e} rad/s (tolerance {tolerance:g})")
    if not agree:
        reasons.append("a switching function has the wrong sign on an arc (not an extremal)")
    if at_sw > 1e-5:
        reasons.append(f"a switching function is {at_sw:.2e} (relative) at its switch")
    if hmax > 1e-5:
        reasons.append(f"the Hamiltonian is not zero along the solution (max |H| {hmax:.2e})")
    tfs = sorted(c.tf for c in candidates if c.status == "ok")
    optima = [tfs[0]]
    for v in tfs[1:]:
        if v > optima[-1] * (1 + 1e-7):
            optima.append(v)
    edges = np.concatenate([[0.0], np.cumsum(d)])
    switch_times = tuple(np.array([edges[k + 1] for k in range(d.size - 1)
                                   if signs[k, i] != signs[k + 1, i]]) for i in range(3))
    return RigidMinTimeResult(
        slew=slew, tf=float(d.sum()), tf_collocation=tf_c, tf_error_estimate=err,
        tf_eigenaxis=t_eig, durations=d, signs=signs, switch_times=switch_times,
        terminal_angle_error=ang, terminal_rate_error=rate,
        norm_error=float(abs(np.linalg.norm(x[-1, :4]) - 1)), hamiltonian=hmax,
        sign_agreement=agree, sigma_at_switches=at_sw, t=t, x=x, u=u, sigma=sigma,
        candidates=tuple(candidates), local_optima=tuple(optima), mesh=mesh,
        refine_steps=2 * refine_steps if ok2 else refine_steps,
        solve_seconds=time.perf_counter() - clock,
        verified=not reasons, tolerance=tolerance, reasons=tuple(reasons))

