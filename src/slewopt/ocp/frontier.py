"""The near-minimum-time frontier: minimum time against the torque-rate limit, beside shaping.

Torque shaping trades time for smoothness. Its smoothness is measured here by the largest torque
rate a profile uses, ``max |du/dt|``; the true frontier is the certified minimum time under
``|du/dt| <= r`` (:func:`slewopt.ocp.ratelimit.solve_rate_limited`) for a set of rates. The
shaped families of the paper (Eqs 12-16: smoothstep blends of width ``dt = alpha tf``) and the
versine have closed-form maximum rates:

* torque-shaped: ``h(s) = 3 s^2 - 2 s^3`` has ``max h' = 3/2``, and every blend (the edges of
  width ``dt``, the reversal of width ``2 dt`` and height ``2 u_max``) climbs at most
  ``3 u_max / (2 dt)``;
* versine: ``v(s) = (1 - cos(pi s)) / 2`` has ``max v' = pi / 2``: ``pi u_max / (2 dt)``.

Neither family is rest to rest on a flexible plant (it leaves residual vibration), so a point of
a family can lie above the frontier but never below the rigid-body rate-limited bound.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from slewopt.model.modal import ModalModel
from slewopt.ocp.ratelimit import RateLimitedResult, rigid_rate_limited_time, solve_rate_limited
from slewopt.references.torque_shaped import maneuver_time
from slewopt.references.versine import versine_maneuver_time

__all__ = ["FrontierResult", "ShapedPoint", "shaped_family", "solve_frontier"]


@dataclass(frozen=True)
class ShapedPoint:
    """One shaped profile: its family, ``alpha``, maneuver time and largest torque rate (SI)."""

    name: str
    alpha: float
    tf: float
    max_rate: float


def shaped_family(angle: float, u_max: float, inertia: float,
                  alphas: Sequence[float]) -> list[ShapedPoint]:
    """Torque-shaped (Eq 16) and versine profiles with their maximum torque rates.

    Parameters
    ----------
    angle, u_max, inertia : float
        Slew, torque bound and rigid inertia (SI).
    alphas : sequence of float
        Blend parameters in ``(0, 1/4)``.

    Returns
    -------
    list of ShapedPoint
        Torque-shaped points first, then versine ones, each in the order of ``alphas``.
    """
    out = []
    for a in alphas:
        if not 0 < a < 0.25:
            raise ValueError(f"alpha = {a!r}: must be in (0, 0.25) for a finite torque rate")
        tf = maneuver_time(angle, u_max, inertia, a)
        out.append(ShapedPoint("torque-shaped", float(a), tf, 1.5 * u_max / (a * tf)))
    for a in alphas:
        tf = versine_maneuver_time(angle, u_max, inertia, a)
        out.append(ShapedPoint("versine", float(a), tf, 0.5 * math.pi * u_max / (a * tf)))
    return out


@dataclass(frozen=True)
class FrontierResult:
    """Minimum time against the torque-rate limit, and the shaped families.

    Attributes
    ----------
    points : tuple of RateLimitedResult
        One per rate, in the order asked.
    profiles : tuple of ShapedPoint
    tf_bang_bang : float
        Rigid bang-bang time (no rate limit) [s].
    inertia : float
        Rigid inertia [SI].
    """

    points: tuple[RateLimitedResult, ...]
    profiles: tuple[ShapedPoint, ...]
    tf_bang_bang: float
    inertia: float
    angle: float
    u_max: float

    def rigid_bound(self, rate: np.ndarray) -> np.ndarray:
        """The rigid-body rate-limited minimum time at each rate (a lower bound) [s]."""
        return np.array([rigid_rate_limited_time(self.angle, self.u_max, float(r), self.inertia)
                         for r in np.atleast_1d(rate)])


def solve_frontier(
    modal: ModalModel,
    start: float,
    angle: float,
    u_max: float,
    rates: Sequence[float],
    *,
    alphas: Sequence[float] = (0.02, 0.05, 0.1, 0.15, 0.2, 0.24),
    progress: Callable[[str], None] | None = None,
    on_point: Callable[[RateLimitedResult], None] | None = None,
) -> FrontierResult:
    """Certified rate-limited minimum times at ``rates`` and the shaped families.

    Parameters
    ----------
    modal : ModalModel
    start, angle, u_max : float
        Maneuver (SI).
    rates : sequence of float
        Torque-rate limits (SI), each > 0.
    alphas : sequence of float
        Blend parameters of the shaped families.
    progress : callable, optional
        Stage messages.
    on_point : callable, optional
        Called with each solved point (e.g. to advance a progress bar).

    Returns
    -------
    FrontierResult
        A rate where no candidate is found is a point with ``tf = nan``, ``method = "failed"``
        and the reason (never a guessed time); the other rates are solved as usual.
    """
    rates = [float(r) for r in rates]
    if not rates:
        raise ValueError("--rates: give at least one torque-rate limit")
    for r in rates:
        if not (math.isfinite(r) and r > 0):
            raise ValueError(f"--rates: {r!r} is not a finite number > 0")
    inertia = 1.0 / float(modal.Phi[:, 0] @ modal.model.slewed) ** 2
    points = []
    for r in rates:
        t0 = time.perf_counter()
        try:
            res = solve_rate_limited(modal, start, angle, u_max, r, progress=progress)
        except (RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
            # no candidate at this rate (the rates themselves were checked above): say so and
            # keep the others
            tf_rigid = rigid_rate_limited_time(angle, u_max, r, inertia)
            res = RateLimitedResult(
                tf=math.nan, tf_rigid=tf_rigid, rate=r, u_max=float(u_max), arcs=(),
                switch_times=(), certified=False, method="failed", lower_bound=tf_rigid,
                relative_gap=math.nan, terminal_error=math.nan, max_torque=math.nan,
                reasons=(f"no solution: {exc}",), tf_grid=math.nan,
                solve_seconds=time.perf_counter() - t0, n_flexible=modal.n_modes - 1)
        points.append(res)
        if on_point is not None:
            on_point(res)
    return FrontierResult(
        points=tuple(points), profiles=tuple(shaped_family(angle, u_max, inertia, alphas)),
        tf_bang_bang=2.0 * math.sqrt(abs(angle) * inertia / u_max), inertia=inertia,
        angle=float(angle), u_max=float(u_max),
    )


def plot_frontier(result: FrontierResult, path=None, *, rate_unit: str = "N*m/s",
                  rate_scale: float = 1.0, title: str = ""):
    """The frontier figure: max torque rate against maneuver time (matplotlib figure).

    ``rate_scale`` converts SI rates to ``rate_unit`` for the axis.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    pts = sorted(result.points, key=lambda p: p.rate)
    r = np.array([p.rate for p in pts])
    tf = np.array([p.tf for p in pts])
    cert = np.array([p.certified for p in pts])
    r_lo = min(r.min(), *(p.max_rate for p in result.profiles)) / 1.5
    r_hi = max(r.max(), *(p.max_rate for p in result.profiles)) * 1.5
    rr = np.geomspace(r_lo, r_hi, 200)
    ax.plot(result.rigid_bound(rr), rr * rate_scale, "k--", lw=1,
            label="rigid body, rate-limited (closed form, a lower bound)")
    ax.axvline(result.tf_bang_bang, color="0.6", lw=1, ls=":", label="rigid bang-bang")
    ax.plot(tf, r * rate_scale, "-", color="C0", lw=1.5)
    ax.plot(tf[cert], r[cert] * rate_scale, "o", color="C0",
            label=f"minimum time, rigid + {pts[0].n_flexible} modes (certified)")
    if np.any(~cert):
        ax.plot(tf[~cert], r[~cert] * rate_scale, "o", mfc="none", color="C3",
                label="minimum time, NOT certified")
    for name, color in (("torque-shaped", "C1"), ("versine", "C2")):
        fam = [p for p in result.profiles if p.name == name]
        ax.plot([p.tf for p in fam], [p.max_rate * rate_scale for p in fam], "s-", color=color,
                ms=4, label=f"{name} (Eqs 12-16)" if name == "torque-shaped" else name)
        if name == "torque-shaped":
            for p in fam:
                ax.annotate(f"{p.alpha:g}", (p.tf, p.max_rate * rate_scale), fontsize=7,
                            xytext=(4, 2), textcoords="offset points", color=color)
    ax.set_yscale("log")
    ax.set_xlabel("maneuver time tf [s]")
    ax.set_ylabel(f"max torque rate |du/dt| [{rate_unit}]")
    ax.set_title(title or "near-minimum-time frontier (labels: alpha)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    if path is not None:
        from slewopt._io import atomic_write

        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, format=str(path).rsplit(
            ".", 1)[-1].lower()))
    return fig
