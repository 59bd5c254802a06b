"""Rigid-body attitude kinematics: Euler parameters, classical Rodrigues parameters, conversions.

The parameter rates of the attitude (Eq 2 of Junkins, Rahman & Bang 1991 for the Rodrigues
parameters, and the Euler-parameter kinematics), the conversions between axis-angle, Rodrigues
and quaternion forms, the principal angle and the rotation matrix, used by the attitude laws of
:mod:`slewopt.attitude.laws` (and :mod:`slewopt.attitude`, which re-exports every name here).

Conventions
-----------
*Attitude.* The attitude is the rotation that carries the inertial frame N onto the body frame B,
a rotation by the principal angle ``phi`` about the unit principal axis ``e`` (the same in both
frames). Its Euler parameters (unit quaternion, scalar first, Hamilton product) are
``beta = (beta0, beta_vec) = (cos(phi/2), e sin(phi/2))`` and its classical Rodrigues parameters
(Gibbs vector) are ``q = beta_vec / beta0 = e tan(phi/2)``. A vector with body components
``v_B`` has inertial components ``v_N = R v_B`` with (:func:`rotation_matrix`)::

    R = (beta0^2 - |beta_vec|^2) 1 + 2 beta_vec beta_vec^T + 2 beta0 [beta_vec x]
      = ((1 - q.q) 1 + 2 q q^T + 2 [q x]) / (1 + q.q),

so ``R^T`` is Schaub & Junkins' direction cosine matrix ``[BN]``. With ``w`` in body components
the kinematics are ``beta' = 0.5 beta (x) (0, w)``::

    beta0'    = -0.5 beta_vec . w,
    beta_vec' =  0.5 (beta0 w + beta_vec x w),

and, differentiating ``q = beta_vec / beta0``,
``q' = beta_vec'/beta0 - beta_vec beta0'/beta0^2 = 0.5 (w + q x w) + 0.5 q (q . w)``::

    q' = 0.5 (1 + [q x] + q q^T) w,      2 q1' = w1 - w2 q3 + w3 q2 + q1 (q . w),

which is the paper's Eq 2 component for component (``(q x w)_1 = q2 w3 - q3 w2``). The opposite
("JPL", passive-quaternion) convention flips the sign of the cross terms; Eq 3 (see
:mod:`slewopt.attitude.laws`) cannot tell the two apart because ``q . (q x w) = 0``, so the sign
is pinned by the tests against :class:`scipy.spatial.transform.Rotation`
(``R(t) = R(0) exp([w t x])`` for a constant body rate).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "as_attitude",
    "as_vectors",
    "axis_angle_to_quaternion",
    "axis_angle_to_rodrigues",
    "principal_angle",
    "quaternion_rates",
    "quaternion_to_axis_angle",
    "quaternion_to_rodrigues",
    "rodrigues_rates",
    "rodrigues_to_axis_angle",
    "rodrigues_to_quaternion",
    "rotation_matrix",
]

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def as_vectors(name: str, value: ArrayLike, size: int) -> FloatArray:
    """``value`` as a float array whose last axis has ``size`` entries (else a one-line error
    naming ``name``)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise ValueError(f"{name} = {value!r}: must have last dimension {size}, got shape "
                         f"{arr.shape}")
    return arr


# --------------------------------------------------------------------------------------------
# kinematics
# --------------------------------------------------------------------------------------------


def rodrigues_rates(q: ArrayLike, w: ArrayLike) -> FloatArray:
    """Gibbs-vector kinematics (Eq 2): ``q' = 0.5 (w + q x w + q (q . w))``.

    Parameters
    ----------
    q : array_like, shape (..., 3)
        Classical Rodrigues parameters ``e tan(phi/2)``.
    w : array_like, shape (..., 3)
        Body angular velocity.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    q = as_vectors("q", q, 3)
    w = as_vectors("w", w, 3)
    return 0.5 * (w + np.cross(q, w) + q * np.sum(q * w, axis=-1, keepdims=True))


def quaternion_rates(beta: ArrayLike, w: ArrayLike) -> FloatArray:
    """Euler-parameter kinematics ``beta' = 0.5 beta (x) (0, w)`` (norm-preserving).

    Parameters
    ----------
    beta : array_like, shape (..., 4)
        Euler parameters, scalar first.
    w : array_like, shape (..., 3)
        Body angular velocity.

    Returns
    -------
    ndarray, shape (..., 4)
        ``(-0.5 beta_vec . w, 0.5 (beta0 w + beta_vec x w))``.
    """
    beta = as_vectors("beta", beta, 4)
    w = as_vectors("w", w, 3)
    b0 = beta[..., :1]
    bv = beta[..., 1:]
    d0 = -0.5 * np.sum(bv * w, axis=-1, keepdims=True)
    dv = 0.5 * (b0 * w + np.cross(bv, w))
    return np.concatenate([np.broadcast_to(d0, (*dv.shape[:-1], 1)), dv], axis=-1)


# --------------------------------------------------------------------------------------------
# conversions
# --------------------------------------------------------------------------------------------


def axis_angle_to_quaternion(axis: ArrayLike, angle: ArrayLike) -> FloatArray:
    """Euler parameters ``(cos(phi/2), e sin(phi/2))`` of a rotation by ``angle`` about ``axis``.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Rotation axis (normalized here; must be nonzero).
    angle : array_like, shape (...)
        Principal angle ``phi`` in radians (any value; ``phi`` and ``phi + 2 pi`` give
        ``beta`` and ``-beta``).

    Returns
    -------
    ndarray, shape (..., 4)
    """
    axis = as_vectors("axis", axis, 3)
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    if np.any(n == 0.0) or not np.all(np.isfinite(n)):
        raise ValueError(f"axis = {axis!r}: must be finite and nonzero")
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    e = axis / n
    e, half = np.broadcast_arrays(e, half)
    return np.concatenate([np.cos(half[..., :1]), e * np.sin(half)], axis=-1)


def axis_angle_to_rodrigues(axis: ArrayLike, angle: ArrayLike) -> FloatArray:
    """Gibbs vector ``e tan(phi/2)`` (singular at ``phi = 180 deg``), shape (..., 3)."""
    return quaternion_to_rodrigues(axis_angle_to_quaternion(axis, angle))


def quaternion_to_axis_angle(beta: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Principal axis and angle of Euler parameters.

    Parameters
    ----------
    beta : array_like, shape (..., 4)
        Euler parameters (need not be exactly unit).

    Returns
    -------
    axis : ndarray, shape (..., 3)
        Unit axis ``beta_vec / |beta_vec|`` (``(1, 0, 0)`` where ``beta_vec = 0``).
    angle : ndarray, shape (...)
        ``phi = 2 atan2(|beta_vec|, beta0)`` in ``[0, 2 pi]`` (``> pi`` where ``beta0 < 0``).
    """
    beta = as_vectors("beta", beta, 4)
    bv = beta[..., 1:]
    s = np.linalg.norm(bv, axis=-1)
    angle = 2.0 * np.arctan2(s, beta[..., 0])
    safe = np.where(s > 0.0, s, 1.0)[..., None]
    axis = np.where((s > 0.0)[..., None], bv / safe, np.array([1.0, 0.0, 0.0]))
    return axis, angle


def rodrigues_to_axis_angle(q: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Principal axis and angle ``phi = 2 atan|q|`` in ``[0, pi)`` of a Gibbs vector."""
    return quaternion_to_axis_angle(rodrigues_to_quaternion(q))


def rodrigues_to_quaternion(q: ArrayLike) -> FloatArray:
    """Unit Euler parameters ``(1, q) / sqrt(1 + q.q)`` (the one with ``beta0 > 0``)."""
    q = as_vectors("q", q, 3)
    c = 1.0 / np.sqrt(1.0 + np.sum(q * q, axis=-1, keepdims=True))
    return np.concatenate([c, c * q], axis=-1)


def quaternion_to_rodrigues(beta: ArrayLike) -> FloatArray:
    """Gibbs vector ``q = beta_vec / beta0`` (the same for ``beta`` and ``-beta``).

    Raises
    ------
    ValueError
        Where ``beta0 == 0`` (a 180-degree rotation, the Rodrigues singularity).
    """
    beta = as_vectors("beta", beta, 4)
    if np.any(beta[..., 0] == 0.0):
        raise ValueError("beta0 = 0 (a 180 deg rotation): the Rodrigues parameters are singular")
    return beta[..., 1:] / beta[..., :1]


def _as_quaternion(attitude: FloatArray) -> FloatArray:
    if attitude.shape[-1] == 4:
        return attitude
    return rodrigues_to_quaternion(attitude)


def as_attitude(name: str, value: ArrayLike) -> FloatArray:
    """``value`` as an attitude array: Rodrigues parameters (last axis 3) or a quaternion (4)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] not in (3, 4):
        raise ValueError(f"{name} = {value!r}: must have last dimension 3 (Rodrigues) or 4 "
                         f"(quaternion), got shape {arr.shape}")
    return arr


def principal_angle(attitude: ArrayLike) -> FloatArray:
    """Principal rotation angle of Rodrigues parameters (last dim 3) or Euler parameters (4).

    Returns ``2 atan|q|`` in ``[0, pi)`` or ``2 atan2(|beta_vec|, beta0)`` in ``[0, 2 pi]``; the
    physical attitude error of a quaternion is ``min(phi, 2 pi - phi)``.
    """
    att = as_attitude("attitude", attitude)
    if att.shape[-1] == 3:
        return 2.0 * np.arctan(np.linalg.norm(att, axis=-1))
    return quaternion_to_axis_angle(att)[1]


def rotation_matrix(attitude: ArrayLike) -> FloatArray:
    """Matrix ``R`` with ``v_N = R v_B`` (body to inertial components), shape (..., 3, 3).

    Parameters
    ----------
    attitude : array_like, shape (..., 3) or (..., 4)
        Rodrigues parameters or Euler parameters (normalized here).
    """
    att = as_attitude("attitude", attitude)
    beta = _as_quaternion(att)
    beta = beta / np.linalg.norm(beta, axis=-1, keepdims=True)
    b0 = beta[..., 0][..., None, None]
    bv = beta[..., 1:]
    eye = np.eye(3)
    cross = np.zeros((*bv.shape[:-1], 3, 3))
    cross[..., 0, 1], cross[..., 0, 2] = -bv[..., 2], bv[..., 1]
    cross[..., 1, 0], cross[..., 1, 2] = bv[..., 2], -bv[..., 0]
    cross[..., 2, 0], cross[..., 2, 1] = -bv[..., 1], bv[..., 0]
    vv = np.sum(bv * bv, axis=-1)[..., None, None]
    return (b0**2 - vv) * eye + 2.0 * bv[..., :, None] * bv[..., None, :] + 2.0 * b0 * cross
