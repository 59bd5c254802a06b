"""Bang-bang with blended switches: the layout shared by the torque-shaped and versine families.

The normalized torque is ``f = h(t; 0, dt) - 2 h(t; t1, 2 dt) + h(t; t3, dt)``, three shifted
copies of one blend step ``h`` (a rise over ``[0, dt]``, the reversal over ``[t1, t2]`` of width
``2 dt``, the final blend over ``[t3, tf]``), with ``dt = alpha tf``, ``t1 = tf/2 - dt``,
``t2 = tf/2 + dt``, ``t3 = tf - dt``. A family only supplies its step (and its integrals, in
closed form), its maneuver time and its torque pieces; everything else lives here once.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slewopt.references.profile import (
    FloatOrArray,
    Profile,
    as_output,
    as_time_array,
    require_finite,
    require_positive,
)

__all__ = [
    "ALPHA_MAX",
    "BlendedSwitchProfile",
    "blend_breaks",
    "blended_sign",
    "check_alpha",
    "check_angle",
]

ALPHA_MAX = 0.25
"""Exclusive upper bound of the blend parameter: ``0 <= alpha <= 1/4``."""

Step = Callable[[NDArray[np.float64], float, float, int], NDArray[np.float64]]
"""``step(t, a, w, order)``: the ``order``-fold integral (from ``a``) of a blend of width ``w``
starting at ``a``; ``order = 0`` is the blend itself."""


def check_alpha(alpha: object) -> float:
    """``alpha`` as a float, or ValueError unless it is finite and in ``[0, 1/4]``."""
    try:
        a = float(alpha)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        a = math.nan
    if not (math.isfinite(a) and 0.0 <= a <= ALPHA_MAX):
        raise ValueError(f"alpha must be a finite number in [0, 1/4], got {alpha!r}")
    return a


def check_angle(angle: object) -> float:
    """``angle`` as a float, or ValueError unless it is finite and nonzero."""
    a = require_finite("angle", angle)
    if a == 0.0:
        raise ValueError(f"angle must be finite and nonzero (either sign), got {angle!r}")
    return a


def blend_breaks(alpha: float, tf: float) -> tuple[float, float, float, float]:
    """``(dt, t1, t2, t3)`` of the five-piece layout."""
    dt = alpha * tf
    return dt, 0.5 * tf - dt, 0.5 * tf + dt, tf - dt


def blended_sign(step: Step, t: NDArray[np.float64], alpha: float, tf: float,
                 order: int) -> NDArray[np.float64]:
    """``f`` (``order = 0``) or its ``order``-fold integral from 0, vectorized over ``t``.

    ``f`` vanishes outside ``[0, tf]`` and integrates to exactly 0 over it (odd about
    ``tf/2``), so the integrals are constant for ``t >= tf``: evaluating them at ``min(t, tf)``
    is exact and avoids the round-off of cancelling large ramps.
    """
    dt, t1, _, t3 = blend_breaks(alpha, tf)
    tc = t if order == 0 else np.minimum(t, tf)
    return step(tc, 0.0, dt, order) - 2.0 * step(tc, t1, 2.0 * dt, order) + step(
        tc, t3, dt, order)


@dataclass(frozen=True)
class BlendedSwitchProfile(Profile):
    """Rest-to-rest rigid reference ``I theta'' = sgn(angle) u_max f(t)`` of a blended family.

    Subclasses set ``name`` (a non-init field), and provide the class attributes ``_step`` (a
    :data:`Step`, as a staticmethod) and ``_maneuver_time(angle, u_max, inertia, alpha)``, and
    :meth:`segments`.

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
    """

    angle: float
    u_max: float
    inertia: float
    alpha: float
    start: float = 0.0
    tf: float = field(init=False)
    name: str = field(default="blended", init=False)

    _step: ClassVar[Step]  # the family's blend step, set by each subclass

    def __post_init__(self) -> None:
        angle = check_angle(self.angle)
        u_max = require_positive("u_max", self.u_max)
        inertia = require_positive("inertia", self.inertia)
        alpha = check_alpha(self.alpha)
        start = require_finite("start", self.start)
        for k, v in (("angle", angle), ("u_max", u_max), ("inertia", inertia),
                     ("alpha", alpha), ("start", start)):
            object.__setattr__(self, k, v)
        object.__setattr__(self, "tf", type(self)._maneuver_time(angle, u_max, inertia, alpha))

    @staticmethod
    def _maneuver_time(angle: float, u_max: float, inertia: float, alpha: float) -> float:
        raise NotImplementedError

    def _shape(self, t: NDArray[np.float64], order: int) -> NDArray[np.float64]:
        return blended_sign(type(self)._step, t, self.alpha, self.tf, order)

    @property
    def direction(self) -> float:
        """``sgn(theta_f - theta_o)``, ``+1.0`` or ``-1.0``."""
        return math.copysign(1.0, self.angle)

    @property
    def accel_max(self) -> float:
        """``u_max / I`` [rad/s^2]."""
        return self.u_max / self.inertia

    @property
    def delta_t(self) -> float:
        """Blend time ``dt = alpha tf`` [s]."""
        return self.alpha * self.tf

    @property
    def breakpoints(self) -> tuple[float, float, float, float, float, float]:
        """``(0, dt, t1, t2, t3, tf)`` [s], the ends of the five pieces of ``f``."""
        dt, t1, t2, t3 = blend_breaks(self.alpha, self.tf)
        return 0.0, dt, t1, t2, t3, self.tf

    def torque(self, t: ArrayLike) -> FloatOrArray:
        """Reference torque ``sgn(angle) u_max f(t)`` [N m], zero outside ``[0, tf]``."""
        tt, scalar = as_time_array(t)
        return as_output(self.direction * self.u_max * self._shape(tt, 0), scalar)

    def states(self, t: ArrayLike) -> tuple[FloatOrArray, FloatOrArray, FloatOrArray]:
        """Rigid reference ``(theta, rate, accel)`` in closed form; exactly ``(final, 0, 0)``
        for ``t >= tf`` and the initial rest state for ``t <= 0``."""
        tt, scalar = as_time_array(t)
        k = self.direction * self.accel_max
        done = tt >= self.tf
        theta = np.where(done, self.final, self.start + k * self._shape(tt, 2))
        rate = np.where(done, 0.0, k * self._shape(tt, 1))
        accel = np.where(done, 0.0, k * self._shape(tt, 0))
        return as_output(theta, scalar), as_output(rate, scalar), as_output(accel, scalar)
