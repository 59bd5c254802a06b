"""The minimum-time job: the true minimum-time rest-to-rest slew, certified or not.

``slewopt.min_time(problem, modes=2)`` is ``slewopt mintime PROBLEM --modes 2``; a rate limit
(``rate_limit`` or the file's ``maneuver.torque_rate_limit``) and ``robust`` /
``robust_models`` give the certified rate-limited and robust slews of
:mod:`slewopt.jobs.mintime_variants`, as the command's ``--rate-limit`` and ``--robust``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence

import numpy as np

from slewopt.jobs.checks import (
    check_arguments,
    check_elements,
    check_int,
    check_positive,
    fit_modes,
)
from slewopt.jobs.inputs import as_problem
from slewopt.jobs.mintime_variants import (
    RateLimitedMinTime,
    RobustMinTime,
    SlewTime,
    robust_factors,
    solve_rate_limited_job,
    solve_robust_job,
)
from slewopt.jobs.rigid_body import RigidMinTime, rigid_min_time
from slewopt.jobs.timescales import time_scales
from slewopt.model import DEFAULT_ELEMENTS, MODEL_KINDS, modal_model
from slewopt.ocp.problem import Dynamics, MinTimeOCP
from slewopt.ocp.result import MinTimeResult
from slewopt.ocp.solve import COLLOCATION_BUDGET, TRANSCRIPTIONS, solve_min_time
from slewopt.problem.load import load_problem
from slewopt.problem.readout import Readout, readout
from slewopt.problem.spec import DisplayUnits, LumpedStructure, Problem, RigidBodyProblem
from slewopt.problem.units import to_display
from slewopt.references.torque_shaped import TorqueShapedProfile
from slewopt.results import JobResult

__all__ = ["RATE_RANGE", "MinTime", "check_rate_limit", "min_time", "tf_digits"]


FEASIBLE_TERMINAL_ERROR = 1e-6
"""Relative terminal error below which an uncertified bang-bang candidate counts as a slew that
reaches the target, so that its ``tf`` bounds the minimum time from above."""

MAX_MESH = 20000
"""Most collocation intervals ``mesh`` may ask (the NLP grows with it)."""


class MinTime(SlewTime, JobResult):
    """A minimum-time slew and the evidence for it (``slewopt.min_time``).

    ``live`` is the :class:`~slewopt.ocp.result.MinTimeResult`; ``to_dict()`` is its
    summary (SI: the control's ``u_max`` in N m, times in s) with the problem's name, the
    torque-shaped time and the rate limit in the problem's units; ``arrays`` hold ``t`` [s],
    ``x`` (modal states), ``u`` [N m] and, when certified, ``sigma`` (the switching function).
    """

    kind = "min_time"

    @property
    def result(self) -> MinTimeResult | None:
        """The solver's result (``None`` for a loaded result)."""
        return self.live

    def summary(self) -> str:
        """The text ``slewopt mintime`` prints."""
        d = self.data
        cert = d["certificate"] or {}
        status = (f"certified optimal ({cert.get('argument')})" if d["certified"]
                  else "NOT certified")
        err = d.get("tf_error_estimate")
        if d["certified"]:
            tf_line = f"  tf            {d['tf']:.12f} s"
        else:
            tf_line = (f"  tf            {tf_digits(d['tf'], err)} s  (NOT certified; "
                       f"{d.get('tf_error_basis') or 'accuracy unknown'})")
        lines = [f"{d['problem']}: minimum-time slew, rigid + {d['modes']} flexible modes "
                 f"({d['model']} model): {status}",
                 tf_line,
                 f"  rigid tf      {d['tf_rigid']:.12f} s  (bang-bang on the plant's rigid "
                 f"inertia, +{100 * (d['tf'] / d['tf_rigid'] - 1):.4f} %)",
                 f"  torque-shaped {d['tf_torque_shaped']:.12f} s  (alpha = {d['alpha']:g}, "
                 "plant inertia)"]
        if d["rate_limit"] is not None:
            lines.append(f"  rate limit    |du/dt| <= {d['rate_limit']:g} "
                         f"{d['units']['rate_limit']}")
        if d["switch_times"]:
            times = ", ".join(f"{s:.9f}" for s in d["switch_times"])
            lines.append(f"  switches      {len(d['switch_times'])}: {times}")
            lines.append(f"  terminal error {d['terminal_error']:.2e} (independent "
                         f"{cert.get('integrator')} propagation)")
        lines += [f"  reason: {r}" for r in d["reasons"]]
        if not d["certified"]:
            lines += [f"  tried: {r}" for r in d["tried"]]
        c = d["collocation"]
        how = ("costate continuation" if c is None else
               f"collocation {c['transcription']}, {c['n_intervals']} intervals")
        lines.append(f"  solved in {d['solve_seconds']:.2f} s ({how}, seed: {d['seed']})")
        return "\n".join(lines)

    def table(self) -> dict[str, np.ndarray]:
        """The torque history: time [s] and torque [N m]."""
        return {"t": self.arrays["t"], "u": self.arrays["u"]}

    def figure(self, file=None):
        """Control with its switches, switching function, hub angle and tip deflection."""
        u = self.data["units"]
        units = DisplayUnits(torque=u.get("plot_effort", "N*m"), length=u.get("plot_length", "mm"))
        r = Readout(self.data.get("coordinate", "rotation") == "rotation",
                    u.get("plot_position", "deg"), units.torque, units.torque)
        return self.live.plot(file, units=units, readout=r)


RATE_RANGE = (1e-3, 1e3)
"""Torque-rate limits the rate-limited solver is given, as multiples of ``u_max / t_rigid``
(the torque limit over the rigid bang-bang time): below, the slew lasts over ten rigid times;
above, the ramps last under 1e-3 of the slew, nearly no limit, and resolving them ground for
minutes (1e4 on the paper's structure); 1e20 overflowed. Leave the limit out for the plain
minimum time."""


def check_rate_limit(problem: Problem, rate: float, given: float | None,
                     flag: str = "--rate-limit") -> None:
    """Refuse a torque-rate limit [SI] outside :data:`RATE_RANGE` (``given``: the value of
    ``flag`` as typed, else the file's ``maneuver.torque_rate_limit``)."""
    m = problem.maneuver
    tr = 2.0 * math.sqrt(problem.structure.total_inertia * abs(m.angle) / m.torque_limit)
    unit = f"{problem.units.torque}/s"
    per = to_display(1.0, problem.units.torque)
    lo, hi = (f * m.torque_limit / tr * per for f in RATE_RANGE)
    if not lo <= rate * per <= hi:
        field = "torque" if readout(problem).rotation else "force"
        name = flag if given is not None else f"maneuver.{field}_rate_limit"
        shown = f"{given:g}" if given is not None else f"{rate * per:g}"
        raise ValueError(f"{name} = {shown} {unit}: must be in [{lo:.3g}, {hi:.3g}] {unit} "
                         f"({RATE_RANGE[0]:g} to {RATE_RANGE[1]:g} times u_max / rigid time; "
                         "a larger limit is no limit: leave it out for the plain minimum time)")


def tf_digits(tf: float, error: float | None) -> str:
    """``tf`` with the decimals its estimated ``error`` supports (one digit past the error's
    first significant digit; 6 significant digits when the error is unknown)."""
    if error is None or not math.isfinite(error):
        return f"{tf:.6g}"
    if error <= 0:
        return f"{tf:.12f}"
    return f"{tf:.{max(0, min(12, 1 - math.floor(math.log10(error))))}f}"


def _tf_error(res: MinTimeResult, modal, m, transcription: str, time_budget=None,
              progress=None) -> tuple[float | None, str]:
    """The estimated error of an uncertified ``res.tf`` and what it rests on.

    A bang-bang candidate that reaches the target is a slew, so its ``tf`` bounds the minimum
    from above, and the rigid time bounds it from below: the error is at most their difference.
    A collocation answer gets the difference from the same collocation on half the mesh (the
    mesh-refinement difference, which exceeds the error of a convergent scheme of order >= 1).
    """
    term = res.terminal_error
    if res.switch_times and math.isfinite(term) and term <= FEASIBLE_TERMINAL_ERROR:
        err = res.tf - res.tf_rigid
        return err, (f"a slew that reaches the target (terminal error {term:.1e}), so the "
                     f"minimum time lies in [{res.tf_rigid:.9f}, {res.tf:.9f}] s: error <= "
                     f"{err:.2e} s")
    col = res.collocation
    if col is None or col.n_intervals < 4:
        return None, "accuracy unknown: no feasible slew and no collocation to compare"
    half = col.n_intervals // 2
    ocp = MinTimeOCP(Dynamics.from_model(modal), modal.rest_state(m.start),
                     modal.rest_state(m.start + m.angle), m.torque_limit,
                     tf_min=1e-3 * res.tf_rigid)
    try:
        if progress is not None:
            progress(f"error estimate: the collocation on {half} intervals")
        coarse = TRANSCRIPTIONS[transcription]().transcribe(
            ocp, half, progress=progress,
            time_budget=COLLOCATION_BUDGET if time_budget is None else time_budget).tf
    except RuntimeError as exc:
        return None, f"accuracy unknown: the collocation on {half} intervals failed ({exc})"
    err = abs(col.tf - coarse)
    return err, (f"collocation tf, estimated error {err:.2e} s: the difference from "
                 f"{half} intervals")


@check_arguments
def min_time(problem: Problem | RigidBodyProblem | str | os.PathLike,
             modes: int | None = None, *,
             elements: int = DEFAULT_ELEMENTS, model: str = "fe", method: str = "auto",
             transcription: str = "trapezoidal", mesh: int | None = None,
             rate_limit: float | None = None, robust: bool = False,
             robust_models: str | Sequence[float] | None = None,
             starts: int | None = None,
             progress: Callable[[str], None] | None = None,
             time_budget: float | None = None,
             ) -> MinTime | RateLimitedMinTime | RobustMinTime | RigidMinTime:
    """Solve the minimum-time rest-to-rest slew of the problem (``slewopt mintime``).

    A rigid-body problem (``kind = "rigid-body"``) is solved by
    :func:`~slewopt.jobs.rigid_body.rigid_min_time` (collocation from ``starts`` guesses on
    ``mesh`` intervals, switch-time refinement, re-simulation, first-order check); the other
    options are for flexible structures and refused for it.

    Parameters
    ----------
    problem : Problem, RigidBodyProblem or path
        The problem, or its TOML file.
    modes : int, optional
        Flexible modes of the model (0: the rigid body; default 2, or all the model has when
        fewer).
    elements : int
        Finite elements per beam.
    model : str
        Modal model: finite elements (``"fe"``) or the exact characteristic-equation modes
        (``"exact"``); lumped problems are exact either way.
    method : str
        ``"auto"`` (costate continuation, falling back to collocation), ``"costate"`` or
        ``"collocation"``; for the plain problem (no rate limit, not robust).
    transcription : str
        ``"trapezoidal"``, ``"hermite-simpson"`` or ``"radau"`` (plain problem).
    mesh : int, optional
        Collocation intervals, in [2, 20000] (default: scaled to the highest mode; plain
        problem).
    rate_limit : float, optional
        Torque-rate limit ``|du/dt|`` in the problem's torque unit per second (default: the
        problem's ``maneuver.torque_rate_limit``, else none); solved to exact switch times
        and certified (:func:`~slewopt.ocp.ratelimit.solve_rate_limited`).
    robust : bool
        Robust minimum time: the terminal state and its derivative with respect to every
        modeled frequency both zero (:func:`~slewopt.ocp.robust.solve_robust`).
    robust_models : str or sequence of float, optional
        Also bring to rest the plants whose flexible frequencies are the nominal ones times
        each factor (``"0.95,1.05"``, ``(0.95, 1.05)``, or ``"uncertainty"``: the stiffness
        corners ``sqrt(1 -+ stiffness)`` of the problem's [uncertainty]). Not with a rate limit.
    starts : int, optional
        Starting guesses of a rigid-body problem's collocation (default 4; rigid bodies only).
    progress : callable, optional
        Called with a line per stage of the pipeline.
    time_budget : float, optional
        Wall seconds the collocation pipeline may run (``--time-budget``; default
        :data:`~slewopt.ocp.solve.COLLOCATION_BUDGET`), and again the half-mesh collocation
        that estimates an uncertified collocation answer's error; plain problem.

    Returns
    -------
    MinTime, RateLimitedMinTime, RobustMinTime or RigidMinTime
        The slew, certified optimal (verified, for a rigid body) or with the reasons it is not.
    """
    if isinstance(problem, str | os.PathLike):
        problem = load_problem(problem)
    if isinstance(problem, RigidBodyProblem):
        given = {"--modes": modes is not None, "--elements": elements != DEFAULT_ELEMENTS,
                 "--model": model != "fe", "--method": method != "auto",
                 "--transcription": transcription != "trapezoidal",
                 "--rate-limit": rate_limit is not None, "--robust": bool(robust),
                 "--robust-models": robust_models is not None,
                 "--time-budget": time_budget is not None}
        for flag, set_ in given.items():
            if set_:
                raise ValueError(f"{flag}: not for a rigid-body problem ({problem.name}); it "
                                 "takes --mesh and --starts")
        return rigid_min_time(problem, mesh=mesh, starts=starts, progress=progress)
    if starts is not None:
        raise ValueError("--starts: only for a rigid-body problem (kind = 'rigid-body')")
    prob = as_problem(problem)
    elements = check_elements(elements)
    modes = fit_modes(prob, modes, 2, elements)
    if mesh is not None:
        mesh = check_int(mesh, "--mesh", 2, MAX_MESH)
    if transcription not in TRANSCRIPTIONS:
        raise ValueError(f"--transcription = {transcription!r}: must be one of "
                         f"{', '.join(sorted(TRANSCRIPTIONS))}")
    m = prob.maneuver
    u = prob.units
    k = 1.0 / to_display(1.0, u.torque)
    if rate_limit is None:
        rate = m.torque_rate_limit
    else:
        rate = check_positive(rate_limit, "--rate-limit", f"{u.torque}/s") * k
        if not math.isfinite(rate):
            raise ValueError(f"--rate-limit = {rate_limit:g}: must be a finite number > 0 "
                             f"[{u.torque}/s]")
    if model not in MODEL_KINDS:
        raise ValueError(f"--model = {model!r}: must be one of {', '.join(MODEL_KINDS)}")
    if rate is not None:
        check_rate_limit(prob, rate, rate_limit)
    if method not in ("auto", "costate", "collocation"):
        raise ValueError(f"--method = {method!r}: must be one of auto, costate, collocation")
    if time_budget is not None:
        time_budget = check_positive(time_budget, "--time-budget", "s")
    is_robust = bool(robust) or robust_models is not None
    if is_robust and rate is not None:
        src = "--rate-limit" if rate_limit is not None else "maneuver.torque_rate_limit"
        raise ValueError(f"--robust/--robust-models with {src}: the robust rate-limited problem "
                         "is not supported; drop one of them")
    factors = robust_factors(robust_models, prob) if is_robust else ()
    modal = modal_model(prob, modes, model, elements)
    trouble = time_scales(modal, m.angle, m.torque_limit).problem(
        model_hint=model != "exact" and not isinstance(prob.structure, LumpedStructure))
    if trouble:
        raise ValueError(trouble)
    if rate is not None:
        return solve_rate_limited_job(prob, modal, rate, progress=progress)
    if is_robust:
        return solve_robust_job(prob, modal, derivative=bool(robust), factors=factors,
                                progress=progress)
    res = solve_min_time(modal, m.start, m.angle, m.torque_limit,
                         transcription=TRANSCRIPTIONS[transcription](), mesh=mesh,
                         progress=progress, method=method, time_budget=time_budget)
    tf_shaped = TorqueShapedProfile(m.angle, m.torque_limit, prob.structure.total_inertia,
                                    m.alpha).tf
    d = res.summary()
    err, basis = ((None, None) if res.certified else
                  _tf_error(res, modal, m, transcription, time_budget, progress))
    d.update(problem=prob.name, tf_torque_shaped=tf_shaped, alpha=m.alpha, modes=modes,
             rate_limit=None, tf_error_estimate=err, tf_error_basis=basis,
             units={"tf": "s", "tf_rigid": "s", "tf_torque_shaped": "s", "switch_times": "s",
                    "tf_error_estimate": "s",
                    "u_max": "N*m", "rate_limit": f"{u.torque}/s",
                    # the figure's units: the problem's
                    "plot_effort": u.torque, "plot_length": u.length,
                    "plot_position": readout(prob).position},
             coordinate="rotation" if readout(prob).rotation else "translation")
    arrays = {"t": res.t, "x": res.x, "u": res.u}
    if res.sigma is not None:
        arrays["sigma"] = res.sigma
    return MinTime(d, arrays, res)
