"""Any reference a loop can fly, built from its spec: ``slewopt.reference(problem, spec)``.

A spec (:mod:`slewopt.references.spec`) names a reference; :func:`build_reference` designs it
as ``slewopt compare`` does (the problem's design inertia and torque limit) and returns a
:class:`SlewReference` carrying two profiles of the same torque shape:

- ``rigid``: law II's rigid reference (Eq 17). The shaped families (torque-shaped, bang-bang,
  versine, the input-shaped bang-bangs) are designed with the problem's *design* inertia
  (``[design] inertia``, else the structure's), exactly as ``compare`` and today's law II.
- ``flexible``: the profile whose open-loop response on the design modal model is Eq 20's
  reference (law exact). It must bring that model's rigid mode to rest on the target, so it is
  the same family designed with the *model's* rigid inertia.

The solved references (``mintime``, ``frontier``, ``robust``, ``robust-models``) are certified
optimal slews of rigid + N modes of the structure (default N = 2, the model kind of the design
model unless ``model=`` says): their torque brings *that model's* rigid mode (inertia ``J``,
the structure's total inertia) to rest on the target and no other inertia, so both profiles are
the solved torque with the model's ``J`` (the problem's ``[design] inertia`` does not apply: a
rigid reference integrated with another inertia would end off the target). An uncertified
solve is refused with its reasons.

A file (CSV or NPZ of time and torque, in the problem's units) is a piecewise-linear torque
(:class:`~slewopt.references.tabulated.PiecewiseLinearProfile`); ``rigid`` integrates it with
the design inertia and must end at rest on the target (net impulse within
:data:`~slewopt.references.tabulated.RATE_TOLERANCE` of the peak momentum, angle within
:data:`~slewopt.references.tabulated.ANGLE_TOLERANCE` of the slew), else it is refused with the
numbers; what remains within them (the sampling's residual) is removed exactly by a small
smooth torque over the table, zero at its ends (:func:`~slewopt.references.tabulated.at_rest`;
its peak is ``data["rest"]["correction_peak"]``). ``flexible`` is that torque scaled by
``J_model / J_design`` (identical when the problem gives no ``[design] inertia``), which ends
at rest on the target for the model.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from slewopt._io import atomic_write
from slewopt.design.sweeps import MU_RATE, mu_times
from slewopt.jobs.checks import check_elements, fit_modes
from slewopt.jobs.inputs import as_problem
from slewopt.jobs.mintime import check_rate_limit
from slewopt.jobs.mintime_variants import robust_factors
from slewopt.jobs.timescales import time_scales
from slewopt.loop.laws import Gains
from slewopt.loop.lyapunov import mu_history
from slewopt.model import DEFAULT_ELEMENTS, MODEL_KINDS, modal_model
from slewopt.model.modal import ModalModel
from slewopt.ocp.bangbang import BangBang
from slewopt.ocp.ratelimit import solve_rate_limited
from slewopt.ocp.result import MinTimeProfile, model_kind
from slewopt.ocp.robust import solve_robust
from slewopt.ocp.solve import solve_min_time
from slewopt.problem.readout import readout
from slewopt.problem.spec import LumpedStructure, Problem
from slewopt.problem.units import to_display
from slewopt.references.profile import Profile
from slewopt.references.response import open_loop_response
from slewopt.references.shapers import ShapedProfile, ei, zv, zvd, zvdd
from slewopt.references.spec import (
    CLOSED_LOOP_REFERENCES,
    DEFAULT_REFERENCE,
    SPEC_HELP,
    ReferenceSpec,
    parse_reference_spec,
)
from slewopt.references.tabulated import (
    ANGLE_TOLERANCE,
    RATE_TOLERANCE,
    PiecewiseLinearProfile,
    at_rest,
    read_torque_table,
    rest_errors,
)
from slewopt.references.torque_shaped import BangBangProfile, TorqueShapedProfile
from slewopt.references.versine import VersineProfile
from slewopt.results import JobResult, text_table

__all__ = ["CLOSED_LOOP_REFERENCES", "DEFAULT_REFERENCE", "SOLVED_MODES", "SPEC_HELP",
           "SlewReference", "build_reference", "peak_rate", "reference"]

SOLVED_MODES = 2
"""Flexible modes a solved reference (mintime, frontier, robust) is solved on by default (as
``slewopt mintime`` and ``compare``'s minimum-time row)."""

_SHAPERS = {"zv": zv, "zvd": zvd, "zvdd": zvdd, "ei": ei}


def peak_rate(profile: Profile) -> float:
    """``max |du/dt|`` of a profile [N m/s]: inf when its torque jumps (bang-bang, shapers).

    Exact for polynomial pieces up to cubic; trigonometric pieces sampled at 257 points.
    """
    segs = profile.segments()
    tol = 1e-9 * max(profile.u_max, 1e-300)
    prev = 0.0
    best = 0.0
    for seg in segs:
        if abs(float(seg(seg.t0)) - prev) > tol:
            return math.inf
        tau = np.linspace(0.0, seg.t1 - seg.t0, 257)
        d = np.zeros_like(tau)
        if len(seg.poly) > 1:
            dc = np.polynomial.polynomial.polyder(np.asarray(seg.poly))
            d = d + np.polynomial.polynomial.polyval(tau, dc)
            if len(dc) > 1:  # a quadratic derivative: include its vertex
                dd = np.polynomial.polynomial.polyder(dc)
                roots = np.polynomial.polynomial.polyroots(dd) if len(dd) > 1 else np.array(
                    [] if dd[0] else [0.0])
                for r in np.real(roots[np.isreal(roots)]):
                    if 0 <= r <= seg.t1 - seg.t0:
                        best = max(best, abs(float(np.polynomial.polynomial.polyval(r, dc))))
        if seg.cos_amp or seg.sin_amp:
            d = d + seg.nu * (-seg.cos_amp * np.sin(seg.nu * tau)
                              + seg.sin_amp * np.cos(seg.nu * tau))
        best = max(best, float(np.max(np.abs(d))))
        prev = float(seg(seg.t1))
    if abs(prev) > tol:
        return math.inf
    return best


def _rate_at(profile: Profile, t: np.ndarray) -> np.ndarray:
    """``du/dt`` at ``t`` (the piece starting at or before each time; 0 outside ``[0, tf)``)."""
    segs = profile.segments()
    out = np.zeros(t.size)
    for seg in segs:
        sel = (t >= seg.t0) & (t < seg.t1)
        if not sel.any():
            continue
        tau = t[sel] - seg.t0
        d = np.zeros(tau.size)
        if len(seg.poly) > 1:
            d += np.polynomial.polynomial.polyval(
                tau, np.polynomial.polynomial.polyder(np.asarray(seg.poly)))
        if seg.cos_amp or seg.sin_amp:
            d += seg.nu * (-seg.cos_amp * np.sin(seg.nu * tau)
                           + seg.sin_amp * np.cos(seg.nu * tau))
        out[sel] = d
    return out


def _output_unit(name: str, problem: Problem) -> tuple[str, str]:
    """(display unit, SI-to-display factor's unit) of a model output."""
    r = readout(problem)
    u = problem.units
    return {"theta": r.position, "position": r.position, "rate": r.rate,
            "root_shear": f"{u.torque}/{u.length}", "root_moment": u.torque,
            "root_quantity": u.torque, "tip_deflection": u.length}.get(name, ""), name


class SlewReference(JobResult):
    """A reference ready to fly (``slewopt.reference``): its rigid and flexible profiles.

    ``to_dict()``: ``spec`` (canonical text), ``name`` (display name), ``family``, the resolved
    ``parameters``, ``tf`` / ``tf_flexible`` [s], ``peak_torque`` (problem's torque unit),
    ``peak_rate`` (its torque unit per second; ``None`` when the torque jumps), the inertias
    the two profiles integrate with, whether a solved reference is ``certified`` and its
    ``terminal_error``; ``units``. ``arrays``: the rigid reference on ``[0, tf]`` (``t`` [s],
    ``torque`` [N m], ``theta`` [rad], ``rate`` [rad/s]). ``live``: ``(rigid, flexible,
    modal)``, the two :class:`~slewopt.references.profile.Profile` and the design modal model
    (``None`` for a loaded result).
    """

    kind = "reference"

    # ------------------------------------------------------------------ attributes
    @property
    def spec(self) -> str:
        """The canonical spec text (parses back to this reference)."""
        return str(self.data["spec"])

    @property
    def name(self) -> str:
        """Display name, e.g. ``"torque-shaped"``, ``"minimum-time (2 modes)"``."""
        return str(self.data["name"])

    @property
    def rigid(self) -> Profile:
        """Law II's rigid reference profile (``run_problem(..., profile=)``)."""
        return self._live(0)

    @property
    def flexible(self) -> Profile:
        """Eq 20's profile, for the design model's own rigid inertia (``flexible=``)."""
        return self._live(1)

    @property
    def modal(self) -> ModalModel:
        """The design modal model the reference was built for."""
        return self._live(2)

    @property
    def tf(self) -> float:
        """Maneuver time of the rigid reference [s]."""
        return float(self.data["tf"])

    @property
    def peak_torque(self) -> float:
        """``max |u|`` of the rigid reference, the problem's torque unit."""
        return float(self.data["peak_torque"])

    @property
    def peak_rate(self) -> float:
        """``max |du/dt|``, the problem's torque unit per second (inf when the torque jumps)."""
        v = self.data["peak_rate"]
        return math.inf if v is None else float(v)

    def _live(self, k: int):
        if self.live is None:
            raise ValueError("this reference was loaded from a file and has no profiles; "
                             "build it again with slewopt.reference(problem, spec)")
        return self.live[k]

    def run_kwargs(self) -> dict[str, Profile]:
        """``{"profile": rigid, "flexible": flexible}``: what
        :func:`~slewopt.loop.experiment.run_problem` (and ``run_problem_nonlinear``) take to
        fly this reference with law II or exact."""
        return {"profile": self.rigid, "flexible": self.flexible}

    # ------------------------------------------------------------------ Eq 22
    def mu(self, gains: Gains | np.ndarray | tuple, *, modal: ModalModel | None = None,
           beam_inertia: float | None = None, rate: float = MU_RATE
           ) -> tuple[np.ndarray, np.ndarray, float]:
        """mu(t) of Eq 22 along law II's rigid reference and its maximum.

        ``D() = ()_r - ()_ref``: the open-loop response of ``modal`` (default the design modal
        model this reference was built for: the structure as modelled, as Fig 7 and
        ``tune --max-mu`` use) to the rigid torque, minus the rigid reference;
        ``mu = |g1 D theta + g2 D theta' + g3 D rq| / g2``, sampled at ``rate`` Hz on
        ``[0, tf]`` (:func:`~slewopt.design.sweeps.mu_times`).

        Parameters
        ----------
        gains : Gains or array_like
            ``[g1, g2, g3]`` (SI), ``g2 > 0``.
        modal : ModalModel, optional
            The flexible model of ``()_r``.
        beam_inertia : float, optional
            ``J_b`` of the rigid root quantity (default: the problem's, as built).
        rate : float
            Samples per second.

        Returns
        -------
        t, mu : ndarray
            Times [s] and mu(t) [rad/s (or m/s)].
        mu_max : float
            ``max mu`` [rad/s].
        """
        g = gains if isinstance(gains, Gains) else Gains(*np.asarray(gains, float).ravel(),
                                                         allow_unstable=True)
        design = self.modal if modal is None else modal
        jb = float(self.data["beam_inertia_si"]) if beam_inertia is None else beam_inertia
        t = mu_times(self.rigid.tf, rate)
        mu, top = mu_history(design, self.rigid, g, jb, t)
        return t, mu, top

    # ------------------------------------------------------------------ export
    def sampled(self, rate: float | None = None, *, duration: float | None = None,
                modal: ModalModel | None = None) -> dict[str, tuple[str, np.ndarray]]:
        """The reference sampled every ``1 / rate`` s (default the loop's sample rate) from 0
        to ``duration`` (default the end of both profiles), in the problem's units: column
        header -> (unit, values). The flexible columns are Eq 20's reference: the open-loop
        response of ``modal`` (default the design model) to the flexible profile."""
        d = self.data
        rate = float(d["sample_rate_hz"]) if rate is None else float(rate)
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"rate = {rate!r}: must be a finite number > 0 [Hz]")
        rigid, flex = self.rigid, self.flexible
        end = max(rigid.tf, flex.tf) if duration is None else float(duration)
        if not (math.isfinite(end) and end > 0):
            raise ValueError(f"duration = {duration!r}: must be a finite number > 0 [s]")
        n = math.ceil(end * rate - 1e-9)
        if n + 1 > 10_000_000:
            raise ValueError(f"{n + 1} samples at {rate:g} Hz over {end:g} s: at most 1e7")
        t = np.arange(n + 1) / rate
        units = d["units"]
        eff, pos = units["peak_torque"], units["position"]
        k_eff, k_pos = to_display(1.0, eff), to_display(1.0, pos)
        th, w, _ = rigid.states(t)
        e, p = (("torque", "theta") if d.get("coordinate", "rotation") == "rotation"
                else ("force", "position"))
        cols = {"time": ("s", t),
                e: (eff, np.asarray(rigid.torque(t)) * k_eff),
                f"{e}_rate": (f"{eff}/s", _rate_at(rigid, t) * k_eff),
                f"{p}_rigid": (pos, np.asarray(th) * k_pos),
                "rate_rigid": (f"{pos}/s", np.asarray(w) * k_pos),
                f"{e}_flexible": (eff, np.asarray(flex.torque(t)) * k_eff)}
        design = self.modal if modal is None else modal
        r = open_loop_response(design, flex, times=t)
        out_units = d["output_units"]
        for name in design.output_names:
            unit = out_units.get(name, "")
            vals = r.output(name)
            cols[f"{name}_flexible"] = (unit or "SI", vals * to_display(1.0, unit) if unit
                                        else vals)
        return cols

    def save_csv(self, path: str | os.PathLike, rate: float | None = None, *,
                 duration: float | None = None, modal: ModalModel | None = None) -> Path:
        """Write :meth:`sampled` as CSV (one header row ``name [unit]``, no comment lines;
        written atomically); it reads back as a file reference and with ``pandas.read_csv``.
        A translation problem's columns say ``force`` and ``position`` for ``torque`` and
        ``theta``."""
        cols = self.sampled(rate, duration=duration, modal=modal)
        header = ",".join(f"{k} [{u}]" for k, (u, _) in cols.items())
        data = np.column_stack([v for _, v in cols.values()])
        lines = [header] + [",".join(repr(float(x)) for x in row) for row in data]
        text = "\n".join(lines) + "\n"
        return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))

    # ------------------------------------------------------------------ protocol
    def summary(self) -> str:
        """What ``slewopt.reference(...)`` is, in a few lines."""
        d = self.data
        u = d["units"]
        rate = "jumps (inf)" if d["peak_rate"] is None else f"{d['peak_rate']:.6g} {u['peak_rate']}"
        rows = [["tf (rigid, law II) [s]", f"{d['tf']:.6f}"],
                ["tf (flexible, Eq 20) [s]", f"{d['tf_flexible']:.6f}"],
                [f"peak torque [{u['peak_torque']}]", f"{d['peak_torque']:.6g}"],
                ["peak torque rate", rate],
                [f"rigid inertia [{u['rigid_inertia']}]", f"{d['rigid_inertia']:.6g}"],
                [f"flexible inertia [{u['flexible_inertia']}]", f"{d['flexible_inertia']:.6g}"]]
        if d["certified"] is not None:
            rows.append(["certified", "yes" if d["certified"] else "NO"])
            rows.append(["terminal error", f"{d['terminal_error']:.2e}"])
        if d.get("rest") is not None:
            rows.append(["net impulse / peak momentum", f"{d['rest']['rate']:.2e}"])
            rows.append(["angle miss / slew", f"{d['rest']['angle']:+.2e}"])
            rows.append([f"removed by a correction of at most [{u['peak_torque']}]",
                         f"{d['rest']['correction_peak']:.3g}"])
        params = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                           for k, v in d["parameters"].items())
        head = (f"{d['problem']}: reference {d['name']} (spec {d['spec']!r}"
                + (f"; {params}" if params else "") + ")")
        return "\n".join([head, text_table(["quantity", "value"], rows)])

    def table(self) -> dict[str, np.ndarray]:
        """The rigid reference: time [s], torque [N m], angle [rad], rate [rad/s]."""
        return {k: self.arrays[k] for k in ("t", "torque", "theta", "rate")}

    def figure(self, file=None):
        """Torque of both profiles and the rigid angle, in the problem's units."""
        from matplotlib.figure import Figure

        rigid, flex, _ = self.live
        d = self.data
        u = d["units"]
        k_eff, k_pos = to_display(1.0, u["peak_torque"]), to_display(1.0, u["position"])
        t = np.linspace(0.0, max(rigid.tf, flex.tf), 2001)
        fig = Figure(figsize=(8, 6), layout="constrained")
        a, b = fig.subplots(2, 1, sharex=True)
        a.plot(t, np.asarray(rigid.torque(t)) * k_eff, label="rigid (law II)")
        a.plot(t, np.asarray(flex.torque(t)) * k_eff, "--", label="flexible (Eq 20)")
        a.set(ylabel=f"torque [{u['peak_torque']}]", title=f"{d['name']} ({d['spec']})")
        a.legend()
        b.plot(t, np.asarray(rigid.states(t)[0]) * k_pos)
        b.set(xlabel="time [s]", ylabel=f"rigid angle [{u['position']}]")
        for ax in (a, b):
            ax.grid(True, alpha=0.3)
        if file is not None:
            atomic_write(file, lambda tmp: fig.savefig(tmp, dpi=130, bbox_inches="tight",
                                                       format=str(file).rsplit(".", 1)[-1]))
        return fig


def _solve_model(problem: Problem, spec: ReferenceSpec, modal: ModalModel,
                 elements: int) -> tuple[ModalModel, int, str]:
    kind = spec.get("model") or ("exact" if model_kind(modal) == "exact" else "fe")
    modes = fit_modes(problem, spec.get("modes"), SOLVED_MODES, elements,
                      lowest=1 if spec.name.startswith("robust") else 0,
                      flag=f"reference {spec.text!r}: modes")
    small = modal_model(problem, modes, kind, elements)
    return small, modes, kind


def _refuse_uncertified(spec: ReferenceSpec, what: str, certified: bool, reasons) -> None:
    if not certified:
        raise ValueError(f"reference {spec.text!r}: the {what} is not certified, refused: "
                         + "; ".join(reasons))


def build_reference(problem: Problem, spec: str | ReferenceSpec, modal: ModalModel, *,
                    elements: int = DEFAULT_ELEMENTS,
                    progress: Callable[[str], None] | None = None) -> SlewReference:
    """Design the reference ``spec`` for ``problem`` and the design modal model ``modal``.

    Parameters
    ----------
    problem : Problem
        Maneuver (angle, torque limit, alpha), design inertia, units; the structure the solved
        references are solved on (as modelled: its own damping).
    spec : str or ReferenceSpec
        See :mod:`slewopt.references.spec`.
    modal : ModalModel
        The design modal model: its rigid inertia designs the flexible profile, its first
        flexible mode tunes the input shapers (ZV, ZVD, ZVDD, EI), its kind is the solved
        references' default ``model``.
    elements : int
        Finite elements per beam of the solved references' model.
    progress : callable, optional
        Called with a line per stage.

    Returns
    -------
    SlewReference

    Raises
    ------
    ValueError
        A bad spec, a reference the problem cannot have (a shaper without a flexible mode, a
        rate limit out of range), an uncertified solve, a file not at rest on the target.
    """
    spec = parse_reference_spec(spec)
    say = progress or (lambda _m: None)
    m = problem.maneuver
    units = problem.units
    r = readout(problem)
    k_eff = to_display(1.0, units.torque)
    j_design = problem.design_inertia
    j_model = float(modal.model.rigid_inertia)
    u_lim = m.torque_limit
    params: dict[str, float | int | str] = {}
    certified: bool | None = None
    terminal: float | None = None
    rest = None
    name = spec.name
    if spec.name in ("torque-shaped", "versine"):
        alpha = float(spec.get("alpha", m.alpha))
        umax = u_lim if spec.get("umax") is None else float(spec.get("umax")) / k_eff
        if umax > u_lim * (1 + 1e-9):
            raise ValueError(f"reference {spec.text!r}: umax = {umax * k_eff:.6g} "
                             f"{units.torque} exceeds the torque limit {u_lim * k_eff:.6g} "
                             f"{units.torque} (the actuator would clip it; raise the limit, "
                             "e.g. simulate --umax, or lower umax)")
        params = {"alpha": alpha} | ({"umax": umax * k_eff} if spec.name == "torque-shaped"
                                     else {})
        family = TorqueShapedProfile if spec.name == "torque-shaped" else VersineProfile
        rigid = family(m.angle, umax, j_design, alpha, m.start)
        flexible = family(m.angle, umax, j_model, alpha, m.start)
    elif spec.name == "bang-bang":
        rigid = BangBangProfile(m.angle, u_lim, j_design, m.start)
        flexible = BangBangProfile(m.angle, u_lim, j_model, m.start)
    elif spec.name in _SHAPERS:
        if modal.n_modes < 2:
            raise ValueError(f"reference {spec.text!r}: an input shaper needs a flexible mode "
                             "of the design model (--modes >= 1)")
        w1, z1 = float(modal.omega[1]), float(modal.zeta[1])
        shaper = _SHAPERS[spec.name](w1, z1)
        rigid = ShapedProfile(BangBangProfile(m.angle, u_lim, j_design, m.start), shaper)
        flexible = ShapedProfile(BangBangProfile(m.angle, u_lim, j_model, m.start), shaper)
        name = rigid.name
        params = {"mode_1_hz": w1 / (2 * math.pi), "mode_1_damping": z1}
    elif spec.name in ("mintime", "frontier", "robust", "robust-models"):
        small, modes, kind = _solve_model(problem, spec, modal, elements)
        params = {"modes": modes, "model": kind}
        trouble = time_scales(small, m.angle, u_lim).problem(
            f"reference {spec.text!r}: modes",
            model_hint=kind != "exact" and not isinstance(problem.structure, LumpedStructure))
        if trouble:
            raise ValueError(trouble)
        j_small = 1.0 / float(small.Phi[:, 0] @ small.model.slewed) ** 2
        if spec.name == "mintime":
            say(f"minimum-time slew of rigid + {modes} modes ({kind})")
            opt = solve_min_time(small, m.start, m.angle, u_lim, progress=progress)
            _refuse_uncertified(spec, f"minimum-time slew of rigid + {modes} modes",
                                opt.certified, opt.reasons)
            prof: Profile = opt.profile()
            name = f"minimum-time ({modes} modes)"
            prof = MinTimeProfile(prof.bang, prof.inertia, m.start, name=name)
            terminal = float(opt.terminal_error)
        elif spec.name == "frontier":
            rate = float(spec.get("rate")) / k_eff
            check_rate_limit(problem, rate, float(spec.get("rate")),
                             flag=f"reference {spec.text!r}: rate")
            params = {"rate": rate * k_eff, **params}
            say(f"rate-limited minimum-time slew of rigid + {modes} modes")
            res = solve_rate_limited(small, m.start, m.angle, u_lim, rate, progress=progress)
            _refuse_uncertified(spec, "rate-limited minimum-time slew", res.certified,
                                res.reasons)
            edges = np.concatenate([[0.0], np.cumsum([a.duration for a in res.arcs])])
            name = f"frontier (rate {rate * k_eff:.6g} {units.torque}/s, {modes} modes)"
            prof = PiecewiseLinearProfile(edges, res.torque(edges), j_small, m.start, name=name)
            terminal = float(res.terminal_error)
        else:
            factors = ()
            if spec.name == "robust-models":
                if not problem.uncertainty.stiffness > 0:
                    raise ValueError(f"reference {spec.text!r}: the problem's [uncertainty] "
                                     "stiffness is 0, so there are no stiffness corners to "
                                     "bring to rest; give [uncertainty] stiffness")
                factors = robust_factors(spec.source, problem)
            if factors:
                params = {"factors": ",".join(f"{f:.6g}" for f in factors), **params}
            say(f"robust minimum-time slew of rigid + {modes} modes")
            res = solve_robust(small, m.start, m.angle, u_lim,
                               derivative=spec.name == "robust", factors=factors,
                               progress=progress)
            _refuse_uncertified(spec, "robust minimum-time slew", res.certified, res.reasons)
            name = (f"robust minimum-time ({modes} modes)" if spec.name == "robust" else
                    f"robust on {len(factors) + 1} plants ({modes} modes)")
            prof = MinTimeProfile(BangBang(res.u_max, res.first_sign, res.switch_times, res.tf),
                                  j_small, m.start, name=name)
            terminal = float(res.terminal_error)
        certified = True
        rigid = flexible = prof
    else:  # a file
        t, u = read_torque_table(spec.path, units.torque,
                                 dimension="torque" if r.rotation else "force",
                                 what=f"reference {spec.text!r}")
        peak = float(np.max(np.abs(u)))
        if peak > u_lim * (1 + 1e-9):
            raise ValueError(f"reference {spec.text!r}: peak torque {peak * k_eff:.6g} "
                             f"{units.torque} exceeds the torque limit {u_lim * k_eff:.6g} "
                             f"{units.torque} (the actuator would clip it)")
        name = Path(spec.path).name
        rigid = PiecewiseLinearProfile(t, u, j_design, m.start, name=name)
        e_rate, e_angle = rest_errors(rigid, m.angle)
        if not (e_rate <= RATE_TOLERANCE and abs(e_angle) <= ANGLE_TOLERANCE):
            pos = r.position
            raise ValueError(
                f"reference {spec.text!r}: does not end at rest on the target with the design "
                f"{'inertia' if r.rotation else 'mass'} "
                f"{j_design * to_display(1.0, units.inertia):.6g} {units.inertia}: net "
                f"impulse {rigid.net_impulse * k_eff:.6g} {units.torque}*s ({e_rate:.2e} of the "
                f"peak momentum, at most {RATE_TOLERANCE:g}), angle reached "
                f"{r.pos(rigid.start + rigid.angle):.9g} {pos} against the target "
                f"{r.pos(m.final):.9g} {pos} ({e_angle:+.2e} of the slew, at most "
                f"{ANGLE_TOLERANCE:g})")
        rigid, fix = at_rest(rigid, m.angle)
        flexible = PiecewiseLinearProfile(rigid.times, rigid.torques * (j_model / j_design),
                                          j_model, m.start, name=name)
        rest = {"rate": e_rate, "angle": e_angle, "correction_peak": fix * k_eff}
    tg = np.linspace(0.0, rigid.tf, 2001)
    th, w, _ = rigid.states(tg)
    k_in = to_display(1.0, units.inertia)
    pr = peak_rate(rigid)
    out_units = {nm: _output_unit(nm, problem)[0] for nm in modal.output_names}
    d = {
        "problem": problem.name, "spec": spec.text, "name": name, "family": spec.name,
        "parameters": params, "tf": rigid.tf, "tf_flexible": flexible.tf,
        "peak_torque": float(np.max(np.abs(rigid.torque(tg)))) * k_eff
        if spec.name != "file" else rigid.u_max * k_eff,
        "peak_rate": pr * k_eff,
        "rigid_inertia": rigid.inertia * k_in, "flexible_inertia": flexible.inertia * k_in,
        "design_inertia": j_design * k_in, "model_inertia": j_model * k_in,
        "certified": certified, "terminal_error": terminal, "rest": rest,
        "n_flexible": modal.n_modes - 1, "sample_rate_hz": problem.experiment.sample_rate,
        "beam_inertia_si": problem.beam_inertia, "output_units": out_units,
        "coordinate": "rotation" if r.rotation else "translation",
        "units": {"tf": "s", "tf_flexible": "s", "peak_torque": units.torque,
                  "peak_rate": f"{units.torque}/s", "rigid_inertia": units.inertia,
                  "flexible_inertia": units.inertia, "design_inertia": units.inertia,
                  "model_inertia": units.inertia, "position": r.position,
                  **({"umax": units.torque} if "umax" in params else {}),
                  **({"rate": f"{units.torque}/s"} if "rate" in params else {})},
    }
    arrays = {"t": tg, "torque": np.asarray(rigid.torque(tg)), "theta": np.asarray(th),
              "rate": np.asarray(w)}
    return SlewReference(d, arrays, (rigid, flexible, modal))


def reference(problem: Problem | str | os.PathLike, spec: str | ReferenceSpec = DEFAULT_REFERENCE,
              *, modes: int | None = None, elements: int = DEFAULT_ELEMENTS, model: str = "fe",
              progress: Callable[[str], None] | None = None) -> SlewReference:
    """Build the reference ``spec`` of the problem (``slewopt.reference``).

    Parameters
    ----------
    problem : Problem or path
        The problem, or its TOML file.
    spec : str or ReferenceSpec
        One of :data:`~slewopt.references.spec.SPEC_HELP` (default ``"torque-shaped"``).
    modes : int, optional
        Flexible modes of the design modal model (default 10, or all the model has), as
        ``simulate``'s.
    elements : int
        Finite elements per beam.
    model : str
        The design model: ``"fe"`` or ``"exact"``.
    progress : callable, optional
        Called with a line per stage.

    Returns
    -------
    SlewReference
        Its ``rigid`` and ``flexible`` profiles, ``tf``, peaks, ``save_csv``, ``mu``.
    """
    prob = as_problem(problem)
    elements = check_elements(elements)
    if model not in MODEL_KINDS:
        raise ValueError(f"model = {model!r}: must be one of {', '.join(MODEL_KINDS)}")
    spec = parse_reference_spec(spec)
    modes = fit_modes(prob, modes, 10, elements)
    modal = modal_model(prob, modes, model, elements)
    return build_reference(prob, spec, modal, elements=elements, progress=progress)
