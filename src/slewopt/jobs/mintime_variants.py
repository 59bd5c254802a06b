"""The rate-limited and the robust minimum-time slews as front-door results.

``slewopt.min_time(problem, rate_limit=R)`` (or a problem with ``maneuver.torque_rate_limit``)
gives a :class:`RateLimitedMinTime`, ``slewopt.min_time(problem, robust=True)`` or
``robust_models=...`` a :class:`RobustMinTime`: the exact switch times and certificates of
:func:`~slewopt.ocp.ratelimit.solve_rate_limited` and :func:`~slewopt.ocp.robust.solve_robust`,
with the text and the JSON ``slewopt mintime --rate-limit R`` / ``--robust`` print.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from slewopt._io import atomic_write
from slewopt.model.modal import ModalModel
from slewopt.ocp.ratelimit import solve_rate_limited
from slewopt.ocp.robust import solve_robust
from slewopt.problem.readout import readout
from slewopt.problem.spec import Problem
from slewopt.problem.units import to_display
from slewopt.results import JobResult

__all__ = ["RateLimitedMinTime", "RobustMinTime", "SlewTime", "TorqueSteps", "robust_factors",
           "solve_rate_limited_job", "solve_robust_job"]


def _f(x) -> float:
    """A number of ``data`` (``None``: a non-finite value before JSON) as a float."""
    return math.nan if x is None else float(x)


def _model_kind(problem: Problem) -> str:
    return "lumped" if type(problem.structure).__name__ == "LumpedStructure" else "fe"


def _effort_si(problem: Problem) -> str:
    """The SI unit of the input: a torque, or a force for a translation problem."""
    return "N*m" if readout(problem).rotation else "N"


def _figure(title: str, t: np.ndarray, u: np.ndarray, switch_times: Sequence[float],
            ylabel: str, file: str | Path | None) -> Figure:
    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.plot(t, u, lw=1.2)
    for s in switch_times:
        ax.axvline(s, color="k", lw=0.4, alpha=0.5)
    ax.set(xlabel="time [s]", ylabel=ylabel, title=title)
    ax.grid(True, alpha=0.3)
    if file is not None:
        atomic_write(file, lambda tmp: fig.savefig(tmp, dpi=130, bbox_inches="tight",
                                                   format=str(file).rsplit(".", 1)[-1]))
    return fig


class SlewTime:
    """What every minimum-time result answers: its time and whether it is proven optimal
    (a mixin for the :class:`~slewopt.results.JobResult` kinds of the minimum-time jobs)."""

    data: dict

    @property
    def tf(self) -> float:
        """Maneuver time [s]."""
        return float(self.data["tf"])

    @property
    def certified(self) -> bool:
        """Optimality proven (Pontryagin, convex duality or the rigid-body bound)."""
        return bool(self.data["certified"])


class TorqueSteps(SlewTime):
    """The input history of a variant's result (``arrays`` ``t`` [s], ``u`` [N m or N]) as a
    table and a figure with its switches; ``title`` names the variant."""

    title = "Minimum-time torque"
    arrays: dict

    def table(self) -> dict[str, np.ndarray]:
        """The torque history: time [s] and torque [N m]."""
        return {"t": self.arrays["t"], "u": self.arrays["u"]}

    def figure(self, file=None):
        """The torque with its switches."""
        d = self.data
        return _figure(f"{self.title}: tf = {d['tf']:.9f} s "
                       f"({'certified' if d['certified'] else 'NOT certified'})",
                       self.arrays["t"], self.arrays["u"], d["switch_times"],
                       f"{'force' if d['units']['u_max'] == 'N' else 'torque'} u "
                       f"[{d['units']['u_max']}]", file)


class RateLimitedMinTime(TorqueSteps, JobResult):
    """A rate-limited minimum-time slew, exact switch times, certified or not.

    ``live`` is the :class:`~slewopt.ocp.ratelimit.RateLimitedResult`; ``to_dict()`` is its
    summary (SI) with the problem's name, the model kind and the rate limit in the problem's
    torque unit per second (``rate_limit_display``); ``arrays`` hold ``switch_times`` [s] and
    the piecewise-linear torque at its knots, ``t`` [s] and ``u`` [N m].
    """

    kind = "min_time_rate_limited"
    title = "Rate-limited minimum-time torque"

    def summary(self) -> str:
        """The text ``slewopt mintime --rate-limit R`` prints."""
        d = self.data
        unit = d["units"]["rate_limit_display"].rsplit("/", 1)[0]
        tf, tf_rigid = d["tf"], d["tf_rigid"]
        status = f"certified optimal ({d['method']})" if d["certified"] else "NOT certified"
        lines = [f"{d['problem']}: minimum-time slew, rigid + {d['n_flexible']} flexible modes, "
                 f"|du/dt| <= {d['rate_limit_display']:.6g} {unit}/s: {status}",
                 f"  tf            {tf:.12f} s",
                 f"  rigid tf      {tf_rigid:.12f} s  (the rigid body's rate-limited time, "
                 f"closed form; +{100 * (tf / tf_rigid - 1):.4f} %)",
                 f"  lower bound   {_f(d['lower_bound']):.12f} s  (proven; relative gap "
                 f"{_f(d['relative_gap']):.1e})",
                 f"  arcs          {len(d['arcs'])} ({d['n_holds']} on |u| = u_max), "
                 f"{len(d['switch_times'])} switches: "
                 + ", ".join(f"{s:.9f}" for s in d["switch_times"]),
                 f"  max |u|       {to_display(_f(d['max_torque']), unit):.6g} {unit}",
                 f"  terminal error {_f(d['terminal_error']):.2e} (independent DOP853 "
                 "re-simulation)"]
        lines += [f"  reason: {r}" for r in d["reasons"]]
        lines.append(f"  solved in {d['solve_seconds']:.2f} s")
        return "\n".join(lines)



class RobustMinTime(TorqueSteps, JobResult):
    """A robust minimum-time slew (bang-bang, exact switch times), certified or not.

    ``live`` is the :class:`~slewopt.ocp.robust.RobustResult`; ``to_dict()`` is its summary
    (SI) with the problem's name, the model kind and the torque-shaped profile's ``alpha``;
    ``arrays`` hold ``switch_times`` [s] and the torque as steps, ``t`` [s] and ``u`` [N m]
    (each switch time twice, once per side).
    """

    kind = "min_time_robust"
    title = "Robust minimum-time torque"

    def summary(self) -> str:
        """The text ``slewopt mintime --robust`` / ``--robust-models`` prints."""
        d = self.data
        rob = d["robust"]
        what = []
        if rob["derivative"]:
            what.append("zero frequency derivative")
        if rob["factors"]:
            what.append("plants x " + ", ".join(f"{f:.6g}" for f in rob["factors"]))
        status = "certified optimal (Pontryagin)" if d["certified"] else "NOT certified"
        modes = d["n_flexible"]
        tf, tf_rigid = d["tf"], d["tf_rigid"]

        def band(b) -> str:
            lo, hi = _f(b[0]), _f(b[1])
            return "none" if math.isnan(lo) else f"{lo:.4f}-{hi:.4f}"

        lines = [f"{d['problem']}: robust minimum-time slew ({'; '.join(what)}), rigid + "
                 f"{modes} flexible modes: {status}",
                 f"  tf            {tf:.12f} s  (+{100 * (tf / tf_rigid - 1):.3f} % on the "
                 f"rigid bang-bang {tf_rigid:.6f} s)",
                 f"  switches      {len(d['switch_times'])}: "
                 + ", ".join(f"{s:.9f}" for s in d["switch_times"]),
                 f"  terminal error {_f(d['terminal_error']):.2e} (independent DOP853 "
                 "re-simulation)",
                 f"  band          {band(d['band'])}  robust, tf {tf:.6f} s",
                 f"                {band(d['band_nominal'])}  minimum time (not robust), tf "
                 f"{_f(d['tf_nominal']):.6f} s"
                 + ("" if d["nominal_certified"] else " (NOT certified)"),
                 f"                {band(d['band_torque_shaped'])}  torque-shaped, alpha = "
                 f"{d['alpha']:g}, tf {_f(d['tf_torque_shaped']):.6f} s",
                 f"  band: frequency factors around 1 where the residual energy on the rigid + "
                 f"{modes}-mode model stays below {_f(d['band_level']):.3g} J (1e-3 of the "
                 "rigid bang-bang's), as `compare` reports"]
        lines += [f"  reason: {r}" for r in d["reasons"]]
        lines.append(f"  solved in {d['solve_seconds']:.2f} s")
        return "\n".join(lines)



def robust_factors(spec: str | Sequence[float] | None, problem: Problem) -> tuple[float, ...]:
    """The plants' frequency factors of ``--robust-models`` (``"F1,F2,..."``, a sequence of
    numbers, or ``"uncertainty"``: the stiffness corners of the problem's [uncertainty])."""
    if spec is None:
        return ()
    if isinstance(spec, str):
        if spec.strip() == "uncertainty":
            s = problem.uncertainty.stiffness
            if not s > 0:
                raise ValueError("--robust-models uncertainty: the problem's [uncertainty] "
                                 "stiffness is 0 (give factors, e.g. --robust-models 0.95,1.05)")
            return (math.sqrt(1 - s), math.sqrt(1 + s))
        try:
            out = tuple(float(x) for x in spec.split(",") if x.strip())
        except ValueError:
            raise ValueError(f"--robust-models = {spec!r}: expected comma-separated frequency "
                             "factors (e.g. 0.95,1.05) or 'uncertainty'") from None
    else:
        try:
            out = tuple(float(x) for x in spec)
        except (TypeError, ValueError):
            raise ValueError(f"--robust-models = {spec!r}: expected frequency factors "
                             "(e.g. (0.95, 1.05)) or 'uncertainty'") from None
    if not out:
        raise ValueError(f"--robust-models = {spec!r}: give at least one factor")
    return out


def solve_rate_limited_job(problem: Problem, modal: ModalModel, rate: float,
                           progress: Callable[[str], None] | None = None) -> RateLimitedMinTime:
    """Solve the rate-limited slew (``rate`` in N m/s) and assemble its result."""
    m = problem.maneuver
    unit = problem.units.torque
    e = _effort_si(problem)
    res = solve_rate_limited(modal, m.start, m.angle, m.torque_limit, rate, progress=progress)
    d = res.summary()
    d.update(problem=problem.name, model=_model_kind(problem),
             rate_limit_display=res.rate * to_display(1.0, unit), rate_unit=f"{unit}/s",
             units={"tf": "s", "tf_rigid": "s", "lower_bound": "s", "tf_grid": "s",
                    "switch_times": "s", "u_max": e, "max_torque": e,
                    "rate_limit": f"{e}/s", "rate_limit_display": f"{unit}/s",
                    "arcs.rate": f"{e}/s", "arcs.duration": "s"})
    edges = np.concatenate([[0.0], np.cumsum([a.duration for a in res.arcs])])
    arrays = {"switch_times": np.asarray(res.switch_times, float), "t": edges,
              "u": res.torque(edges)}
    return RateLimitedMinTime(d, arrays, res)


def solve_robust_job(problem: Problem, modal: ModalModel, *, derivative: bool,
                     factors: Sequence[float],
                     progress: Callable[[str], None] | None = None) -> RobustMinTime:
    """Solve the robust slew and assemble its result."""
    m = problem.maneuver
    res = solve_robust(modal, m.start, m.angle, m.torque_limit, derivative=derivative,
                       factors=tuple(factors), alpha=m.alpha, progress=progress)
    d = res.summary()
    d.update(problem=problem.name, model=_model_kind(problem), alpha=m.alpha,
             units={"tf": "s", "tf_nominal": "s", "tf_rigid": "s", "tf_torque_shaped": "s",
                    "switch_times": "s", "u_max": _effort_si(problem), "band_level": "J"})
    sw = np.asarray(res.switch_times, float)
    edges = np.concatenate([[0.0], sw, [res.tf]])
    levels = res.first_sign * res.u_max * (-1.0) ** np.arange(len(edges) - 1)
    arrays = {"switch_times": sw, "t": np.repeat(edges, 2)[1:-1], "u": np.repeat(levels, 2)}
    return RobustMinTime(d, arrays, res)
