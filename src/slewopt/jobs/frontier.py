"""The frontier job: the certified minimum time against the torque-rate limit, beside the
torque-shaped and versine families.

``slewopt.frontier(problem)`` is ``slewopt frontier PROBLEM``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

from slewopt.jobs.checks import check_arguments, check_elements, fit_modes
from slewopt.jobs.inputs import as_problem
from slewopt.jobs.mintime import check_rate_limit
from slewopt.jobs.timescales import time_scales
from slewopt.model import DEFAULT_ELEMENTS, build_model, truncate
from slewopt.ocp.frontier import plot_frontier, shaped_family, solve_frontier
from slewopt.ocp.ratelimit import RateLimitedResult
from slewopt.problem.spec import LumpedStructure, Problem
from slewopt.problem.units import to_display
from slewopt.results import JobResult, text_table

__all__ = ["DEFAULT_ALPHAS", "Frontier", "frontier", "parse_rates"]

DEFAULT_ALPHAS = (0.24, 0.2, 0.15, 0.1, 0.05, 0.02)
"""The torque-shaped profiles whose max torque rates are the default rate limits."""


class Frontier(JobResult):
    """Minimum time at each torque-rate limit, and the shaped families (``slewopt.frontier``).

    ``to_dict()`` is what ``slewopt frontier --json`` prints (rates in the problem's torque
    unit per second, times in s); ``live`` is the
    :class:`~slewopt.ocp.frontier.FrontierResult`.
    """

    kind = "frontier"

    def summary(self) -> str:
        """The tables ``slewopt frontier`` prints."""
        d = self.data
        unit = d["rate_unit"].removesuffix("/s")
        lines = [f"{d['problem']}: minimum time against the torque-rate limit, rigid + "
                 f"{d['n_flexible']} flexible modes (|u| <= {d['torque_limit']:g} {unit}, "
                 "u = 0 at both ends)"]
        tb = d["tf_bang_bang"]
        rows = [[f"{p['rate']:.6g}", _fmt(p["tf"], ".9f"), f"{p['tf_rigid']:.9f}",
                 _fmt(None if p["tf"] is None else 100 * (p["tf"] / tb - 1), ".2f"),
                 str(p["n_holds"]), str(p["n_switches"]),
                 p["method"] if p["certified"] else "NOT certified",
                 _fmt(p["relative_gap"], ".1e")] for p in d["points"]]
        lines.append(text_table([f"rate [{unit}/s]", "tf [s]", "rigid [s]", "+t %", "holds",
                                 "switches", "certified by", "gap"], rows))
        lines.append(f"+t: against the rigid bang-bang time {tb:.6f} s; rigid: the rigid "
                     "body's rate-limited time (closed form, a lower bound); gap: (tf - proven "
                     "lower bound) / tf")
        rows = []
        for sd in d["profiles"]:
            f = next((p for p in d["points"] if p["tf"] is not None
                      and abs(p["rate"] - sd["max_rate"]) <= 1e-9 * sd["max_rate"]), None)
            rows.append([sd["name"], f"{sd['alpha']:g}", f"{sd['tf']:.6f}",
                         f"{sd['max_rate']:.6g}", f"{f['tf']:.6f}" if f else "",
                         f"{100 * (sd['tf'] / f['tf'] - 1):.1f}" if f else ""])
        lines.append(text_table(["profile", "alpha", "tf [s]", f"max rate [{unit}/s]",
                                 "frontier tf [s]", "shaping costs %"], rows))
        for p in d["points"]:
            for r in p["reasons"]:
                lines.append(f"  rate {p['rate']:.6g}: {r}")
        return "\n".join(lines)

    def table(self) -> dict[str, list]:
        """One row per rate limit (the rate in :attr:`units`' ``rate``)."""
        pts = self.data["points"]
        return {k: [p[k] for p in pts] for k in (
            "rate", "tf", "tf_rigid", "certified", "method", "n_holds", "n_switches",
            "relative_gap", "terminal_error", "solve_seconds")}

    def figure(self, file=None):
        """The frontier and the shaped families on the same axes."""
        if self.live is None:
            raise ValueError("a loaded frontier has no figure (solve it again)")
        d = self.data
        unit = d["rate_unit"]
        return plot_frontier(self.live, file, rate_unit=unit,
                             rate_scale=to_display(1.0, unit.removesuffix("/s")),
                             title=f"{d['problem']}: minimum time against torque rate, rigid + "
                             f"{d['n_flexible']} modes (labels: alpha)")


def _fmt(x: float | None, spec: str) -> str:
    """``x`` formatted, ``"nan"`` for a rate that has no solution (``None`` once in JSON)."""
    return "nan" if x is None or x != x else format(x, spec)


def parse_rates(rates: str | Sequence[float] | None, unit: str) -> list[float] | None:
    """``--rates``: a text ``"R1,R2,..."`` or numbers, in ``unit`` per second, each finite and
    > 0 (``None``: the default rates)."""
    if rates is None:
        return None
    if not isinstance(rates, str) and any(isinstance(x, bool) for x in (
            rates if isinstance(rates, list | tuple) else ())):
        raise ValueError(f"--rates = {rates!r}: every rate must be a number (not a bool) > 0 "
                         f"[{unit}/s]")
    try:
        given = [float(x) for x in (rates.split(",") if isinstance(rates, str) else rates)
                 if not isinstance(x, str) or x.strip()]
    except (TypeError, ValueError):
        raise ValueError(f"--rates = {rates!r}: expected comma-separated numbers "
                         f"[{unit}/s]") from None
    bad = [x for x in given if not x > 0 or x == float("inf")]
    if not given or bad:
        raise ValueError(f"--rates = {rates!r}: every rate must be a finite number > 0 "
                         f"[{unit}/s]")
    return given


@check_arguments
def frontier(problem: Problem | str | os.PathLike, *, modes: int | None = None,
             elements: int = DEFAULT_ELEMENTS, rates: str | Sequence[float] | None = None,
             progress: Callable[[str], None] | None = None) -> Frontier:
    """Solve the certified minimum time at each torque-rate limit (``slewopt frontier``).

    Parameters
    ----------
    problem : Problem or path
        The problem, or its TOML file.
    modes : int, optional
        Flexible modes of the model (default 2, or all a lumped model has when fewer).
    elements : int
        Finite elements per beam.
    rates : str or sequence of float, optional
        Torque-rate limits in the problem's torque unit per second (default: the max rates of
        the torque-shaped profiles at :data:`DEFAULT_ALPHAS`).
    progress : callable, optional
        Called with a line per solved rate.

    Returns
    -------
    Frontier
        The minimum time at every rate (certified or with its reasons) and the families.
    """
    prob = as_problem(problem)
    if not isinstance(prob.structure, LumpedStructure):
        elements = check_elements(elements)
    modes = fit_modes(prob, modes, 2, elements)
    m = prob.maneuver
    unit = prob.units.torque
    per = to_display(1.0, unit)  # SI torque -> problem unit
    given = parse_rates(rates, unit)
    modal = truncate(build_model(prob, elements), modes)
    trouble = time_scales(modal, m.angle, m.torque_limit).problem(model_hint=False)
    if trouble:
        raise ValueError(trouble)
    for x in given or ():
        check_rate_limit(prob, x / per, x, flag="--rates")
    inertia = 1.0 / float(modal.Phi[:, 0] @ modal.model.slewed) ** 2
    if given is None:
        fam = shaped_family(m.angle, m.torque_limit, inertia, DEFAULT_ALPHAS)
        si = [p.max_rate for p in fam if p.name == "torque-shaped"]
    else:
        si = [x / per for x in given]
    done = [0]

    def on_point(res: RateLimitedResult) -> None:
        done[0] += 1
        if progress is not None:
            progress(f"rate {done[0]}/{len(si)}: {res.rate * per:.6g} {unit}/s -> tf = "
                     f"{res.tf:.9f} s ({'certified' if res.certified else 'NOT certified'})")

    fr = solve_frontier(modal, m.start, m.angle, m.torque_limit, si, on_point=on_point,
                        alphas=sorted(DEFAULT_ALPHAS))
    lumped = isinstance(prob.structure, LumpedStructure)
    d = {
        "problem": prob.name, "n_flexible": modes, "model": "lumped" if lumped else "fe",
        "rate_unit": f"{unit}/s", "tf_bang_bang": fr.tf_bang_bang,
        "torque_limit": to_display(m.torque_limit, unit),
        "points": [{"rate": p.rate * per, "tf": p.tf, "certified": p.certified,
                    "method": p.method, "tf_rigid": p.tf_rigid, "n_holds": p.n_holds,
                    "n_switches": len(p.switch_times), "relative_gap": p.relative_gap,
                    "terminal_error": p.terminal_error, "solve_seconds": p.solve_seconds,
                    "reasons": list(p.reasons)} for p in fr.points],
        "profiles": [{"name": p.name, "alpha": p.alpha, "tf": p.tf,
                      "max_rate": p.max_rate * per} for p in fr.profiles],
        "units": {"rate": f"{unit}/s", "tf": "s", "tf_rigid": "s", "tf_bang_bang": "s",
                  "max_rate": f"{unit}/s", "torque_limit": unit},
    }
    return Frontier(d, {}, fr)
