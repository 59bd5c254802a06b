"""Robust minimum-time slews: insensitive to frequency error, or exact on several plants.

Both are linear time-invariant minimum-time problems, so the bang-bang machinery of
:mod:`slewopt.ocp.switching` applies unchanged (fixed-grid LP seed :func:`lp_min_time`, Newton
on the switch times :func:`refine_switch_times`, Pontryagin certificate :func:`certify`):

* **zero frequency derivative** (the robust time-optimal slews of the literature): each
  modeled flexible mode ``eta'' = -omega^2 eta - 2 zeta omega eta' + b u`` gets the sensitivity
  ``sigma = omega d eta / d omega`` (mode shape and ``b`` fixed, as a stiffness error does),
  ``sigma'' = -omega^2 sigma - 2 zeta omega sigma' - 2 omega^2 eta - 2 zeta omega eta'``;
  the terminal state of ``(eta, sigma)`` is required at rest, i.e. the residual vibration and
  its first derivative with respect to every modeled frequency vanish;
* **several plants** (``factors``): the flexible modes of every plant whose frequencies are the
  nominal ones times a factor (exactly a stiffness scaled by the factor squared), driven by the
  same torque and sharing the rigid mode, all required at rest.

The stacked state is laid out as ``(positions, velocities)`` so that tolerances stay relative
to the slew. The robustness band of a profile is :func:`slewopt.references.compare.
frequency_robustness`, at ``1e-3`` of the rigid bang-bang's residual energy, as
``slewopt compare`` reports it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from slewopt.model.modal import ModalModel
from slewopt.ocp.arcs import (
    Arc,
    ArcRefinementError,
    RateLimitedSystem,
    optimize_arcs,
    single_threaded_blas,
)
from slewopt.ocp.bangbang import BangBang
from slewopt.ocp.certificate import certify
from slewopt.ocp.gridlp import lp_min_time
from slewopt.ocp.problem import double_integrator_min_time
from slewopt.ocp.result import MinTimeProfile
from slewopt.ocp.switching import SwitchRefinementError, refine_switch_times
from slewopt.references.compare import frequency_robustness
from slewopt.references.response import final_states
from slewopt.references.torque_shaped import BangBangProfile

__all__ = ["RobustResult", "RobustSystem", "robust_system", "robustness_band", "solve_robust"]


@dataclass(frozen=True, eq=False)
class RobustSystem:
    """The stacked linear system ``x' = A x + b u`` of a robust minimum-time problem.

    Attributes
    ----------
    A : ndarray, shape (n, n)
    b : ndarray, shape (n,)
    x0, xf : ndarray
        Rest states at the start and the end.
    labels : tuple of str
        What each position coordinate is (``"rigid"``, ``"mode 1"``, ``"d mode 1 / d ln w"``,
        ``"mode 1 x 1.05"``, ...).
    """

    A: np.ndarray
    b: np.ndarray
    x0: np.ndarray
    xf: np.ndarray
    labels: tuple[str, ...]


def robust_system(modal: ModalModel, start: float, angle: float, *, derivative: bool = True,
                  factors: Sequence[float] = ()) -> RobustSystem:
    """Build the stacked system (see the module docstring).

    Parameters
    ----------
    modal : ModalModel
        Nominal plant, rigid mode plus flexible modes.
    start, angle : float
        Initial slewed coordinate and slew (SI).
    derivative : bool
        Add the frequency sensitivities of every flexible mode (of every plant).
    factors : sequence of float
        Frequency factors of extra plants (> 0, != 1, distinct).

    Returns
    -------
    RobustSystem
    """
    facs = [float(f) for f in factors]
    for f in facs:
        if not (math.isfinite(f) and f > 0):
            raise ValueError(f"--robust-models factor {f!r}: must be a finite number > 0")
    if len({round(f, 12) for f in [1.0, *facs]}) != len(facs) + 1:
        raise ValueError(f"--robust-models factors {facs}: must be distinct and differ from 1")
    if modal.n_modes < 2:
        raise ValueError("a robust slew needs at least one flexible mode (--modes >= 1)")
    b_modal = np.asarray(modal.B[modal.n_modes:, 0], float)
    omega, zeta = np.asarray(modal.omega, float), np.asarray(modal.zeta, float)
    # second-order blocks: (stiffness rows K, damping rows Dm, input column), coupled
    blocks: list[tuple[str, float, float, float, int | None]] = [("rigid", 0.0, 0.0, b_modal[0],
                                                                  None)]
    for fac in [1.0, *facs]:
        tag = "" if fac == 1.0 else f" x {fac:g}"
        for k in range(1, modal.n_modes):
            blocks.append((f"mode {k}{tag}", omega[k] * fac, zeta[k], b_modal[k], None))
            if derivative:
                blocks.append((f"d mode {k}{tag} / d ln w", omega[k] * fac, zeta[k], 0.0,
                               len(blocks) - 1))
    q = len(blocks)
    K, Dm = np.zeros((q, q)), np.zeros((q, q))
    bq = np.zeros(q)
    for i, (_, w, z, bi, parent) in enumerate(blocks):
        K[i, i] = w * w
        Dm[i, i] = 2 * z * w
        bq[i] = bi
        if parent is not None:  # sigma'' = ... - 2 w^2 eta - 2 z w eta'
            K[i, parent] = 2 * w * w
            Dm[i, parent] = 2 * z * w
    A = np.block([[np.zeros((q, q)), np.eye(q)], [-K, -Dm]])
    b = np.concatenate([np.zeros(q), bq])
    x0 = np.zeros(2 * q)
    xf = np.zeros(2 * q)
    x0[0] = modal.rest_state(start)[0]
    xf[0] = modal.rest_state(start + angle)[0]
    return RobustSystem(A, b, x0, xf, tuple(blk[0] for blk in blocks))


@dataclass(frozen=True)
class RobustResult:
    """A robust minimum-time slew and the evidence for it.

    Attributes
    ----------
    tf, tf_nominal, tf_rigid : float
        Robust minimum time, the nominal (non-robust) minimum time of the same modes, and the
        rigid bang-bang time [s].
    switch_times : tuple of float
    first_sign : int
    u_max : float
    certified : bool
    reasons : tuple of str
    terminal_error : float
        Relative terminal error of the stacked system (independent DOP853 re-simulation).
    nominal_certified : bool
    derivative : bool
    factors : tuple of float
    band, band_nominal, band_shaped : tuple of float
        Frequency-factor bands (residual energy below ``level``) of the robust slew, of the
        nominal minimum-time slew and of the torque-shaped profile (problem's alpha).
    tf_shaped : float
    level : float
        Residual-energy level of the bands [J] (1e-3 of the rigid bang-bang's).
    solve_seconds : float
    n_flexible : int
    seed : str
    """

    tf: float
    tf_nominal: float
    tf_rigid: float
    switch_times: tuple[float, ...]
    first_sign: int
    u_max: float
    certified: bool
    reasons: tuple[str, ...]
    terminal_error: float
    nominal_certified: bool
    derivative: bool
    factors: tuple[float, ...]
    band: tuple[float, float] = field(default=(math.nan, math.nan))
    band_nominal: tuple[float, float] = field(default=(math.nan, math.nan))
    band_shaped: tuple[float, float] = field(default=(math.nan, math.nan))
    tf_shaped: float = math.nan
    level: float = math.nan
    solve_seconds: float = 0.0
    n_flexible: int = 0
    seed: str = ""

    def summary(self) -> dict:
        """JSON summary (SI)."""
        return {
            "tf": self.tf, "tf_nominal": self.tf_nominal, "tf_rigid": self.tf_rigid,
            "switch_times": list(self.switch_times), "n_switches": len(self.switch_times),
            "first_sign": self.first_sign, "u_max": self.u_max,
            "terminal_error": self.terminal_error, "certified": self.certified,
            "reasons": list(self.reasons), "nominal_certified": self.nominal_certified,
            "robust": {"derivative": self.derivative, "factors": list(self.factors)},
            "band": list(self.band), "band_nominal": list(self.band_nominal),
            "band_torque_shaped": list(self.band_shaped), "tf_torque_shaped": self.tf_shaped,
            "band_level": self.level, "solve_seconds": self.solve_seconds,
            "n_flexible": self.n_flexible, "seed": self.seed,
        }


def _solve_bang(A, b, x0, xf, u_max, tf_guess, n_steps, say, label):
    """LP seed, Newton on the switch times, certificate: ``(bang, cert, seed, tried)``."""
    tried: list[str] = []
    best = None
    for steps in n_steps:
        say(f"{label}: fixed-grid LP ({steps} steps)")
        try:
            grid = lp_min_time(A, b, x0, xf, u_max, n_steps=steps, tf_guess=tf_guess)
        except RuntimeError as exc:
            tried.append(f"fixed-grid LP ({steps} steps): {exc}")
            continue
        seeds = [("primal", *_primal_switches(grid.u / u_max, grid.t)),
                 ("dual", grid.first_sign, list(grid.switch_guess))]
        for kind, first, times in seeds:
            times = [t for t in times if 0 < t < grid.tf_feasible]
            name = f"fixed-grid LP ({steps} steps, {kind})"
            say(f"{label}: refining {len(times)} switches from the {name}")
            try:
                bang, _ = refine_switch_times(A, b, x0, xf, u_max, first, times,
                                              grid.tf_feasible)
            except (SwitchRefinementError, ValueError, np.linalg.LinAlgError) as exc:
                tried.append(f"{name}: refinement failed ({exc})")
                if len(times) + 1 <= x0.size:
                    continue
                try:  # underdetermined: go straight to the fastest member of the family
                    bang = BangBang(u_max, first, tuple(times), grid.tf_feasible)
                except ValueError:
                    continue
            cert = certify(A, b, x0, xf, bang)
            if cert.certified:
                return bang, cert, name, tried
            tried.append(f"{name}: not certified ({'; '.join(cert.reasons)})")
            if best is None:
                best = (bang, cert, name)
            if bang.n_switches + 1 > x0.size:  # underdetermined: fastest member of the family
                say(f"{label}: fastest switch times for {bang.n_switches} switches (SLSQP)")
                try:
                    bang = _fastest(A, b, x0, xf, u_max, bang)
                except (ArcRefinementError, ValueError, np.linalg.LinAlgError) as exc:
                    tried.append(f"{name}, SLSQP: {exc}")
                    continue
                cert = certify(A, b, x0, xf, bang)
                if cert.certified:
                    return bang, cert, f"{name}, SLSQP", tried
                tried.append(f"{name}, SLSQP: not certified ({'; '.join(cert.reasons)})")
    if best is None:
        raise RuntimeError(f"{label}: no switch structure found; " + "; ".join(tried))
    return (*best, tried)


def _fastest(A, b, x0, xf, u_max, bang: BangBang) -> BangBang:
    """The fastest switch times with ``bang``'s switch count that reach the target."""
    sys = RateLimitedSystem.plain(A, b, x0, xf, u_max, bang.tf)
    arcs = [Arc(float(v / u_max), t1 - t0) for t0, t1, v in bang.segments()]
    arcs, _ = optimize_arcs(sys, arcs)
    edges = np.cumsum([a.duration for a in arcs])
    return BangBang(u_max, 1 if arcs[0].value > 0 else -1, tuple(edges[:-1]), float(edges[-1]))


def _primal_switches(u: np.ndarray, t: np.ndarray, full: float = 0.999) -> tuple[int, list[float]]:
    """First sign and switch times of a grid control ``u`` (scaled to ``[-1, 1]``): steps at
    an intermediate value hold a switch (or a short opposite pair) at the fraction it implies."""
    sign = np.where(u >= full, 1, np.where(u <= -full, -1, 0))
    nz = np.flatnonzero(sign)
    if nz.size == 0:
        raise RuntimeError("the grid control never saturates")
    cur = int(sign[nz[0]])
    first = cur
    out: list[float] = []
    for j in range(u.size):
        h = t[j + 1] - t[j]
        if sign[j] != 0:
            if sign[j] != cur:
                out.append(float(t[j]))
                cur = int(sign[j])
            continue
        nxt = next((int(x) for x in sign[j + 1:] if x != 0), -cur)
        if nxt != cur:
            out.append(float(t[j] + h * (1 + cur * u[j]) / 2))
            cur = nxt
        else:
            beta = (1 - cur * u[j]) / 2
            out += [float(t[j] + h * (1 - beta) / 2), float(t[j] + h * (1 + beta) / 2)]
    return first, out


def robustness_band(modal: ModalModel, profile, level: float,
                    factors: np.ndarray | None = None) -> tuple[float, float]:
    """Frequency factors around 1 where ``profile``'s residual energy stays below ``level``."""
    factors = np.linspace(0.5, 1.5, 201) if factors is None else factors
    band = frequency_robustness(modal, profile, factors, level).band
    return float(band[0]), float(band[1])


def _solve_robust(
    modal: ModalModel,
    start: float,
    angle: float,
    u_max: float,
    *,
    derivative: bool = True,
    factors: Sequence[float] = (),
    alpha: float | None = None,
    n_steps: Sequence[int] = (2000, 4000),
    progress: Callable[[str], None] | None = None,
) -> RobustResult:
    """Robust minimum-time rest-to-rest slew, certified, with its robustness band.

    Parameters
    ----------
    modal : ModalModel
        Nominal plant (rigid + flexible modes).
    start, angle, u_max : float
        Maneuver (SI).
    derivative : bool
        Require the frequency derivatives of the terminal state zero.
    factors : sequence of float
        Frequency factors of extra plants required at rest too.
    alpha : float, optional
        Torque-shaping parameter of the profile the band is compared with (default: none).
    n_steps : sequence of int
        Grid sizes of the LP seed, tried in turn.
    progress : callable, optional

    Returns
    -------
    RobustResult
    """
    if not derivative and not factors:
        raise ValueError("a robust slew needs the frequency derivative (--robust) or extra "
                         "plants (--robust-models)")
    say = progress or (lambda _m: None)
    t0 = time.perf_counter()
    inertia = 1.0 / float(modal.Phi[:, 0] @ modal.model.slewed) ** 2
    tf_rigid = double_integrator_min_time(abs(angle), 0.0, 0.0, u_max / inertia)
    x0n, xfn = modal.rest_state(start), modal.rest_state(start + angle)
    Bn = np.asarray(modal.B[:, 0], float)
    nominal, ncert, _, _ = _solve_bang(np.asarray(modal.A), Bn, x0n, xfn, u_max, tf_rigid,
                                       n_steps, say, "nominal")
    rs = robust_system(modal, start, angle, derivative=derivative, factors=factors)
    bang, cert, seed, tried = _solve_bang(rs.A, rs.b, rs.x0, rs.xf, u_max, nominal.tf, n_steps,
                                          say, "robust")
    seconds = time.perf_counter() - t0
    say("robustness bands")
    bb = BangBangProfile(angle, u_max, inertia, start=start)
    level = 1e-3 * float(modal.energy(final_states(modal, [bb])[0]))
    band = band_nom = band_sh = (math.nan, math.nan)
    tf_sh = math.nan
    if level > 0:
        band = robustness_band(modal, MinTimeProfile(bang, inertia, start), level)
        band_nom = robustness_band(modal, MinTimeProfile(nominal, inertia, start), level)
        if alpha is not None:
            from slewopt.references.torque_shaped import TorqueShapedProfile

            shaped = TorqueShapedProfile(angle, u_max, inertia, alpha, start=start)
            tf_sh = shaped.tf
            band_sh = robustness_band(modal, shaped, level)
    return RobustResult(
        tf=bang.tf, tf_nominal=nominal.tf, tf_rigid=tf_rigid,
        switch_times=tuple(bang.switch_times), first_sign=bang.first_sign, u_max=float(u_max),
        certified=cert.certified, reasons=tuple(cert.reasons) + (() if cert.certified else
                                                                 tuple(tried)),
        terminal_error=cert.terminal_error, nominal_certified=ncert.certified,
        derivative=derivative, factors=tuple(float(f) for f in factors), band=band,
        band_nominal=band_nom, band_shaped=band_sh, tf_shaped=tf_sh, level=level,
        solve_seconds=seconds, n_flexible=modal.n_modes - 1, seed=seed,
    )



def solve_robust(*args, **kwargs):
    with single_threaded_blas():
        return _solve_robust(*args, **kwargs)


solve_robust.__doc__ = _solve_robust.__doc__
solve_robust.__wrapped__ = _solve_robust  # its signature, for inspect and help()
