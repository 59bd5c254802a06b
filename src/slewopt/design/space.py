"""The search space and the constraints of a gain search.

:class:`GainBox` is a box of gains strictly inside the Lyapunov-stable region of Eq 11 (and of
law II's torque shape); :class:`Constraints` are the design bounds, checked on the nominal
plant, on the worst robustness corner, or (``fleet``) as chance constraints over a fleet of
plant draws (:mod:`slewopt.design.fleet`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slewopt.loop.laws import G3_LIMIT

__all__ = ["Constraints", "GainBox"]


@dataclass(frozen=True)
class GainBox:
    """Search bounds, inside the stable region.

    Attributes
    ----------
    g1, g2 : tuple of float
        ``(low, high)`` with ``0 <= low < high`` [SI].
    g3 : tuple of float or None
        ``(low, high)`` with ``low >= -4 + margin``; ``None`` fixes ``g3 = 0`` (the experiment's
        choice, because the gauges are noisy).
    margin : float
        Distance kept from the open edge ``g3 = -4``.
    alpha : tuple of float or None
        ``(low, high)`` of law II's shaping parameter, ``0 <= low < high < 1/4``; ``None`` keeps
        the case's reference.
    u_ref : tuple of float or None
        ``(low, high)`` of law II's reference torque ``u_max`` [SI], ``0 < low < high``.
    """

    g1: tuple[float, float]
    g2: tuple[float, float]
    g3: tuple[float, float] | None = None
    margin: float = 0.5
    alpha: tuple[float, float] | None = None
    u_ref: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name in ("g1", "g2"):
            lo, hi = getattr(self, name)
            if not (0 <= lo < hi and np.isfinite(hi)):
                raise ValueError(f"{name} bounds = {(lo, hi)!r}: need 0 <= low < high < inf "
                                 "(the stable region requires g1, g2 >= 0)")
        if not self.margin > 0:
            raise ValueError(f"margin = {self.margin!r}: must be > 0 (g3 > -4 is open)")
        if self.g3 is not None:
            lo, hi = self.g3
            if not (lo >= G3_LIMIT + self.margin and lo < hi and np.isfinite(hi)):
                raise ValueError(f"g3 bounds = {(lo, hi)!r}: need -4 + margin "
                                 f"({G3_LIMIT + self.margin:g}) <= low < high < inf")
        if self.alpha is not None:
            lo, hi = self.alpha
            if not 0 <= lo < hi < 0.25:
                raise ValueError(f"alpha bounds = {(lo, hi)!r}: need 0 <= low < high < 0.25 "
                                 "(Eq 13: the blends must not overlap)")
        if self.u_ref is not None:
            lo, hi = self.u_ref
            if not (0 < lo < hi and np.isfinite(hi)):
                raise ValueError(f"u_ref bounds = {(lo, hi)!r}: need 0 < low < high < inf")

    @property
    def searches_shape(self) -> bool:
        """True if the reference's ``alpha`` or ``u_max`` is searched."""
        return self.alpha is not None or self.u_ref is not None

    @property
    def bounds(self) -> list[tuple[float, float]]:
        """Bounds of the free parameters, in order: g1, g2, [g3], [alpha], [u_ref]."""
        b = [self.g1, self.g2]
        return b + [v for v in (self.g3, self.alpha, self.u_ref) if v is not None]

    def gains(self, z: np.ndarray) -> np.ndarray:
        """Full ``[g1, g2, g3]`` rows from search vectors ``z`` (shape (n, len(bounds)))."""
        z = np.atleast_2d(z)
        g3 = z[:, 2] if self.g3 is not None else np.zeros(z.shape[0])
        return np.column_stack([z[:, 0], z[:, 1], g3])

    def shape(self, z: np.ndarray, alpha: float, u_ref: float) -> np.ndarray:
        """``[alpha, u_ref]`` rows from search vectors ``z``; the given values where fixed."""
        z = np.atleast_2d(z)
        j = 3 if self.g3 is not None else 2
        a = np.full(z.shape[0], float(alpha))
        u = np.full(z.shape[0], float(u_ref))
        if self.alpha is not None:
            a = z[:, j]
            j += 1
        if self.u_ref is not None:
            u = z[:, j]
        return np.column_stack([a, u])

    def contains(self, gains: np.ndarray) -> np.ndarray:
        """Rows of ``gains`` inside the box (and so inside the stable region)."""
        g = np.atleast_2d(gains)
        ok = (g[:, 0] >= self.g1[0]) & (g[:, 0] <= self.g1[1])
        ok &= (g[:, 1] >= self.g2[0]) & (g[:, 1] <= self.g2[1])
        if self.g3 is None:
            ok &= g[:, 2] == 0
        else:
            ok &= (g[:, 2] >= self.g3[0]) & (g[:, 2] <= self.g3[1])
        return ok & (g[:, 0] >= 0) & (g[:, 1] >= 0) & (g[:, 2] > G3_LIMIT)


@dataclass(frozen=True)
class Constraints:
    """Design constraints (SI; ``None`` for none).

    Attributes
    ----------
    max_overshoot : float or None
        [rad].
    max_settling : float or None
        [s].
    max_saturation : float or None
        Time at the torque limit [s].
    min_stability_margin : float or None
        Required ``1 - spectral radius`` of the linear sampled loop.
    max_mu : float or None
        Largest allowed ``max_t mu(t)`` of Eq 22 along law II's reference [rad/s] (the
        half-width of the region near the reference where the Lyapunov argument is silent).
    worst_case : bool
        Check overshoot and settling on the worst case over the case's robustness plants
        (``robust_overshoot``, ``robust_settling_time``) instead of the nominal plant.
    fleet : bool
        Chance constraints over the case's fleet of plant draws: overshoot, settling and
        saturation must hold in at least a fraction ``p`` of the draws, checked as the sample
        ``p``-quantile of each within its bound (``chance_*`` metrics); the sampled-loop
        margin must hold on every draw and the nominal plant (``fleet_stability_margin``).
    """

    max_overshoot: float | None = None
    max_settling: float | None = None
    max_saturation: float | None = None
    min_stability_margin: float | None = None
    max_mu: float | None = None
    worst_case: bool = False
    fleet: bool = False

    def __post_init__(self) -> None:
        if self.fleet and self.worst_case:
            raise ValueError("worst_case and fleet: choose one (the worst corner or chance "
                             "constraints over the fleet)")
        for name in ("max_overshoot", "max_settling", "max_saturation", "min_stability_margin",
                     "max_mu"):
            v = getattr(self, name)
            if v is not None and not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} = {v!r}: must be a finite number >= 0 (or None)")

    @property
    def empty(self) -> bool:
        """True when no bound is given (nothing to check: a validation says so, never
        "pass")."""
        return all(getattr(self, name) is None for name in (
            "max_overshoot", "max_settling", "max_saturation", "min_stability_margin",
            "max_mu"))

    def violations(self, metrics: dict[str, np.ndarray],
                   draws: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
        """Relative violation (> 0 violated) of each active constraint, per candidate.

        With ``fleet`` and the candidates' ``draws`` (each metric per candidate and draw,
        shape (n, K)), a violated chance constraint also adds the fraction of draws beyond its
        bound, so the search is led towards more draws meeting it even where the quantile
        sits at the run's length (runs that never settle); the sign, and so feasibility, is
        that of the quantile's excess alone.
        """
        out = self._violations(metrics)
        if self.fleet and draws:
            for name, key, bound in (("overshoot", "overshoot", self.max_overshoot),
                                     ("settling", "settling_time", self.max_settling),
                                     ("saturation", "saturation_time", self.max_saturation)):
                if name in out and key in draws:
                    beyond = np.mean(np.asarray(draws[key]) > bound, axis=-1)
                    out[name] = np.where(out[name] > 0, out[name] + beyond, out[name])
        return out

    def _violations(self, metrics: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        if self.worst_case and "robust_settling_time" not in metrics:
            raise ValueError("worst_case: needs robust_overshoot / robust_settling_time "
                             "(fly the candidates on TuningCase.robust_plants)")
        if self.fleet and "chance_settling_time" not in metrics:
            raise ValueError("fleet: needs the chance_* metrics (fly the candidates on "
                             "TuningCase.fleet)")
        robust = self.worst_case
        pre = "robust_" if robust else "chance_" if self.fleet else ""
        over = metrics[pre + "overshoot"]
        settle = metrics[pre + "settling_time"]
        sat_key = "chance_saturation_time" if self.fleet else "saturation_time"
        margin_key = "fleet_stability_margin" if self.fleet else "stability_margin"
        if self.max_overshoot is not None:
            out["overshoot"] = (over - self.max_overshoot) / max(self.max_overshoot, 1e-12)
        if self.max_settling is not None:
            s = np.where(np.isfinite(settle), settle, 1e6)
            out["settling"] = (s - self.max_settling) / max(self.max_settling, 1e-12)
        if self.max_saturation is not None:
            out["saturation"] = (metrics[sat_key] - self.max_saturation) / max(
                self.max_saturation, 1e-3)
        if self.min_stability_margin is not None:
            out["sampled stability"] = (self.min_stability_margin - metrics[margin_key]
                                        ) / max(self.min_stability_margin, 1e-12)
        if self.max_mu is not None:
            if "mu_max" not in metrics:
                raise ValueError("max_mu: mu of Eq 22 needs law II's reference (a ShapeFamily "
                                 "in the TuningCase)")
            mu = np.where(np.isfinite(metrics["mu_max"]), metrics["mu_max"], 1e6)
            out["mu"] = (mu - self.max_mu) / max(self.max_mu, 1e-12)
        return out
