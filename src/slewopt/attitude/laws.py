"""Globally stabilizing rigid-body attitude control (Junkins, Rahman & Bang 1991, Eqs 1-4).

Conventions
-----------
*Body.* Principal axes, principal inertias ``I = diag(I1, I2, I3)``, body-frame angular velocity
``w`` and control torque ``u``. Euler's equations (the paper's Eq 1, cyclic in 1-2-3)::

    I1 w1' = (I2 - I3) w2 w3 + u1,   i.e.   I w' = -w x (I w) + u.

*Attitude.* The attitude is the rotation that carries the inertial frame N onto the body frame B,
a rotation by the principal angle ``phi`` about the unit principal axis ``e``, with Euler
parameters (unit quaternion, scalar first, Hamilton product)
``beta = (beta0, beta_vec) = (cos(phi/2), e sin(phi/2))`` and classical Rodrigues parameters
(Gibbs vector) ``q = beta_vec / beta0 = e tan(phi/2)``. With ``w`` in body components the
kinematics are ``beta' = 0.5 beta (x) (0, w)`` and (the paper's Eq 2) its consequence for ``q``::

    beta0'    = -0.5 beta_vec . w,
    beta_vec' =  0.5 (beta0 w + beta_vec x w),
    q'        =  0.5 (1 + [q x] + q q^T) w,      2 q1' = w1 - w2 q3 + w3 q2 + q1 (q . w).

These conventions, their derivation, the parameter rates and the conversions (axis-angle,
Rodrigues, quaternion, :func:`principal_angle`, :func:`rotation_matrix`) live in
:mod:`slewopt.attitude.kinematics`; this module re-exports them.

Rodrigues law (Eqs 3-4)
-----------------------
``U = 0.5 w^T I w + A q^T q``. Along any motion, ``w . (w x I w) = 0`` and
``q . (q x w) = 0`` give::

    dU/dt = w . (u - w x I w) + 2 A q . q' = w . u + A (q . w)(1 + q . q)
          = sum_i w_i [u_i + A q_i (1 + q^T q)]                                   (Eq 3)

for *any* torque ``u``. The law ``u_i = -[k_i w_i + A q_i (1 + q^T q)]`` (Eq 4) gives
``dU/dt = -(k1 w1^2 + k2 w2^2 + k3 w3^2)`` (the scan's ``k3 w3^3`` is a typo: the cube is not
sign-definite and is not what Eq 3 gives). ``U`` is radially unbounded on the Rodrigues domain
(``U -> oo`` as ``phi -> 180 deg``), and ``dU/dt = 0`` forces ``w = 0``, hence ``u = 0``, hence
``q = 0`` (LaSalle): the origin is globally asymptotically stable for every attitude except the
180-degree set, which the motion never reaches (``|q|^2 <= U(0)/A``). The Gibbs vector is
unique for a given attitude, so there is no unwinding; the price is a torque growing as
``A tan(phi/2) / cos^2(phi/2)`` near 180 deg.

Quaternion law
--------------
``U = 0.5 w^T I w + A [(beta0 - 1)^2 + beta_vec . beta_vec]`` (``= 0.5 w^T I w + 2 A (1 - beta0)``
for a unit quaternion). With the kinematics above (no unit-norm assumption is needed)::

    d/dt [(beta0 - 1)^2 + |beta_vec|^2] = 2 (beta0 - 1) beta0' + 2 beta_vec . beta_vec'
                                        = -(beta0 - 1) beta_vec . w + beta0 beta_vec . w
                                        = beta_vec . w,

so ``dU/dt = w . (u + A beta_vec)`` and ``u = -K w - A beta_vec`` gives ``dU/dt = -sum k_i w_i^2``.
This is nonsingular everywhere, but ``beta`` and ``-beta`` are the same attitude: ``beta0 = -1``
is an (unstable) equilibrium of this ``U``, and a body starting past 180 deg is *unwound* the
long way (by ``phi`` rather than ``360 deg - phi``). With ``QuaternionLaw(shortest=True)`` (the
default) the law uses ``s beta_vec`` with the switching sign ``s = sign(beta0)`` and
``U = 0.5 w^T I w + A [(s beta0 - 1)^2 + |beta_vec|^2] = 0.5 w^T I w + 2 A (1 - |beta0|)``, which is
still continuous (it has a ridge at ``beta0 = 0``) and non-increasing; both ``beta = +-1`` are
then minima and the body always takes the short way. The switching surface repels (the torque
pushes the state away from ``beta0 = 0`` on both sides), so there is no sliding; an optional
``hysteresis`` ``h`` switches only when ``s beta0 < -h``, at which instant ``U`` jumps *down* by
``4 A h``, which removes the sensitivity of the pure sign to noise near 180 deg.
:func:`simulate_attitude` integrates the switched system exactly, restarting the integrator at
every switch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slewopt.attitude.kinematics import (
    as_vectors,
    axis_angle_to_quaternion,
    axis_angle_to_rodrigues,
    principal_angle,
    quaternion_rates,
    quaternion_to_axis_angle,
    quaternion_to_rodrigues,
    rodrigues_rates,
    rodrigues_to_axis_angle,
    rodrigues_to_quaternion,
    rotation_matrix,
)

__all__ = [
    "QuaternionLaw",
    "RigidBody",
    "RodriguesLaw",
    "angular_acceleration",
    "axis_angle_to_quaternion",
    "axis_angle_to_rodrigues",
    "closed_loop_lyapunov_rate",
    "lyapunov",
    "lyapunov_rate",
    "positive_scalar",
    "principal_angle",
    "quaternion_rates",
    "quaternion_to_axis_angle",
    "quaternion_to_rodrigues",
    "rodrigues_rates",
    "rodrigues_to_axis_angle",
    "rodrigues_to_quaternion",
    "rotation_matrix",
]

Vec3 = tuple[float, float, float]
FloatArray = NDArray[np.float64]



# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def positive_scalar(owner: str, name: str, value: object) -> float:
    """``value`` as a float, or a one-line error naming ``owner.name`` unless finite and > 0."""
    allowed = "must be a finite real number > 0"
    if isinstance(value, bool | np.bool_):
        raise ValueError(f"{owner}.{name} = {value!r}: {allowed}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} = {value!r}: {allowed}") from None
    if not (math.isfinite(x) and x > 0.0):
        raise ValueError(f"{owner}.{name} = {value!r}: {allowed}")
    return x


def _positive_vec3(owner: str, name: str, value: object) -> Vec3:
    allowed = "must be a finite number > 0 or 3 finite numbers > 0"
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} = {value!r}: {allowed}") from None
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or not np.all(arr > 0.0):
        raise ValueError(f"{owner}.{name} = {value!r}: {allowed}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


# --------------------------------------------------------------------------------------------
# body and laws
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RigidBody:
    """A rigid body in principal axes.

    Parameters
    ----------
    inertia : array_like, shape (3,) or scalar
        Principal moments of inertia ``(I1, I2, I3)``, each finite and > 0 (a scalar means a
        spherical body). Stored as a tuple of floats. The triangle inequalities of a physical body
        (``I1 + I2 >= I3`` etc.) are not enforced.

    Raises
    ------
    ValueError
        If an inertia is not finite and positive or the shape is not (3,).
    """

    inertia: Vec3

    def __post_init__(self) -> None:
        object.__setattr__(self, "inertia", _positive_vec3("RigidBody", "inertia", self.inertia))

    @property
    def moments(self) -> FloatArray:
        """Principal inertias as an array, shape (3,)."""
        return np.array(self.inertia)

    def kinetic_energy(self, w: ArrayLike) -> FloatArray:
        """Rotational kinetic energy ``0.5 w^T I w``, shape ``w.shape[:-1]``."""
        w = as_vectors("w", w, 3)
        return 0.5 * np.sum(self.moments * w * w, axis=-1)

    def angular_momentum(self, w: ArrayLike) -> FloatArray:
        """Angular momentum ``I w`` in body components, shape ``w.shape``."""
        return self.moments * as_vectors("w", w, 3)


@dataclass(frozen=True)
class RodriguesLaw:
    """The Rodrigues-parameter law of Eq 4, ``u_i = -[k_i w_i + A q_i (1 + q^T q)]``.

    Parameters
    ----------
    A : float
        Attitude gain (weight of ``q^T q`` in ``U``), > 0.
    k : array_like, shape (3,) or scalar
        Rate gains ``(k1, k2, k3)``, each > 0. Stored as a tuple of floats.

    Raises
    ------
    ValueError
        If ``A`` or a ``k_i`` is not finite and positive.
    """

    A: float
    k: Vec3

    def __post_init__(self) -> None:
        object.__setattr__(self, "A", positive_scalar("RodriguesLaw", "A", self.A))
        object.__setattr__(self, "k", _positive_vec3("RodriguesLaw", "k", self.k))

    def restoring(self, q: ArrayLike) -> FloatArray:
        """The attitude term ``g = A q (1 + q.q)`` of Eqs 3-4 (``dU/dt = w . (u + g)``)."""
        q = as_vectors("q", q, 3)
        return self.A * q * (1.0 + np.sum(q * q, axis=-1, keepdims=True))

    def torque(self, q: ArrayLike, w: ArrayLike) -> FloatArray:
        """Control torque ``u = -k w - A q (1 + q.q)`` (Eq 4), broadcast over leading axes.

        Parameters
        ----------
        q : array_like, shape (..., 3)
            Classical Rodrigues parameters.
        w : array_like, shape (..., 3)
            Body angular velocity.

        Returns
        -------
        ndarray, shape (..., 3)
        """
        return -np.array(self.k) * as_vectors("w", w, 3) - self.restoring(q)


@dataclass(frozen=True)
class QuaternionLaw:
    """The Euler-parameter law ``u = -K w - A s beta_vec`` (``s = 1`` or the switching sign).

    Parameters
    ----------
    A : float
        Attitude gain, > 0: ``U = 0.5 w^T I w + A [(s beta0 - 1)^2 + |beta_vec|^2]``.
    k : array_like, shape (3,) or scalar
        Rate gains ``K = diag(k1, k2, k3)``, each > 0. Stored as a tuple of floats.
    shortest : bool
        ``True`` (default): ``s = sign(beta0)`` (with hysteresis, see below), so ``beta = +-1``
        are both targets and the body rotates the short way (no unwinding). ``False``: ``s = 1``,
        the smooth law whose only stable equilibrium is ``beta = +1`` (a body past 180 deg is
        unwound the long way).
    hysteresis : float
        In ``[0, 1)``; with ``shortest`` the sign flips only when ``s beta0 < -hysteresis``.
        The memoryless :meth:`torque` ignores it unless given the sign.

    Raises
    ------
    ValueError
        If ``A`` or a ``k_i`` is not finite and positive, or ``hysteresis`` is outside [0, 1).
    """

    A: float
    k: Vec3
    shortest: bool = True
    hysteresis: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "A", positive_scalar("QuaternionLaw", "A", self.A))
        object.__setattr__(self, "k", _positive_vec3("QuaternionLaw", "k", self.k))
        if not isinstance(self.shortest, bool | np.bool_):
            raise ValueError(f"QuaternionLaw.shortest = {self.shortest!r}: must be True or False")
        object.__setattr__(self, "shortest", bool(self.shortest))
        h = self.hysteresis
        try:
            hf = float(h)
        except (TypeError, ValueError):
            hf = math.nan
        if isinstance(h, bool | np.bool_) or not (0.0 <= hf < 1.0):
            raise ValueError(f"QuaternionLaw.hysteresis = {h!r}: must be a number in [0, 1)")
        object.__setattr__(self, "hysteresis", hf)

    def sign(self, beta: ArrayLike) -> FloatArray:
        """Memoryless switching sign: ``sign(beta0)`` (``+1`` at 0) if ``shortest``, else ``1``."""
        beta = as_vectors("beta", beta, 4)
        if not self.shortest:
            return np.ones(beta.shape[:-1])
        return np.where(beta[..., 0] < 0.0, -1.0, 1.0)

    def _s(self, beta: FloatArray, sign: ArrayLike | None) -> FloatArray:
        if sign is None:
            return self.sign(beta)
        s = np.asarray(sign, dtype=float)
        if not np.all(np.abs(s) == 1.0):
            raise ValueError(f"sign = {sign!r}: every entry must be +1 or -1")
        if not self.shortest and np.any(s != 1.0):
            raise ValueError(f"sign = {sign!r}: must be +1 for QuaternionLaw(shortest=False)")
        return np.broadcast_to(s, beta.shape[:-1])

    def restoring(self, beta: ArrayLike, sign: ArrayLike | None = None) -> FloatArray:
        """The attitude term ``g = A s beta_vec`` (``dU/dt = w . (u + g)``), shape (..., 3)."""
        beta = as_vectors("beta", beta, 4)
        return self.A * self._s(beta, sign)[..., None] * beta[..., 1:]

    def torque(self, beta: ArrayLike, w: ArrayLike, sign: ArrayLike | None = None) -> FloatArray:
        """Control torque ``u = -K w - A s beta_vec``, broadcast over leading axes.

        Parameters
        ----------
        beta : array_like, shape (..., 4)
            Euler parameters ``(beta0, beta1, beta2, beta3)``.
        w : array_like, shape (..., 3)
            Body angular velocity.
        sign : array_like of +-1, optional
            The switching sign ``s``; default :meth:`sign` (memoryless, no hysteresis).

        Returns
        -------
        ndarray, shape (..., 3)
        """
        return -np.array(self.k) * as_vectors("w", w, 3) - self.restoring(beta, sign)


Law = RodriguesLaw | QuaternionLaw


# --------------------------------------------------------------------------------------------
# dynamics
# --------------------------------------------------------------------------------------------


def angular_acceleration(body: RigidBody, w: ArrayLike, u: ArrayLike = 0.0) -> FloatArray:
    """Euler's equations (Eq 1): ``w' = I^-1 (-w x I w + u)``.

    Parameters
    ----------
    body : RigidBody
    w : array_like, shape (..., 3)
        Body angular velocity.
    u : array_like, shape (..., 3) or scalar
        Body control torque (default 0: torque-free).

    Returns
    -------
    ndarray, shape (..., 3)
        ``(((I2 - I3) w2 w3 + u1) / I1, ...)``.
    """
    w = as_vectors("w", w, 3)
    I = body.moments
    return (np.cross(I * w, w) + np.asarray(u, dtype=float)) / I


# --------------------------------------------------------------------------------------------
# Lyapunov function
# --------------------------------------------------------------------------------------------


def _check_law_attitude(law: Law, attitude: FloatArray) -> None:
    if not isinstance(law, RodriguesLaw | QuaternionLaw):
        raise ValueError(f"law = {law!r}: must be a RodriguesLaw or a QuaternionLaw")
    size = 3 if isinstance(law, RodriguesLaw) else 4
    if attitude.ndim == 0 or attitude.shape[-1] != size:
        raise ValueError(f"attitude: {type(law).__name__} needs last dimension {size}, got shape "
                         f"{attitude.shape}")


def lyapunov(
    body: RigidBody,
    law: Law,
    attitude: ArrayLike,
    w: ArrayLike,
    sign: ArrayLike | None = None,
) -> FloatArray:
    """Lyapunov function ``U`` of a law.

    ``RodriguesLaw``: ``U = 0.5 w^T I w + A q^T q``. ``QuaternionLaw``:
    ``U = 0.5 w^T I w + A [(s beta0 - 1)^2 + |beta_vec|^2]``.

    Parameters
    ----------
    body : RigidBody
    law : RodriguesLaw or QuaternionLaw
    attitude : array_like, shape (..., 3) or (..., 4)
        ``q`` for a Rodrigues law, ``beta`` for a quaternion law.
    w : array_like, shape (..., 3)
    sign : array_like of +-1, optional
        Quaternion law only: the switching sign (default ``law.sign(beta)``).

    Returns
    -------
    ndarray, shape (...)
    """
    att = np.asarray(attitude, dtype=float)
    _check_law_attitude(law, att)
    T = body.kinetic_energy(w)
    if isinstance(law, RodriguesLaw):
        return T + law.A * np.sum(att * att, axis=-1)
    s = law._s(att, sign)
    return T + law.A * ((s * att[..., 0] - 1.0) ** 2 + np.sum(att[..., 1:] ** 2, axis=-1))


def lyapunov_rate(
    body: RigidBody,
    law: Law,
    attitude: ArrayLike,
    w: ArrayLike,
    u: ArrayLike,
    sign: ArrayLike | None = None,
) -> FloatArray:
    """``dU/dt`` for an arbitrary torque ``u`` (Eq 3): ``w . (u + g)``.

    ``g = A q (1 + q.q)`` for a Rodrigues law, ``g = A s beta_vec`` for a quaternion law. The
    body enters only through the cancelled gyroscopic term; it is an argument for symmetry
    with :func:`lyapunov`.

    Returns
    -------
    ndarray, shape (...)
    """
    del body  # w . (w x I w) = 0
    att = np.asarray(attitude, dtype=float)
    _check_law_attitude(law, att)
    g = law.restoring(att) if isinstance(law, RodriguesLaw) else law.restoring(att, sign)
    w = as_vectors("w", w, 3)
    return np.sum(w * (np.asarray(u, dtype=float) + g), axis=-1)


def closed_loop_lyapunov_rate(law: Law, w: ArrayLike) -> FloatArray:
    """The closed-loop ``dU/dt = -(k1 w1^2 + k2 w2^2 + k3 w3^2)`` (Eq 4), shape (...)."""
    w = as_vectors("w", w, 3)
    return -np.sum(np.array(law.k) * w * w, axis=-1)
