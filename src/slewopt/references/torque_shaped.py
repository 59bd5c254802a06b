"""Torque-shaped near-minimum-time reference maneuver (Junkins, Rahman & Bang 1991, Eqs 12-16).

The reference torque is ``u_ref(t) = sgn(theta_f - theta_o) u_max f(dt, tf, t)`` with the
*smooth sign function* ``f`` (Eq 13): a bang-bang profile whose three switches (on, reversal,
off) are replaced by cubic "smoothstep" blends ``h(s) = s^2 (3 - 2 s)`` of width ``dt = alpha tf``
(``2 dt`` for the reversal)::

    f = h(t/dt)                          0  <= t <= dt
    f = 1                                dt <= t <= t1 = tf/2 - dt
    f = 1 - 2 h((t - t1) / (2 dt))       t1 <= t <= t2 = tf/2 + dt
    f = -1                               t2 <= t <= t3 = tf - dt
    f = -1 + h((t - t3) / dt)            t3 <= t <= tf
    f = 0                                otherwise

``f`` and ``f'`` are continuous everywhere (``h'(0) = h'(1) = 0``); ``alpha = 0`` is the rigid
bang-bang profile. Integrating twice (done here in closed form) gives Eq 15,

    theta_f - theta_o = (u_max / I) (1/4 - alpha/2 + alpha^2/10) tf^2,    0 <= alpha < 1/4,

and Eq 16 is its inversion for ``tf``.

Implementation note: ``f`` is written as a superposition of three shifted, scaled smoothsteps,
``f(t) = H(t; 0, dt) - 2 H(t; t1, 2 dt) + H(t; t3, dt)`` with
``H(t; a, w) = h(clip((t-a)/w, 0, 1))``, so its first and second integrals are
superpositions of the (piecewise polynomial, exact) integrals of one smoothstep; see
:func:`smooth_sign_integral` and :func:`smooth_sign_double_integral`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slewopt.references.blended import ALPHA_MAX as BLEND_ALPHA_MAX
from slewopt.references.blended import (
    BlendedSwitchProfile,
    blended_sign,
    check_alpha,
    check_angle,
)
from slewopt.references.profile import (
    FloatOrArray,
    Segment,
    as_output,
    as_time_array,
    require_positive,
)

__all__ = [
    "ALPHA_MAX",
    "BangBangProfile",
    "TorqueShapedProfile",
    "maneuver_time",
    "shape_factor",
    "smooth_sign",
    "smooth_sign_double_integral",
    "smooth_sign_integral",
    "solve_eq15",
]

ALPHA_MAX = BLEND_ALPHA_MAX
"""Exclusive upper bound of the shaping parameter: ``0 <= alpha <= 1/4``."""

_SHAPE_AT_ALPHA_MAX = 21.0 / 160.0  # shape_factor(1/4), the least over admissible alpha
_SHAPE_BANG_BANG = 0.25  # shape_factor(0)
_ROUND_OFF = 1e-12  # relative slack when deciding that a solved alpha is bang-bang (0)


# --------------------------------------------------------------------------------- validation



# ------------------------------------------------------------------ smoothstep and integrals
def _smoothstep(t: NDArray[np.float64], a: float, w: float, order: int) -> NDArray[np.float64]:
    """``order``-fold integral from ``-inf`` (in fact from ``a``) of ``h(clip((t-a)/w, 0, 1))``.

    ``order = 0``: ``h(s)``; ``1``: ``w (s^3 - s^4/2) + e``;
    ``2``: ``w^2 (s^4/4 - s^5/10) + w e / 2 + e^2 / 2``, where ``s = clip((t-a)/w, 0, 1)`` and
    ``e = max(t - a - w, 0)`` is the time past the end of the blend. ``w = 0`` gives the limits
    (Heaviside step, ramp, half-parabola).
    """
    d = t - a
    if w > 0.0:
        with np.errstate(over="ignore"):
            s = np.clip(d / w, 0.0, 1.0)
    else:
        s = (d >= 0.0).astype(float)
    if order == 0:
        return s * s * (3.0 - 2.0 * s)
    e = np.maximum(d - w, 0.0)
    if order == 1:
        return w * s**3 * (1.0 - 0.5 * s) + e
    return w * w * s**4 * (0.25 - 0.1 * s) + 0.5 * w * e + 0.5 * e * e





def smooth_sign(t: ArrayLike, alpha: float, tf: float) -> FloatOrArray:
    """The smooth sign function ``f(dt, tf, t)`` of Eq 13, with ``dt = alpha tf``.

    Parameters
    ----------
    t : array_like
        Time(s) [s]; ``+-inf`` allowed.
    alpha : float
        Shaping parameter, ``0 <= alpha <= 1/4`` (``0`` is the bang-bang sign function).
    tf : float
        Maneuver time [s], ``> 0``.

    Returns
    -------
    float or ndarray
        ``f`` in ``[-1, 1]``, shaped like ``t``; ``0`` for ``t < 0`` and ``t > tf``.

    Raises
    ------
    ValueError
        For inadmissible ``alpha`` or ``tf``, or NaN in ``t``.

    Notes
    -----
    For ``alpha = 0`` the jumps are resolved as ``f(0) = 1``, ``f(tf/2) = -1``, ``f(tf) = 0``.
    """
    a = check_alpha(alpha)
    T = require_positive("tf", tf)
    tt, scalar = as_time_array(t)
    return as_output(blended_sign(_smoothstep, tt, a, T, 0), scalar)


def smooth_sign_integral(t: ArrayLike, alpha: float, tf: float) -> FloatOrArray:
    """Closed-form ``F(t) = int_0^t f(tau) dtau`` [s].

    With ``dt = alpha tf``, ``t1 = tf/2 - dt``, the first half is (``s`` the local normalized
    time of each blend)::

        F = dt (s^3 - s^4/2),                   s = t/dt,             0  <= t <= dt
        F = t - dt/2,                                                 dt <= t <= t1
        F = tf/2 - 3 dt/2 + 2 dt (s - 2 s^3 + s^4),  s = (t-t1)/(2 dt),  t1 <= t <= tf/2

    and ``F(t) = F(tf - t)`` on the second half; ``F = 0`` outside ``[0, tf]``. The peak is
    ``F(tf/2) = tf/2 - 7 dt/8``.

    Parameters
    ----------
    t : array_like
        Time(s) [s]; ``+-inf`` allowed.
    alpha : float
        Shaping parameter, ``0 <= alpha <= 1/4``.
    tf : float
        Maneuver time [s], ``> 0``.

    Returns
    -------
    float or ndarray
        ``F(t)``, shaped like ``t``.

    Raises
    ------
    ValueError
        For inadmissible ``alpha`` or ``tf``, or NaN in ``t``.
    """
    a = check_alpha(alpha)
    T = require_positive("tf", tf)
    tt, scalar = as_time_array(t)
    return as_output(blended_sign(_smoothstep, tt, a, T, 1), scalar)


def smooth_sign_double_integral(t: ArrayLike, alpha: float, tf: float) -> FloatOrArray:
    """Closed-form ``G(t) = int_0^t int_0^tau f(sigma) dsigma dtau`` [s^2].

    With ``dt = alpha tf``, ``t1 = tf/2 - dt``, the first half is::

        G = dt^2 (s^4/4 - s^5/10),              s = t/dt,           0  <= t <= dt
        G = t^2/2 - dt t/2 + 3 dt^2/20,                             dt <= t <= t1
        G = G(t1) + F(t1) (t - t1) + 4 dt^2 (s^2/2 - s^4/2 + s^5/5),
                                                s = (t-t1)/(2 dt),  t1 <= t <= tf/2

    with ``F(t1) = tf/2 - 3 dt/2``, and ``G(t) = G(tf) - G(tf - t)`` on the second half;
    ``G = 0`` for ``t <= 0`` and ``G = G(tf)`` for ``t >= tf``, where (Eq 15)
    ``G(tf) = (1/4 - alpha/2 + alpha^2/10) tf^2``.

    Parameters
    ----------
    t : array_like
        Time(s) [s]; ``+-inf`` allowed.
    alpha : float
        Shaping parameter, ``0 <= alpha <= 1/4``.
    tf : float
        Maneuver time [s], ``> 0``.

    Returns
    -------
    float or ndarray
        ``G(t)``, shaped like ``t``.

    Raises
    ------
    ValueError
        For inadmissible ``alpha`` or ``tf``, or NaN in ``t``.
    """
    a = check_alpha(alpha)
    T = require_positive("tf", tf)
    tt, scalar = as_time_array(t)
    return as_output(blended_sign(_smoothstep, tt, a, T, 2), scalar)


# ------------------------------------------------------------------------------ Eqs 15 and 16
def shape_factor(alpha: float) -> float:
    """Eq 15 factor ``1/4 - alpha/2 + alpha^2/10`` (``= G(tf) / tf^2``).

    Decreases from ``1/4`` (bang-bang, ``alpha = 0``) to ``21/160`` at ``alpha = 1/4``.

    Parameters
    ----------
    alpha : float
        Shaping parameter, ``0 <= alpha <= 1/4``.

    Returns
    -------
    float
        The factor.

    Raises
    ------
    ValueError
        For inadmissible ``alpha``.
    """
    a = check_alpha(alpha)
    return 0.25 - 0.5 * a + 0.1 * a * a


def maneuver_time(angle: float, u_max: float, inertia: float, alpha: float) -> float:
    """Eq 16: maneuver time ``tf = sqrt(|angle| I / (u_max (1/4 - alpha/2 + alpha^2/10)))``.

    Parameters
    ----------
    angle : float
        Slew ``theta_f - theta_o`` [rad], nonzero; only ``|angle|`` matters.
    u_max : float
        Torque bound [N m], ``> 0``.
    inertia : float
        Rigid inertia [kg m^2], ``> 0``.
    alpha : float
        Shaping parameter, ``0 <= alpha <= 1/4``.

    Returns
    -------
    float
        ``tf`` [s]; ``alpha = 0`` gives the bang-bang time ``2 sqrt(I |angle| / u_max)``.

    Raises
    ------
    ValueError
        For any inadmissible parameter.
    """
    th = abs(check_angle(angle))
    um = require_positive("u_max", u_max)
    ii = require_positive("inertia", inertia)
    return math.sqrt(th * ii / (um * shape_factor(alpha)))


def solve_eq15(
    *,
    alpha: float | None = None,
    tf: float | None = None,
    angle: float | None = None,
    accel: float | None = None,
) -> float:
    """Solve Eq 15, ``|angle| = accel (1/4 - alpha/2 + alpha^2/10) tf^2``, for the missing one.

    Exactly three of the four keywords must be given; the fourth is returned.

    Parameters
    ----------
    alpha : float, optional
        Shaping parameter, ``0 <= alpha <= 1/4``.
    tf : float, optional
        Maneuver time [s], ``> 0``.
    angle : float, optional
        Slew [rad], nonzero, either sign (only ``|angle|`` enters; a solved angle is ``>= 0``).
    accel : float, optional
        ``u_max / I`` [rad/s^2], ``> 0``.

    Returns
    -------
    float
        The missing quantity: ``alpha`` (the root of the quadratic in ``[0, 1/4]``; the other
        root exceeds 2), ``tf`` (Eq 16), ``|angle|`` or ``accel``.

    Raises
    ------
    ValueError
        If not exactly three are given, a given one is inadmissible, or no ``alpha`` in
        ``[0, 1/4]`` fits: ``tf`` shorter than the bang-bang time ``2 sqrt(|angle|/accel)``, or
        ``tf`` so long that it would need ``alpha > 1/4``.
    """
    given = {"alpha": alpha, "tf": tf, "angle": angle, "accel": accel}
    missing = [k for k, v in given.items() if v is None]
    if len(missing) != 1:
        raise ValueError(
            "solve_eq15 needs exactly three of alpha, tf, angle, accel (the fourth is solved "
            f"for); missing: {missing or 'none'}"
        )
    unknown = missing[0]
    a = check_alpha(alpha) if alpha is not None else math.nan
    T = require_positive("tf", tf) if tf is not None else math.nan
    th = abs(check_angle(angle)) if angle is not None else math.nan
    acc = require_positive("accel", accel) if accel is not None else math.nan
    if unknown == "tf":
        return math.sqrt(th / (acc * shape_factor(a)))
    if unknown == "angle":
        return acc * shape_factor(a) * T * T
    if unknown == "accel":
        return th / (shape_factor(a) * T * T)
    # alpha: alpha^2/10 - alpha/2 + (1/4 - c) = 0  <=>  alpha^2 - 5 alpha + (5/2 - 10 c) = 0,
    # c = |angle| / (accel tf^2). Small root written without cancellation.
    c = th / (acc * T * T)
    tf_bb = 2.0 * math.sqrt(th / acc)
    if c > _SHAPE_BANG_BANG * (1.0 + _ROUND_OFF):
        raise ValueError(
            f"no admissible alpha: tf={T!r} s is shorter than the bang-bang (minimum) time "
            f"{tf_bb!r} s for |angle|={th!r}, accel={acc!r}"
        )
    if c < _SHAPE_AT_ALPHA_MAX * (1.0 - _ROUND_OFF):
        tf_hi = math.sqrt(th / (acc * _SHAPE_AT_ALPHA_MAX))
        raise ValueError(
            f"no admissible alpha: tf={T!r} s would need alpha > 1/4; for |angle|={th!r}, "
            f"accel={acc!r} tf must lie in [{tf_bb!r}, {tf_hi!r}] s"
        )
    c = min(max(c, _SHAPE_AT_ALPHA_MAX), _SHAPE_BANG_BANG)
    a = (5.0 - 20.0 * c) / (5.0 + math.sqrt(15.0 + 40.0 * c))
    return min(max(0.0, a), ALPHA_MAX)


# ----------------------------------------------------------------------------------- profiles
@dataclass(frozen=True)
class TorqueShapedProfile(BlendedSwitchProfile):
    """Near-minimum-time torque-shaped reference (Eqs 12-16).

    ``tf`` is computed from Eq 16; the rigid reference is
    ``theta = theta_o + sgn(angle) (u_max/I) G(t)``, ``rate = sgn(angle) (u_max/I) F(t)``,
    ``accel = sgn(angle) (u_max/I) f(t)``.

    Parameters
    ----------
    angle : float
        Slew ``theta_f - theta_o`` [rad], nonzero, either sign.
    u_max : float
        Torque bound [N m], ``> 0``.
    inertia : float
        Design rigid inertia [kg m^2], ``> 0``.
    alpha : float
        Shaping parameter, ``0 <= alpha <= 1/4`` (``dt = alpha tf``).
    start : float, optional
        Initial angle ``theta_o`` [rad]; default ``0``.

    Attributes
    ----------
    tf : float
        Maneuver time [s] (Eq 16).
    name : str
        ``"torque-shaped"``.

    Raises
    ------
    ValueError
        For any inadmissible parameter.
    """

    name: str = field(default="torque-shaped", init=False)

    _step = staticmethod(_smoothstep)
    _maneuver_time = staticmethod(maneuver_time)

    def segments(self) -> tuple[Segment, ...]:
        """The five cubic pieces of Eq 13 (three when ``alpha = 0``), scaled by the torque."""
        k = self.direction * self.u_max
        dt = self.delta_t
        _, _, t1, t2, t3, tf = self.breakpoints
        if dt == 0.0:
            return (Segment(0.0, t1, (k,)), Segment(t1, tf, (-k,)))
        pieces = [
            Segment(0.0, dt, (0.0, 0.0, 3 * k / dt**2, -2 * k / dt**3)),
            Segment(t1, t2, (k, 0.0, -1.5 * k / dt**2, 0.5 * k / dt**3)),
            Segment(t3, tf, (-k, 0.0, 3 * k / dt**2, -2 * k / dt**3)),
        ]
        if t1 > dt:
            pieces.append(Segment(dt, t1, (k,)))
        if t3 > t2:
            pieces.append(Segment(t2, t3, (-k,)))
        return tuple(sorted(pieces, key=lambda s: s.t0))

@dataclass(frozen=True)
class BangBangProfile(TorqueShapedProfile):
    """Rigid minimum-time bang-bang reference: the ``alpha = 0`` torque-shaped profile.

    ``u = +-u_max`` on ``[0, tf/2)`` and ``-+u_max`` on ``[tf/2, tf)``, zero after, with
    ``tf = 2 sqrt(I |angle| / u_max)``.

    Parameters
    ----------
    angle : float
        Slew ``theta_f - theta_o`` [rad], nonzero, either sign.
    u_max : float
        Torque bound [N m], ``> 0``.
    inertia : float
        Design rigid inertia [kg m^2], ``> 0``.
    start : float, optional
        Initial angle ``theta_o`` [rad]; default ``0``.

    Attributes
    ----------
    tf : float
        Maneuver time [s].
    alpha : float
        Always ``0.0``.
    name : str
        ``"bang-bang"``.
    """

    alpha: float = field(default=0.0, init=False)
    name: str = field(default="bang-bang", init=False)

    @property
    def switch_time(self) -> float:
        """Time of the single torque reversal, ``tf / 2`` [s]."""
        return 0.5 * self.tf
