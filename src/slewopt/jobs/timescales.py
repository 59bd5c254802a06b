"""The time scales of a minimum-time slew: the rigid time against the modeled frequencies.

The minimum-time solvers resolve every modeled mode over the whole slew (the switching function
on a grid finer than the fastest period, the costate search's Newton steps on all modes at once):
their work and their conditioning follow the dimensionless products ``omega t_rigid`` of the
fastest and of the slowest flexible mode. Far outside the range where they are reliable they
grind for minutes or fail with a misleading message (a near-rigid soft mode is no infeasibility),
so the jobs check these products first and say what the likely cause is and what to try.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slewopt.model.modal import ModalModel

__all__ = ["MAX_FAST_RATIO", "MIN_SLOW_RATIO", "TimeScales", "time_scales"]

MAX_FAST_RATIO = 2e5
"""Largest ``omega_max t_rigid`` (fastest modeled mode [rad/s] times the rigid bang-bang time
[s]) the minimum-time jobs solve: about 32000 periods of that mode per slew. The paper's
structure is at 1.1e4 with 10 exact modes, 4.5e4 with 20, 1.05e5 with 30 and 1.9e5 with 40
(all certified, `bench/mintime_modes.py`); the two-mass benchmark certifies at 4e4 (0.3 s CPU)
and 2e5 (1.1 s) but its costate search does not converge at 4e5 (a 1e10 N/m spring)."""

MIN_SLOW_RATIO = 1e-3
"""Smallest ``omega_min t_rigid`` (slowest flexible mode [rad/s] times the rigid time [s]) the
minimum-time jobs solve. Below it the costate continuation's Newton step on ``tf`` diverges (the
two-mass benchmark certifies at 4e-3 and fails from 1.8e-3 on)."""


@dataclass(frozen=True)
class TimeScales:
    """The rigid time and the modeled frequencies of a minimum-time slew.

    Attributes
    ----------
    tf_rigid : float
        Rigid bang-bang time on the plant's rigid inertia [s].
    omega : ndarray
        Flexible natural frequencies [rad/s], ascending.
    """

    tf_rigid: float
    omega: np.ndarray

    @property
    def fast(self) -> float:
        """``omega_max t_rigid`` (0 for the rigid body)."""
        return float(self.omega[-1] * self.tf_rigid) if self.omega.size else 0.0

    @property
    def slow(self) -> float:
        """``omega_min t_rigid`` (inf for the rigid body)."""
        return float(self.omega[0] * self.tf_rigid) if self.omega.size else math.inf

    def problem(self, modes_flag: str = "--modes", *, model_hint: bool = True) -> str | None:
        """Why the minimum-time solvers would grind or fail on these time scales, and what to
        try (``None``: within :data:`MAX_FAST_RATIO` and :data:`MIN_SLOW_RATIO`)."""
        n = self.omega.size
        tr = self.tf_rigid
        if self.fast > MAX_FAST_RATIO:
            w = self.omega[-1]
            keep = int(np.count_nonzero(self.omega * tr <= MAX_FAST_RATIO))
            fewer = (f"{modes_flag} {keep} keeps the modes up to "
                     f"{self.omega[keep - 1] / (2 * math.pi):.4g} Hz" if keep else
                     f"{modes_flag} 0, the rigid model: a mode this fast is barely excited by "
                     "a slew this slow")
            return (f"{modes_flag} {n}: the time scales are {self.fast:.2g} apart, at most "
                    f"{MAX_FAST_RATIO:.0e} (the highest modeled mode, {w / (2 * math.pi):.4g} Hz, "
                    f"makes {w * tr / (2 * math.pi):.3g} oscillations during the rigid slew time "
                    f"{tr:.4g} s): the costate search is not reliable this far (it stops "
                    f"converging near 4e5 on the two-mass problem) and a collocation cannot "
                    f"resolve the mode; try fewer modes ({fewer})"
                    + (", or --model exact for a beam model" if model_hint else ""))
        if self.slow < MIN_SLOW_RATIO:
            w = self.omega[0]
            est = 6 ** 0.25 * math.sqrt(tr / w)
            return (f"{modes_flag} {n}: the time scales are {1 / self.slow:.2g} apart, at most "
                    f"{1 / MIN_SLOW_RATIO:.0e} (the lowest mode, {w / (2 * math.pi):.3g} Hz, has "
                    f"a period {2 * math.pi / (w * tr):.3g} times the rigid slew time {tr:.4g} s): "
                    "the structure moves as nearly separate rigid bodies that the torque barely "
                    "tells apart; the slew exists (the system is controllable) but lasts far "
                    f"longer than the rigid time, at least about {est:.3g} s (the small-frequency "
                    "limit 6^(1/4) sqrt(t_rigid / omega)), and the solvers cannot resolve it; "
                    "try a stiffer coupling, or the rigid model (--modes 0) if the soft part "
                    "may lag behind")
        return None


def time_scales(modal: ModalModel, angle: float, u_max: float) -> TimeScales:
    """The :class:`TimeScales` of a slew of ``angle`` under ``|u| <= u_max`` (SI)."""
    inertia = 1.0 / float(modal.Phi[:, 0] @ modal.model.slewed) ** 2
    tr = 2.0 * math.sqrt(inertia * abs(angle) / u_max)
    return TimeScales(tr, np.sort(np.asarray(modal.omega[1:], dtype=float)))
