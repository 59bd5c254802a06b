"""Closed-loop simulation of the rigid-body attitude laws of :mod:`slewopt.attitude.laws`.

:func:`simulate_attitude` integrates Euler's equations (Eq 1) with the Rodrigues kinematics
(Eq 2) or the quaternion kinematics under a :class:`~slewopt.attitude.laws.RodriguesLaw` or a
:class:`~slewopt.attitude.laws.QuaternionLaw`; a shortest-path quaternion law is integrated as a
switched system, restarting the integrator at every sign switch. Both names are re-exported by
:mod:`slewopt.attitude.laws`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.integrate
from numpy.typing import ArrayLike

from slewopt.attitude.kinematics import (
    as_attitude,
    principal_angle,
    quaternion_to_rodrigues,
    rodrigues_to_quaternion,
)
from slewopt.attitude.laws import (
    FloatArray,
    Law,
    QuaternionLaw,
    RigidBody,
    RodriguesLaw,
    closed_loop_lyapunov_rate,
    lyapunov,
    lyapunov_rate,
    positive_scalar,
)

__all__ = ["AttitudeSimulation", "simulate_attitude"]

_UNIT_TOL = 1e-6  # accepted | |beta| - 1 | of an initial quaternion


def _frozen(a: ArrayLike) -> FloatArray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class AttitudeSimulation:
    """A closed-loop attitude simulation (arrays are read-only).

    Attributes
    ----------
    body : RigidBody
    law : RodriguesLaw or QuaternionLaw
    representation : {"rodrigues", "quaternion"}
        What was integrated.
    t : ndarray, shape (n,)
    attitude : ndarray, shape (n, 3) or (n, 4)
        ``q`` (Rodrigues) or ``beta`` renormalized to unit length (quaternion).
    quaternion : ndarray, shape (n, 4)
        Unit Euler parameters (``rodrigues_to_quaternion(q)`` for a Rodrigues law).
    w, u : ndarray, shape (n, 3)
        Body rate and control torque.
    sign : ndarray, shape (n,)
        Switching sign ``s`` of a quaternion law (all ``1`` otherwise).
    U : ndarray, shape (n,)
        Lyapunov function from the state.
    dUdt : ndarray, shape (n,)
        ``w . (u + g)`` (Eq 3) from the state and the applied torque.
    dUdt_analytic : ndarray, shape (n,)
        ``-sum k_i w_i^2``.
    angle : ndarray, shape (n,)
        Principal angle of ``attitude`` (:func:`principal_angle`).
    error_angle : ndarray, shape (n,)
        Physical attitude error in ``[0, pi]``, ``2 atan2(|beta_vec|, |beta0|)``.
    norm_drift : float
        ``max | |beta| - 1 |`` of the integrated quaternion before renormalization (at the
        samples and the switch instants); ``0`` for a Rodrigues law.
    switch_times : tuple of float
        Instants where a quaternion law's sign flipped.
    nfev : int
        Right-hand-side evaluations.
    """

    body: RigidBody
    law: Law
    representation: str
    t: FloatArray
    attitude: FloatArray
    quaternion: FloatArray
    w: FloatArray
    u: FloatArray
    sign: FloatArray
    U: FloatArray
    dUdt: FloatArray
    dUdt_analytic: FloatArray
    angle: FloatArray
    error_angle: FloatArray
    norm_drift: float
    switch_times: tuple[float, ...]
    nfev: int

    def __post_init__(self) -> None:
        for name in ("t", "attitude", "quaternion", "w", "u", "sign", "U", "dUdt",
                     "dUdt_analytic", "angle", "error_angle"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))


def _initial_attitude(law: Law, attitude0: ArrayLike) -> FloatArray:
    att = as_attitude("attitude0", attitude0)
    if att.ndim != 1 or not np.all(np.isfinite(att)):
        raise ValueError(f"attitude0 = {attitude0!r}: must be one finite 3- or 4-vector")
    if att.size == 4:
        norm = float(np.linalg.norm(att))
        if abs(norm - 1.0) > _UNIT_TOL:
            raise ValueError(f"attitude0 = {attitude0!r}: a quaternion must have unit norm "
                             f"(within {_UNIT_TOL}), |beta| = {norm!r}")
        att = att / norm
    if isinstance(law, RodriguesLaw):
        if att.size == 4:
            if att[0] == 0.0:
                raise ValueError(f"attitude0 = {attitude0!r}: a 180 deg rotation has no "
                                 "Rodrigues parameters; use a QuaternionLaw")
            att = quaternion_to_rodrigues(att)
        return att
    return att if att.size == 4 else rodrigues_to_quaternion(att)


def simulate_attitude(
    body: RigidBody,
    law: Law,
    attitude0: ArrayLike,
    w0: ArrayLike,
    t_end: float,
    *,
    t_eval: ArrayLike | None = None,
    n_points: int = 501,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    max_step: float = math.inf,
    max_switches: int = 1000,
) -> AttitudeSimulation:
    """Integrate the closed loop of Eq 1, Eq 2 (or the quaternion kinematics) and a law.

    Parameters
    ----------
    body : RigidBody
    law : RodriguesLaw or QuaternionLaw
        A Rodrigues law integrates ``(q, w)``; a quaternion law integrates ``(beta, w)``
        (renormalized only in post-processing; see ``norm_drift``).
    attitude0 : array_like, shape (3,) or (4,)
        Initial Rodrigues parameters or unit Euler parameters (converted to what ``law`` needs;
        a 180 deg quaternion has no Rodrigues parameters).
    w0 : array_like, shape (3,)
        Initial body rate.
    t_end : float
        Final time, > 0.
    t_eval : array_like, optional
        Ascending output times in ``[0, t_end]``; default ``linspace(0, t_end, n_points)``.
    n_points : int
        Number of output samples when ``t_eval`` is not given (>= 2).
    rtol, atol : float
        Tolerances of ``solve_ivp(method="DOP853")``.
    max_step : float
        Largest step.
    max_switches : int
        Guard on the number of sign switches of a shortest-path quaternion law.

    Returns
    -------
    AttitudeSimulation

    Raises
    ------
    ValueError
        For invalid arguments.
    RuntimeError
        If the integrator fails or switches more than ``max_switches`` times.
    """
    if not isinstance(body, RigidBody):
        raise ValueError(f"body = {body!r}: must be a RigidBody")
    if not isinstance(law, RodriguesLaw | QuaternionLaw):
        raise ValueError(f"law = {law!r}: must be a RodriguesLaw or a QuaternionLaw")
    t_end = positive_scalar("simulate_attitude", "t_end", t_end)
    for name, val in (("rtol", rtol), ("atol", atol)):
        positive_scalar("simulate_attitude", name, val)
    if not (isinstance(max_step, int | float) and max_step > 0):
        raise ValueError(f"simulate_attitude.max_step = {max_step!r}: must be > 0")
    att0 = _initial_attitude(law, attitude0)
    w0 = np.asarray(w0, dtype=float)
    if w0.shape != (3,) or not np.all(np.isfinite(w0)):
        raise ValueError(f"w0 = {w0!r}: must be 3 finite numbers")
    if t_eval is None:
        if isinstance(n_points, bool) or not isinstance(n_points, int | np.integer) \
                or n_points < 2:
            raise ValueError(f"simulate_attitude.n_points = {n_points!r}: must be an int >= 2")
        t = np.linspace(0.0, t_end, int(n_points))
    else:
        t = np.asarray(t_eval, dtype=float)
        if (t.ndim != 1 or t.size < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0)
                or t[0] < 0.0 or t[-1] > t_end):
            raise ValueError(f"t_eval = {t_eval!r}: must be ascending finite times in "
                             f"[0, t_end = {t_end!r}]")

    I1, I2, I3 = body.inertia
    k1, k2, k3 = law.k
    A = law.A
    options = {"method": "DOP853", "rtol": rtol, "atol": atol, "max_step": max_step,
               "dense_output": True}

    if isinstance(law, RodriguesLaw):

        def rhs_rod(_t: float, y: FloatArray) -> FloatArray:
            q1, q2, q3, w1, w2, w3 = y
            qw = q1 * w1 + q2 * w2 + q3 * w3
            c = A * (1.0 + q1 * q1 + q2 * q2 + q3 * q3)
            return np.array([
                0.5 * (w1 + q2 * w3 - q3 * w2 + q1 * qw),
                0.5 * (w2 + q3 * w1 - q1 * w3 + q2 * qw),
                0.5 * (w3 + q1 * w2 - q2 * w1 + q3 * qw),
                ((I2 - I3) * w2 * w3 - k1 * w1 - c * q1) / I1,
                ((I3 - I1) * w3 * w1 - k2 * w2 - c * q2) / I2,
                ((I1 - I2) * w1 * w2 - k3 * w3 - c * q3) / I3,
            ])

        sol = scipy.integrate.solve_ivp(rhs_rod, (0.0, t_end), np.concatenate([att0, w0]),
                                        **options)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        Y = sol.sol(t).T
        att, w = Y[:, :3], Y[:, 3:]
        sign = np.ones(t.size)
        quat = rodrigues_to_quaternion(att)
        u = law.torque(att, w)
        U = lyapunov(body, law, att, w)
        dUdt = lyapunov_rate(body, law, att, w, u)
        return AttitudeSimulation(
            body=body, law=law, representation="rodrigues", t=t, attitude=att, quaternion=quat,
            w=w, u=u, sign=sign, U=U, dUdt=dUdt, dUdt_analytic=closed_loop_lyapunov_rate(law, w),
            angle=principal_angle(att), error_angle=principal_angle(att), norm_drift=0.0,
            switch_times=(), nfev=int(sol.nfev))

    # quaternion law: integrate with a fixed sign between switches
    h = law.hysteresis
    s = float(law.sign(att0)) if law.shortest else 1.0
    y0 = np.concatenate([att0, w0])
    t0 = 0.0
    segments: list[tuple[float, float, object, float]] = []
    switch_times: list[float] = []
    raw_ends: list[FloatArray] = []
    nfev = 0
    while True:

        def rhs_quat(_t: float, y: FloatArray, s: float = s) -> FloatArray:
            b0, b1, b2, b3, w1, w2, w3 = y
            c = A * s
            return np.array([
                -0.5 * (b1 * w1 + b2 * w2 + b3 * w3),
                0.5 * (b0 * w1 + b2 * w3 - b3 * w2),
                0.5 * (b0 * w2 + b3 * w1 - b1 * w3),
                0.5 * (b0 * w3 + b1 * w2 - b2 * w1),
                ((I2 - I3) * w2 * w3 - k1 * w1 - c * b1) / I1,
                ((I3 - I1) * w3 * w1 - k2 * w2 - c * b2) / I2,
                ((I1 - I2) * w1 * w2 - k3 * w3 - c * b3) / I3,
            ])

        events = None
        if law.shortest:

            def crossing(_t: float, y: FloatArray, s: float = s) -> float:
                return s * y[0] + h

            crossing.terminal = True  # type: ignore[attr-defined]
            crossing.direction = -1.0  # type: ignore[attr-defined]
            events = [crossing]
        sol = scipy.integrate.solve_ivp(rhs_quat, (t0, t_end), y0, events=events, **options)
        nfev += int(sol.nfev)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        t1 = float(sol.t[-1])
        segments.append((t0, t1, sol.sol, s))
        raw_ends.append(sol.y[:, -1])
        if sol.status != 1:  # reached t_end
            break
        if len(switch_times) >= max_switches:
            raise RuntimeError(f"more than max_switches = {max_switches} sign switches")
        switch_times.append(t1)
        y0 = sol.y_events[0][-1]
        t0 = t1
        s = -s

    starts = np.array([seg[0] for seg in segments])
    which = np.searchsorted(starts[1:], t, side="right")
    Y = np.empty((t.size, 7))
    sign = np.empty(t.size)
    for j, (_a, _b, dense, sj) in enumerate(segments):
        mask = which == j
        if np.any(mask):
            Y[mask] = dense(t[mask]).T  # type: ignore[operator]
            sign[mask] = sj
    raw = Y[:, :4]
    norms = np.linalg.norm(raw, axis=1)
    end_norms = np.linalg.norm(np.array(raw_ends)[:, :4], axis=1)
    drift = float(max(np.max(np.abs(norms - 1.0)), np.max(np.abs(end_norms - 1.0))))
    beta = raw / norms[:, None]
    w = Y[:, 4:]
    u = law.torque(beta, w, sign)
    U = lyapunov(body, law, beta, w, sign)
    dUdt = lyapunov_rate(body, law, beta, w, u, sign)
    angle = principal_angle(beta)
    error_angle = 2.0 * np.arctan2(np.linalg.norm(beta[:, 1:], axis=1), np.abs(beta[:, 0]))
    return AttitudeSimulation(
        body=body, law=law, representation="quaternion", t=t, attitude=beta, quaternion=beta,
        w=w, u=u, sign=sign, U=U, dUdt=dUdt, dUdt_analytic=closed_loop_lyapunov_rate(law, w),
        angle=angle, error_angle=error_angle, norm_drift=drift,
        switch_times=tuple(switch_times), nfev=nfev)
