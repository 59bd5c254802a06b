"""The result of a minimum-time solve: numbers, histories, certificate; JSON, NPZ and a plot."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from slewopt import __version__
from slewopt._io import atomic_write
from slewopt.model.modal import ModalModel
from slewopt.ocp.bangbang import BangBang
from slewopt.ocp.certificate import Certificate
from slewopt.ocp.modalflow import ModalFlow
from slewopt.ocp.nlp import CollocationSolution
from slewopt.ocp.switching import RefinementInfo
from slewopt.references.profile import Profile, Segment
from slewopt.references.response import open_loop_response

__all__ = ["MinTimeProfile", "MinTimeResult", "model_kind"]


def _costate_samples(modal: ModalModel, lam_f: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """``expm(A^T tau) lam_f`` for each ``tau`` (closed form for a modal plant)."""
    A = np.asarray(modal.A)
    flow = ModalFlow.of(A, np.asarray(modal.B[:, 0]))
    if flow is not None:
        return flow.adjoint(lam_f, tau)
    import scipy.linalg

    return np.stack([scipy.linalg.expm(A.T * s) @ lam_f for s in tau])


def model_kind(modal: ModalModel) -> str:
    """``"exact"`` (characteristic-equation modes), ``"fe"`` (finite elements) or ``"lumped"``."""
    if "exact_modes" in modal.model.info:
        return "exact"
    return "lumped" if modal.model.kind == "lumped" else "fe"


@dataclass(frozen=True)
class MinTimeProfile(Profile):
    """A bang-bang torque history as a reference :class:`Profile` (e.g. the flexible optimum).

    The rigid states are those of the plant's rigid mode (inertia ``inertia``) under the torque.
    """

    bang: BangBang
    inertia: float
    start: float = 0.0
    name: str = "minimum-time"
    tf: float = field(init=False)
    u_max: float = field(init=False)
    angle: float = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "tf", float(self.bang.tf))
        object.__setattr__(self, "u_max", float(self.bang.u_max))
        t = np.array([0.0, *self.bang.switch_times, self.bang.tf])
        u = self.bang.first_sign * self.bang.u_max * (-1.0) ** np.arange(t.size - 1)
        rate = np.concatenate([[0.0], np.cumsum(u * np.diff(t))]) / self.inertia
        theta = np.concatenate([[0.0], np.cumsum(rate[:-1] * np.diff(t)
                                                 + 0.5 * u / self.inertia * np.diff(t) ** 2)])
        object.__setattr__(self, "angle", float(theta[-1]))
        object.__setattr__(self, "_knots", (t, u, rate, theta))

    def segments(self) -> tuple[Segment, ...]:
        t, u, _, _ = self._knots
        return tuple(Segment(a, b, (v,)) for a, b, v in zip(t[:-1], t[1:], u, strict=True))

    def torque(self, t):
        tt = np.asarray(t, float)
        out = np.where((tt >= 0) & (tt < self.tf), self.bang.control(np.clip(tt, 0, self.tf)), 0.0)
        return float(out) if np.ndim(t) == 0 else out

    def states(self, t):
        knots, u, rate, theta = self._knots
        tt = np.clip(np.asarray(t, float), 0.0, self.tf)
        i = np.clip(np.searchsorted(knots, tt, side="right") - 1, 0, u.size - 1)
        dt = tt - knots[i]
        acc = np.where(np.asarray(t) >= self.tf, 0.0, u[i] / self.inertia)
        r = np.where(np.asarray(t) >= self.tf, 0.0, rate[i] + u[i] / self.inertia * dt)
        th = self.start + np.where(np.asarray(t) >= self.tf, theta[-1],
                                   theta[i] + rate[i] * dt + 0.5 * u[i] / self.inertia * dt**2)
        if np.ndim(t) == 0:
            return float(th), float(r), float(acc)
        return th, r, acc


@dataclass(frozen=True)
class MinTimeResult:
    """A minimum-time rest-to-rest slew and the evidence for it.

    Attributes
    ----------
    tf : float
        Maneuver time [s].
    tf_rigid : float
        Rigid bang-bang time of the same plant (rigid inertia) and bound [s].
    switch_times : tuple of float
        Switches of the bang-bang control [s] (empty for uncertified collocation-only results).
    first_sign : int
        Sign of the first arc.
    certified : bool
        Pontryagin's conditions verified (sufficient for this linear problem).
    reasons : tuple of str
        Why it is not certified (empty when it is).
    terminal_error : float
        Relative terminal state error from an independent integrator (nan if not checked).
    solve_seconds : float
        Wall time of the whole pipeline.
    t, x, u : ndarray
        Time grid, modal states and control along the slew (exact propagation for bang-bang
        results, the collocation points otherwise).
    costate, sigma : ndarray or None
        Costates and switching function on ``t`` (certified pipeline only).
    collocation : CollocationSolution or None
        The direct-collocation solution the pipeline started from (``None`` when the costate
        continuation answered without one).
    refinement : RefinementInfo or None
        Newton refinement statistics.
    certificate : Certificate or None
        The Pontryagin check.
    seed : str
        Which structure candidate gave the answer.
    tried : tuple of str
        Candidates that failed, and why.
    options : dict
        What produced it (transcription, mesh, limits), with the package version.
    """

    tf: float
    tf_rigid: float
    switch_times: tuple[float, ...]
    first_sign: int
    u_max: float
    certified: bool
    reasons: tuple[str, ...]
    terminal_error: float
    solve_seconds: float
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    costate: np.ndarray | None
    sigma: np.ndarray | None
    collocation: CollocationSolution | None
    refinement: RefinementInfo | None
    certificate: Certificate | None
    seed: str
    tried: tuple[str, ...]
    options: dict
    modal: ModalModel | None = field(default=None, repr=False)
    start: float = 0.0
    angle: float = 0.0

    # ---------------------------------------------------------------- constructors
    @classmethod
    def from_bang_bang(cls, *, modal, start, angle, u_max, tf_rigid, collocation, options,
                       bang: BangBang, refinement, certificate, seed, tried, seconds):
        """Result of the refined, checked bang-bang solution."""
        inertia = 1.0 / float(modal.Phi[:, 0] @ modal.model.slewed) ** 2
        prof = MinTimeProfile(bang, inertia, start)
        r = open_loop_response(modal, prof, max_samples=20_000)
        keep = r.t <= bang.tf
        t = r.t[keep]
        lam = None
        if certificate is not None:
            lam = _costate_samples(modal, certificate.costate_final,
                                   bang.tf - t[:: max(1, t.size // 400)])
        return cls(
            tf=float(bang.tf), tf_rigid=float(tf_rigid), switch_times=tuple(bang.switch_times),
            first_sign=int(bang.first_sign), u_max=float(u_max),
            certified=bool(certificate.certified), reasons=tuple(certificate.reasons),
            terminal_error=float(certificate.terminal_error), solve_seconds=float(seconds),
            t=t, x=r.x[keep], u=r.u[keep], costate=lam,
            sigma=np.interp(t, certificate.t, certificate.sigma),
            collocation=collocation, refinement=refinement, certificate=certificate, seed=seed,
            tried=tried, options={**options, "version": __version__}, modal=modal,
            start=start, angle=angle,
        )

    @classmethod
    def from_collocation(cls, *, modal, start, angle, u_max, tf_rigid, collocation, options,
                         seconds, reason):
        """Result that stops at the collocation solution (never certified)."""
        col = collocation
        return cls(
            tf=float(col.tf), tf_rigid=float(tf_rigid), switch_times=(), first_sign=0,
            u_max=float(u_max), certified=False, reasons=(reason,), terminal_error=math.nan,
            solve_seconds=float(seconds), t=col.t, x=col.x, u=col.u, costate=None, sigma=None,
            collocation=col, refinement=None, certificate=None, seed="collocation", tried=(),
            options={**options, "version": __version__}, modal=modal, start=start, angle=angle,
        )

    # ---------------------------------------------------------------- views
    def profile(self) -> MinTimeProfile:
        """The optimal torque as a reference profile (bang-bang results only)."""
        if not self.switch_times and self.first_sign == 0:
            raise ValueError("this result has no bang-bang control (collocation only)")
        inertia = 1.0 / float(self.modal.Phi[:, 0] @ self.modal.model.slewed) ** 2
        bang = BangBang(self.u_max, self.first_sign, self.switch_times, self.tf)
        return MinTimeProfile(bang, inertia, self.start)

    def summary(self) -> dict:
        """The JSON summary (SI units)."""
        col = self.collocation
        return {
            "model": None if self.modal is None else model_kind(self.modal),
            "n_switches": len(self.switch_times),
            "tf": self.tf, "tf_rigid": self.tf_rigid, "switch_times": list(self.switch_times),
            "first_sign": self.first_sign, "u_max": self.u_max,
            "terminal_error": None if math.isnan(self.terminal_error) else self.terminal_error,
            "certified": self.certified, "reasons": list(self.reasons),
            "solve_seconds": self.solve_seconds,
            "n_flexible": None if self.modal is None else self.modal.n_modes - 1,
            "collocation": None if col is None else {
                "transcription": col.transcription, "tf": col.tf,
                "n_intervals": col.n_intervals, "status": col.stats.status,
                "iterations": col.stats.iterations, "solve_seconds": col.stats.solve_seconds},
            "refinement": None if self.refinement is None else {
                "residual": self.refinement.residual, "iterations": self.refinement.iterations,
                "converged": self.refinement.converged},
            "certificate": None if self.certificate is None else {
                "max_switching_residual": self.certificate.max_switching_residual,
                "hamiltonian_residual": self.certificate.hamiltonian_residual,
                "sign_ok": self.certificate.sign_ok,
                "argument": self.certificate.argument,
                "integrator": self.certificate.integrator},
            "seed": self.seed, "tried": list(self.tried), "options": self.options,
        }

    def save(self, json_path: str | Path, npz_path: str | Path | None = None) -> None:
        """Write the summary as JSON and the histories as NPZ (each written atomically)."""
        text = json.dumps(self.summary(), indent=2, allow_nan=False, default=float)
        atomic_write(json_path, lambda tmp: tmp.write_text(text))
        if npz_path is not None:
            arrays = {"t": self.t, "x": self.x, "u": self.u}
            if self.sigma is not None:
                arrays["sigma"] = self.sigma

            def write(tmp: Path) -> None:
                with open(tmp, "wb") as fh:
                    np.savez(fh, **arrays)

            atomic_write(npz_path, write)

    def plot(self, path=None, *, units=None, readout=None):
        """Control, switching function and hub angle / tip deflection (matplotlib figure), in
        ``units`` / ``readout`` (the problem's display units; default SI, a rotation)."""
        from slewopt.ocp.plots import plot_min_time

        return plot_min_time(self, path, units=units, readout=readout)
