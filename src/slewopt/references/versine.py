"""Versine-smoothed bang-bang reference maneuver.

Same layout as the paper's torque-shaped profile (:mod:`slewopt.references.torque_shaped`), but
the three switches of the bang-bang sign function are replaced by *versine* (``1 - cos``) blends
``v(s) = (1 - cos(pi s)) / 2 = sin^2(pi s / 2)`` instead of cubic smoothsteps. With
``dt = alpha tf``, ``t1 = tf/2 - dt``, ``t2 = tf/2 + dt``, ``t3 = tf - dt``::

    f = (1 - cos(pi t / dt)) / 2                0  <= t <= dt
    f = 1                                       dt <= t <= t1
    f = cos(pi (t - t1) / (2 dt))               t1 <= t <= t2    (= 1 - 2 v((t - t1)/(2 dt)))
    f = -1                                      t2 <= t <= t3
    f = -(1 + cos(pi (t - t3) / dt)) / 2        t3 <= t <= tf    (= -1 + v((t - t3)/dt))
    f = 0                                       otherwise

``f`` and ``f'`` are continuous (``v'(0) = v'(1) = 0``; ``f''`` jumps at the breakpoints), and
``alpha = 0`` is the rigid bang-bang profile.

Closed-form integrals. Written as a superposition of shifted, scaled versine steps,
``f(t) = V(t; 0, dt) - 2 V(t; t1, 2 dt) + V(t; t3, dt)``, ``V(t; a, w) = v(clip((t-a)/w, 0, 1))``,
each step integrates exactly (``s = clip((t-a)/w, 0, 1)``, ``e = max(t - a - w, 0)``)::

    int  V = w (s/2 - sin(pi s) / (2 pi)) + e
    iint V = w^2 (s^2/4 - sin^2(pi s / 2) / pi^2) + w e / 2 + e^2 / 2

Evaluating the double integral at ``tf`` (the ends of the three blends contribute
``w^2 (1/4 - 1/pi^2)`` each, weighted 1, -2 x 4, 1) gives the shape factor

    theta_f - theta_o = (u_max / I) c(alpha) tf^2,
    c(alpha) = 1/4 - alpha/2 + (6/pi^2 - 1/2) alpha^2,       0 <= alpha <= 1/4,

(compare Eq 15's ``1/4 - alpha/2 + alpha^2/10`` for the cubic blends: ``6/pi^2 - 1/2 = 0.10793``).
``c`` decreases from ``1/4`` at ``alpha = 0`` to ``c(1/4) = 1/8 + (6/pi^2 - 1/2)/16 = 0.131745``,
so ``tf = sqrt(|angle| I / (u_max c(alpha)))``.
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
    "VERSINE_ALPHA_MAX",
    "VERSINE_QUADRATIC_COEFF",
    "VersineProfile",
    "versine_maneuver_time",
    "versine_shape_factor",
    "versine_sign",
    "versine_sign_double_integral",
    "versine_sign_integral",
]

VERSINE_ALPHA_MAX = BLEND_ALPHA_MAX
"""Upper bound of the blend parameter, included: ``0 <= alpha <= 1/4``."""

VERSINE_QUADRATIC_COEFF = 6.0 / math.pi**2 - 0.5
"""Coefficient of ``alpha^2`` in the versine shape factor, ``6/pi^2 - 1/2 = 0.107927...``."""

_PI = math.pi


# --------------------------------------------------------------------------------- validation



# ------------------------------------------------------------------ versine step and integrals
def _vstep(t: NDArray[np.float64], a: float, w: float, order: int) -> NDArray[np.float64]:
    """``order``-fold integral (from ``a``) of ``v(clip((t-a)/w, 0, 1))``, ``v = sin^2(pi s/2)``.

    ``w = 0`` gives the limits (Heaviside step, ramp, half-parabola).
    """
    d = t - a
    if w > 0.0:
        with np.errstate(over="ignore", invalid="ignore"):
            s = np.clip(d / w, 0.0, 1.0)
    else:
        s = (d >= 0.0).astype(float)
    half_sin = np.sin(0.5 * _PI * s)
    if order == 0:
        return half_sin * half_sin
    e = np.maximum(d - w, 0.0)
    if order == 1:
        return w * (0.5 * s - np.sin(_PI * s) / (2.0 * _PI)) + e
    return w * w * (0.25 * s * s - half_sin * half_sin / _PI**2) + 0.5 * w * e + 0.5 * e * e





def versine_sign(t: ArrayLike, alpha: float, tf: float) -> FloatOrArray:
    """The versine-smoothed sign function ``f(t)`` (module docstring), ``dt = alpha tf``.

    Parameters
    ----------
    t : array_like
        Time(s) [s]; ``+-inf`` allowed.
    alpha : float
        Blend parameter, ``0 <= alpha <= 1/4`` (``0`` is the bang-bang sign function).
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
    return as_output(blended_sign(_vstep, tt, a, T, 0), scalar)


def versine_sign_integral(t: ArrayLike, alpha: float, tf: float) -> FloatOrArray:
    """Closed-form ``F(t) = int_0^t f(tau) dtau`` [s].

    With ``dt = alpha tf``, ``t1 = tf/2 - dt``, on the first half::

        F = dt (s/2 - sin(pi s)/(2 pi)),              s = t/dt,             0  <= t <= dt
        F = t - dt/2,                                                       dt <= t <= t1
        F = tf/2 - 3 dt/2 + (2 dt/pi) sin(pi s),      s = (t-t1)/(2 dt),   t1 <= t <= tf/2

    and ``F(t) = F(tf - t)`` on the second half; ``F = 0`` outside ``[0, tf]``. The peak is
    ``F(tf/2) = tf/2 - (3/2 - 2/pi) dt``.

    Parameters
    ----------
    t : array_like
        Time(s) [s]; ``+-inf`` allowed.
    alpha : float
        Blend parameter, ``0 <= alpha <= 1/4``.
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
    return as_output(blended_sign(_vstep, tt, a, T, 1), scalar)


def versine_sign_double_integral(t: ArrayLike, alpha: float, tf: float) -> FloatOrArray:
    """Closed-form ``G(t) = int_0^t int_0^tau f(sigma) dsigma dtau`` [s^2].

    With ``dt = alpha tf``, ``t1 = tf/2 - dt``, on the first half::

        G = dt^2 (s^2/4 - sin^2(pi s/2)/pi^2),      s = t/dt,            0  <= t <= dt
        G = t^2/2 - dt t/2 + dt^2 (1/4 - 1/pi^2),                        dt <= t <= t1
        G = G(t1) + F(t1) (t - t1) + (8 dt^2/pi^2) sin^2(pi s/2),
                                                    s = (t-t1)/(2 dt),   t1 <= t <= tf/2

    with ``F(t1) = tf/2 - 3 dt/2``, and ``G(t) = G(tf) - G(tf - t)`` on the second half;
    ``G = 0`` for ``t <= 0`` and ``G = G(tf) = c(alpha) tf^2`` for ``t >= tf``
    (:func:`versine_shape_factor`).

    Parameters
    ----------
    t : array_like
        Time(s) [s]; ``+-inf`` allowed.
    alpha : float
        Blend parameter, ``0 <= alpha <= 1/4``.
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
    return as_output(blended_sign(_vstep, tt, a, T, 2), scalar)


# ---------------------------------------------------------------------- shape factor and tf
def versine_shape_factor(alpha: float) -> float:
    """Shape factor ``c(alpha) = 1/4 - alpha/2 + (6/pi^2 - 1/2) alpha^2 = G(tf) / tf^2``.

    Decreases from ``1/4`` (bang-bang) to ``1/8 + (6/pi^2 - 1/2)/16 = 0.131745...`` at
    ``alpha = 1/4``.

    Parameters
    ----------
    alpha : float
        Blend parameter, ``0 <= alpha <= 1/4``.

    Returns
    -------
    float
        ``c(alpha)``.

    Raises
    ------
    ValueError
        For inadmissible ``alpha``.
    """
    a = check_alpha(alpha)
    return 0.25 - 0.5 * a + VERSINE_QUADRATIC_COEFF * a * a


def versine_maneuver_time(angle: float, u_max: float, inertia: float, alpha: float) -> float:
    """Maneuver time ``tf = sqrt(|angle| I / (u_max c(alpha)))`` of the versine profile.

    Parameters
    ----------
    angle : float
        Slew ``theta_f - theta_o`` [rad], nonzero; only ``|angle|`` matters.
    u_max : float
        Torque bound [N m], ``> 0``.
    inertia : float
        Rigid inertia [kg m^2], ``> 0``.
    alpha : float
        Blend parameter, ``0 <= alpha <= 1/4``.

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
    return math.sqrt(th * ii / (um * versine_shape_factor(alpha)))


# ------------------------------------------------------------------------------------ profile
@dataclass(frozen=True)
class VersineProfile(BlendedSwitchProfile):
    """Bang-bang reference with versine-blended switches (module docstring).

    ``tf`` solves ``|angle| = (u_max/I) c(alpha) tf^2``; the rigid reference is
    ``theta = theta_o + sgn(angle) (u_max/I) G(t)``, ``rate = sgn(angle) (u_max/I) F(t)``,
    ``accel = sgn(angle) (u_max/I) f(t)``, all in closed form.

    Parameters
    ----------
    angle : float
        Slew ``theta_f - theta_o`` [rad], nonzero, either sign.
    u_max : float
        Torque bound [N m], ``> 0``.
    inertia : float
        Design rigid inertia [kg m^2], ``> 0``.
    alpha : float
        Blend parameter, ``0 <= alpha <= 1/4`` (``dt = alpha tf``).
    start : float, optional
        Initial angle ``theta_o`` [rad]; default ``0``.

    Attributes
    ----------
    tf : float
        Maneuver time [s] (:func:`versine_maneuver_time`).
    name : str
        ``"versine"``.

    Raises
    ------
    ValueError
        For any inadmissible parameter.
    """

    name: str = field(default="versine", init=False)

    _step = staticmethod(_vstep)
    _maneuver_time = staticmethod(versine_maneuver_time)

    def segments(self) -> tuple[Segment, ...]:
        """The five pieces of ``f`` (two when ``alpha = 0``), scaled by ``sgn(angle) u_max``.

        Rise: ``k/2 - (k/2) cos(pi tau/dt)``; reversal: ``k cos(pi tau/(2 dt))``; final blend:
        ``-k/2 - (k/2) cos(pi tau/dt)``; plateaus ``+-k``; ``k = sgn(angle) u_max``.
        """
        k = self.direction * self.u_max
        dt = self.delta_t
        _, _, t1, t2, t3, tf = self.breakpoints
        if dt == 0.0:
            return (Segment(0.0, t1, (k,)), Segment(t1, tf, (-k,)))
        nu1 = _PI / dt
        pieces = [
            Segment(0.0, dt, (0.5 * k,), nu=nu1, cos_amp=-0.5 * k),
            Segment(t1, t2, (), nu=0.5 * nu1, cos_amp=k),
            Segment(t3, tf, (-0.5 * k,), nu=nu1, cos_amp=-0.5 * k),
        ]
        if t1 > dt:
            pieces.append(Segment(dt, t1, (k,)))
        if t3 > t2:
            pieces.append(Segment(t2, t3, (-k,)))
        return tuple(sorted(pieces, key=lambda s: s.t0))
