"""The experiment's sensors: encoder, encoder-derived rate filter, strain gauges, noise.

Every filter is a discrete transfer function run in direct form II transposed, vectorized over
a batch of simulations (the leading axis of its state).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

__all__ = ["DigitalFilter", "Sensors", "lowpass", "quantize", "rate_filter"]


def quantize(x: np.ndarray, resolution: float) -> np.ndarray:
    """Encoder reading: ``x`` rounded to the nearest multiple of ``resolution`` (0 = exact)."""
    if resolution < 0:
        raise ValueError(f"resolution = {resolution!r}: must be >= 0")
    if resolution == 0:
        return np.asarray(x, float)
    return resolution * np.round(np.asarray(x, float) / resolution)


@dataclass(frozen=True)
class DigitalFilter:
    """``H(z) = (b0 + b1 z^-1 + ...) / (1 + a1 z^-1 + ...)`` at sample period ``dt``."""

    b: np.ndarray
    a: np.ndarray
    dt: float

    def __post_init__(self) -> None:
        b = np.atleast_1d(np.asarray(self.b, float))
        a = np.atleast_1d(np.asarray(self.a, float))
        n = max(b.size, a.size)
        b = np.pad(b, (0, n - b.size)) / a[0]
        a = np.pad(a, (0, n - a.size)) / a[0]
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "a", a)

    @property
    def order(self) -> int:
        """Number of delay states."""
        return self.b.size - 1

    def initial_state(self, x0: np.ndarray, *, dc_input: bool = True) -> np.ndarray:
        """State (batch, order) of the filter at rest with constant input ``x0`` (zero input
        if ``dc_input`` is False)."""
        x0 = np.atleast_1d(np.asarray(x0, float))
        if self.order == 0:
            return np.zeros((x0.size, 0))
        zi = scipy.signal.lfilter_zi(self.b, self.a) if dc_input else np.zeros(self.order)
        return np.outer(x0, zi)

    def step(self, state: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One sample: returns ``(y, new_state)``; ``x`` has shape (batch,)."""
        b, a = self.b, self.a
        y = b[0] * x + (state[:, 0] if self.order else 0.0)
        if not self.order:
            return y, state
        new = np.empty_like(state)
        # the same products as np.outer(x, b[1:-1]) and np.outer(y, a[1:-1]), without the calls
        new[:, :-1] = state[:, 1:] + x[:, None] * b[1:-1] - y[:, None] * a[1:-1]
        new[:, -1] = b[-1] * x - a[-1] * y
        return y, new

    def frequency_response(self, f_hz: np.ndarray) -> np.ndarray:
        """Complex response at frequencies ``f_hz``."""
        _, h = scipy.signal.freqz(self.b, self.a, worN=2 * np.pi * np.asarray(f_hz) * self.dt)
        return h


def lowpass(sample_rate: float, cutoff: float, order: int = 2) -> DigitalFilter:
    """Butterworth low-pass (bilinear, prewarped) at ``cutoff`` Hz."""
    nyq = 0.5 * sample_rate
    if not 0 < cutoff < nyq:
        raise ValueError(f"cutoff = {cutoff!r} Hz: must be in (0, {nyq:g}) for a sample rate "
                         f"of {sample_rate:g} Hz")
    b, a = scipy.signal.butter(order, cutoff, fs=sample_rate)
    return DigitalFilter(b, a, 1.0 / sample_rate)


def rate_filter(sample_rate: float, cutoff: float, order: int = 2) -> DigitalFilter:
    """Rate from encoder samples: backward difference cascaded with a Butterworth low-pass.

    ``H(z) = (1 - z^-1) / T * LP(z)``: unit gain on a ramp, rolling off above ``cutoff``.
    """
    lp = lowpass(sample_rate, cutoff, order)
    dt = 1.0 / sample_rate
    b = np.convolve(lp.b, [1.0, -1.0]) / dt
    a = np.convolve(lp.a, [1.0, 0.0])
    return DigitalFilter(b, a, dt)


@dataclass(frozen=True)
class Sensors:
    """What the digital controller sees.

    Attributes
    ----------
    encoder_resolution : float
        Angle quantization [rad] (0: exact).
    rate : DigitalFilter or None
        Encoder-to-rate filter at the control rate (None: the true rate is measured).
    gauge : DigitalFilter or None
        Low-pass applied to the root-quantity samples at the gauge rate (None: exact, no noise).
    gauge_substeps : int
        Gauge samples per control sample.
    gauge_noise : float
        1-sigma noise of the root quantity ``lo S0 - M0`` samples [N m], combined from the shear
        and moment channels: ``sqrt((lo sigma_S)^2 + sigma_M^2)``.
    """

    encoder_resolution: float = 0.0
    rate: DigitalFilter | None = None
    gauge: DigitalFilter | None = None
    gauge_substeps: int = 1
    gauge_noise: float = 0.0

    @property
    def ideal(self) -> bool:
        """True if every measurement is exact."""
        return (self.encoder_resolution == 0 and self.rate is None and self.gauge is None
                and self.gauge_noise == 0)
