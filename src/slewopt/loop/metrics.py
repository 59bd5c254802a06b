"""Slew metrics of closed-loop runs, vectorized over the batch."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slewopt.loop.simulate import SimulationHistory
from slewopt.model.modal import ModalModel

__all__ = ["SlewMetrics", "slew_metrics"]


@dataclass(frozen=True)
class SlewMetrics:
    """Per-member metrics (arrays of shape (batch,), SI units).

    Attributes
    ----------
    overshoot : ndarray
        Largest excursion beyond the target in the slew direction [rad] (0 if none).
    settling_time : ndarray
        First time after which the angle stays within the band [s]; ``inf`` if it never does
        within the run.
    residual_angle : ndarray
        Angle minus target at the end of the run [rad].
    peak_torque : ndarray
        Largest applied ``|u|`` [N m].
    saturation_time : ndarray
        Time spent at the torque limit [s].
    residual_energy : ndarray
        Vibration energy of the flexible modes at the end [J].
    peak_root_moment, peak_tip_deflection : ndarray
        Largest ``|M0|`` [N m] and ``|y(l)|`` [m] (nan when the model has no such output).
    band : float
        Settling band [rad].
    """

    overshoot: np.ndarray
    settling_time: np.ndarray
    residual_angle: np.ndarray
    peak_torque: np.ndarray
    saturation_time: np.ndarray
    residual_energy: np.ndarray
    peak_root_moment: np.ndarray
    peak_tip_deflection: np.ndarray
    band: float

    def member(self, i: int = 0) -> dict[str, float]:
        """Plain-number metrics of one member (SI)."""
        return {k: float(getattr(self, k)[i]) for k in (
            "overshoot", "settling_time", "residual_angle", "peak_torque", "saturation_time",
            "residual_energy", "peak_root_moment", "peak_tip_deflection")}


def slew_metrics(history: SimulationHistory, modal: ModalModel, start: float, target: float,
                 *, u_max: float = np.inf, band_fraction: float = 0.02) -> SlewMetrics:
    """Metrics of every member of ``history`` for a slew from ``start`` to ``target``.

    Parameters
    ----------
    history : SimulationHistory
        The runs (any batch).
    modal : ModalModel
        The plant's modal model (its energy and output rows).
    start, target : float
        Hub angle at the start and the target [rad].
    u_max : float
        Torque limit [N m]: the time in saturation counts ``|u| >= u_max``.
    band_fraction : float
        Settling band as a fraction of the slew (2 % by default), > 0.
    """
    if not band_fraction > 0:
        raise ValueError(f"band_fraction = {band_fraction!r}: must be > 0")
    slew = target - start
    direction = np.sign(slew) if slew else 1.0
    err = history.theta - target
    band = band_fraction * abs(slew)
    outside = np.abs(err) > band
    any_out = outside.any(axis=1)
    last_out = history.t.size - 1 - np.argmax(outside[:, ::-1], axis=1)
    settle = np.where(any_out, history.t[np.minimum(last_out + 1, history.t.size - 1)], 0.0)
    settle = np.where(outside[:, -1], np.inf, settle)
    sat = np.abs(history.torque) >= u_max * (1 - 1e-12) if np.isfinite(u_max) else (
        np.zeros_like(history.torque, dtype=bool))
    peaks = history.peaks
    nan = np.full(err.shape[0], np.nan)
    return SlewMetrics(
        overshoot=np.maximum(0.0, np.max(direction * err, axis=1)),
        settling_time=settle,
        residual_angle=err[:, -1],
        peak_torque=np.max(np.abs(history.torque), axis=1),
        saturation_time=sat[:, 1:].sum(axis=1) * history.h,
        residual_energy=modal.vibration_energy(history.x_final),
        peak_root_moment=peaks.get("root_moment", nan),
        peak_tip_deflection=peaks.get("tip_deflection", nan),
        band=band,
    )
