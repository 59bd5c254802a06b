"""Bang-bang against shaped torque on the flexible model: time, vibration, loads, robustness.

Every profile is applied open loop to the same linear modal plant and evaluated exactly
(:mod:`slewopt.references.response`). Robustness: the same metrics when the plant's flexible
frequencies are off by a factor (its stiffness off by the factor squared, mode shapes unchanged),
and when the design inertia the profile was computed with differs from the plant's.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from slewopt.model.modal import ModalModel, scale_frequencies
from slewopt.progress import bar
from slewopt.references.profile import Profile
from slewopt.references.response import (
    final_states,
    final_states_on_plants,
    open_loop_response,
)

__all__ = [
    "Comparison",
    "ProfileMetrics",
    "RobustnessCurve",
    "compare_profiles",
    "frequency_robustness",
]


@dataclass(frozen=True)
class RobustnessCurve:
    """Residual energy at ``tf`` against the factor on the plant's flexible frequencies.

    Attributes
    ----------
    factors : ndarray
        Frequency factors (1 = nominal plant).
    residual_energy : ndarray
        Total energy at ``tf`` [J] for each factor.
    level : float
        Threshold [J] defining the band.
    band : tuple of float
        ``(low, high)``: the contiguous range of factors around 1 where the residual energy stays
        below ``level`` (resolved to the grid, refined by linear interpolation in log energy);
        ``(nan, nan)`` if the nominal plant already exceeds it.
    """

    factors: np.ndarray
    residual_energy: np.ndarray
    level: float
    band: tuple[float, float]

    @property
    def width(self) -> float:
        """``high - low`` of the band (0 if empty)."""
        lo, hi = self.band
        return 0.0 if np.isnan(lo) else hi - lo


def _crossing(f0: float, f1: float, e0: float, e1: float, level: float) -> float:
    """Factor between f0 and f1 where log energy crosses log level (linear interpolation)."""
    l0, l1, lv = np.log(e0), np.log(e1), np.log(level)
    if l1 == l0:
        return f1
    return f0 + (f1 - f0) * (lv - l0) / (l1 - l0)


def frequency_robustness(
    modal: ModalModel, profile: Profile, factors: np.ndarray, level: float
) -> RobustnessCurve:
    """Residual energy of ``profile`` on plants with frequencies scaled by ``factors``.

    Parameters
    ----------
    modal : ModalModel
        The nominal plant.
    profile : Profile
        The torque.
    factors : ndarray
        Sorted frequency factors; must include values below and above 1.
    level : float
        Residual-energy threshold [J] for the band, > 0.
    """
    factors = np.asarray(factors, float)
    if level <= 0:
        raise ValueError(f"level = {level!r}: must be > 0")
    if factors.ndim != 1 or np.any(np.diff(factors) <= 0) or not factors[0] < 1 < factors[-1]:
        raise ValueError("factors must be strictly increasing and bracket 1")
    plants = [scale_frequencies(modal, f) for f in factors]
    finals = final_states_on_plants(plants, profile)
    energy = np.array([pl.energy(x) for pl, x in zip(plants, finals, strict=True)])
    nominal = float(modal.energy(final_states(modal, [profile])[0]))
    if nominal >= level:
        return RobustnessCurve(factors, energy, level, (np.nan, np.nan))
    i1 = int(np.searchsorted(factors, 1.0))  # first factor > 1 (1 itself may be absent)
    f = np.concatenate([factors[:i1], [1.0], factors[i1:]])
    e = np.concatenate([energy[:i1], [nominal], energy[i1:]])
    c = i1
    lo_i = c
    while lo_i > 0 and e[lo_i - 1] < level:
        lo_i -= 1
    hi_i = c
    while hi_i < f.size - 1 and e[hi_i + 1] < level:
        hi_i += 1
    low = f[0] if lo_i == 0 else _crossing(f[lo_i], f[lo_i - 1], e[lo_i], e[lo_i - 1], level)
    high = f[-1] if hi_i == f.size - 1 else _crossing(f[hi_i], f[hi_i + 1], e[hi_i], e[hi_i + 1],
                                                      level)
    return RobustnessCurve(factors, energy, level, (float(low), float(high)))


@dataclass(frozen=True)
class ProfileMetrics:
    """Open-loop metrics of one profile on the flexible plant (SI units).

    Attributes
    ----------
    name : str
        Profile name.
    tf : float
        Maneuver time [s].
    time_penalty : float
        ``tf / tf_bang_bang - 1``.
    residual_energy : float
        Total energy (Eq 7) at ``tf`` [J].
    peak_root_moment : float
        Largest ``|M0|`` during the maneuver and the ``after`` window [N m].
    peak_tip_deflection : float
        Largest ``|y(l)|`` [m].
    peak_torque : float
        Largest ``|u|`` [N m].
    angle_error : float
        Hub angle at ``tf`` minus the target [rad] (nonzero when the design inertia is off).
    robustness : RobustnessCurve
        Residual energy against the frequency factor, and its band.
    """

    name: str
    tf: float
    time_penalty: float
    residual_energy: float
    peak_root_moment: float
    peak_tip_deflection: float
    peak_torque: float
    angle_error: float
    robustness: RobustnessCurve

    def as_dict(self) -> dict:
        """Plain-number summary (SI)."""
        lo, hi = self.robustness.band
        return {
            "name": self.name, "tf": self.tf, "time_penalty": self.time_penalty,
            "residual_energy": self.residual_energy, "peak_root_moment": self.peak_root_moment,
            "peak_tip_deflection": self.peak_tip_deflection, "peak_torque": self.peak_torque,
            "angle_error": self.angle_error, "robustness_band": [lo, hi],
            "robustness_width": self.robustness.width,
        }


@dataclass(frozen=True)
class Comparison:
    """Metrics of several profiles on one plant, with what produced them.

    Attributes
    ----------
    metrics : tuple of ProfileMetrics
        One entry per profile, in the order given.
    profiles : tuple of Profile
        The profiles.
    modal : ModalModel
        The plant.
    level : float
        Residual-energy level of the robustness bands [J].
    after : float
        Window after ``tf`` included in the peaks [s].
    """

    metrics: tuple[ProfileMetrics, ...]
    profiles: tuple[Profile, ...]
    modal: ModalModel
    level: float
    after: float
    options: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> ProfileMetrics:
        for m in self.metrics:
            if m.name == name:
                return m
        raise KeyError(f"no profile {name!r}; have: {', '.join(m.name for m in self.metrics)}")

    def plot(self, path=None, *, sweep=None, angle_unit: str = "rad", angle_scale: float = 1.0,
             **units):
        """Torque, tip deflection and robustness curves of every profile (matplotlib figure).

        ``sweep`` (an :class:`~slewopt.references.catalog.InertiaSweep`) adds the design-inertia
        robustness panels; ``units`` are the keyword arguments of
        :func:`~slewopt.references.plots.plot_comparison` (torque, length and energy units).
        """
        from slewopt.references.plots import plot_comparison

        return plot_comparison(self, path, sweep, angle_unit, angle_scale, **units)


def compare_profiles(
    modal: ModalModel,
    profiles: Sequence[Profile],
    *,
    reference_tf: float,
    level: float | None = None,
    factors: np.ndarray | None = None,
    after: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> Comparison:
    """Evaluate every profile on the plant ``modal``.

    Parameters
    ----------
    modal : ModalModel
        The plant (rigid mode plus flexible modes).
    profiles : sequence of Profile
        The torques; names must be unique.
    reference_tf : float
        Maneuver time the time penalty is measured against (rigid bang-bang) [s].
    level : float, optional
        Residual-energy level [J] of the robustness band; default 1e-3 of the first profile's
        nominal residual energy (the first profile is usually bang-bang).
    factors : ndarray, optional
        Frequency factors of the robustness study; default 201 values in [0.5, 1.5].
    after : float, optional
        Window after ``tf`` for the peaks [s]; default two periods of the first flexible mode.
    progress : callable, optional
        A job's progress (a :class:`~slewopt.progress.Reporter` draws a bar over the profiles).
    """
    names = [p.name for p in profiles]
    if len(set(names)) != len(names):
        raise ValueError(f"profile names must be unique, got {names}")
    factors = np.linspace(0.5, 1.5, 201) if factors is None else np.asarray(factors, float)
    if after is None:
        after = 2 * 2 * np.pi / modal.omega[1] if modal.n_modes > 1 else 0.0
    residual0 = float(modal.energy(final_states(modal, profiles[:1])[0]))
    if level is not None:
        level = float(level)
        if not (np.isfinite(level) and level > 0):
            raise ValueError(f"level = {level:g}: must be a finite number > 0")
    else:
        level = 1e-3 * residual0
        if not level > 0:
            raise ValueError("level: the first profile leaves no residual energy, so its "
                             "1e-3 default is 0; give a level explicitly")
    metrics = []
    with bar(progress, len(profiles), "profiles", unit="profile") as steps:
        for prof in profiles:
            metrics.append(_metrics(modal, prof, reference_tf, factors, level, after))
            steps.update()
    return Comparison(tuple(metrics), tuple(profiles), modal, level, after)


def _metrics(modal: ModalModel, prof: Profile, reference_tf: float, factors: np.ndarray,
             level: float, after: float) -> ProfileMetrics:
    """The metrics of one profile (:func:`compare_profiles`)."""
    r = open_loop_response(modal, prof, after=after)
    return ProfileMetrics(
        name=prof.name,
        tf=prof.tf,
        time_penalty=prof.tf / reference_tf - 1.0,
        residual_energy=r.residual_energy,
        peak_root_moment=r.peak("root_moment") if "root_moment" in modal.output_names
        else float("nan"),
        peak_tip_deflection=r.peak("tip_deflection")
        if "tip_deflection" in modal.output_names else float("nan"),
        peak_torque=float(np.max(np.abs(r.u))),
        angle_error=r.slewed_error,
        robustness=frequency_robustness(modal, prof, factors, level),
    )
