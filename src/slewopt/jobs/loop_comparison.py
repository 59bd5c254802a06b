"""The closed-loop comparison: every reference of the catalogue flown in the realistic loop.

``slewopt.compare(problem, closed_loop=True)`` is ``slewopt compare PROBLEM --closed-loop``:
each reference (``compare``'s catalogue, designed with the problem's design inertia and torque
limit, and the certified minimum-time slew of a small model) flown by law II (or Eq 20's exact
law) in the problem's ``[experiment]`` loop, first with the same gains (the paper's by
default), then with ``tuned=True`` each with its own gains from the fleet search of ``slewopt
tune --fleet``. Every row flies the same fresh plant draws of ``[uncertainty]`` with the same
noise (:mod:`slewopt.design.closed_loop`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from slewopt.design.closed_loop import (
    ReferenceCase,
    constraint_dict,
    fly_references,
    report_units,
    row_arrays,
    row_dict,
    tune_references,
    winner_dict,
)
from slewopt.design.fleet import make_fleet
from slewopt.design.search import GainBox
from slewopt.design.validate import draw_plants
from slewopt.jobs.checks import (
    MAX_FLEET,
    MAX_GENERATIONS,
    MAX_POPSIZE,
    check_draws,
    check_elements,
    check_int,
    check_positive,
    fit_modes,
    stable_gains,
)
from slewopt.jobs.inputs import gains_display, with_damping
from slewopt.jobs.reference import CLOSED_LOOP_REFERENCES, build_reference
from slewopt.jobs.tuning_parts import constraints_from, val_problem_and_constraints
from slewopt.loop.experiment import loop_config
from slewopt.model import modal_model
from slewopt.model.modal import ModalModel
from slewopt.problem.readout import readout
from slewopt.problem.spec import Problem
from slewopt.problem.units import to_display
from slewopt.references.spec import SPEC_HELP, parse_reference_spec
from slewopt.results import JobResult, text_table

__all__ = ["CATALOGUE", "LOOP_LAWS", "ClosedLoopComparison", "catalogue_cases",
           "catalogue_specs", "compare_closed_loop"]

CATALOGUE = CLOSED_LOOP_REFERENCES
"""The references of the closed-loop comparison, in its order (torque-shaped, bang-bang,
versine, zv, zvd, zvdd, ei, mintime)."""

LOOP_LAWS = ("II", "exact")


def catalogue_specs(alpha: float | None = None, mintime_modes: int = 2) -> list[str]:
    """The specs of the default comparison: :data:`CATALOGUE` with ``alpha`` on the
    torque-shaped and versine references and ``mintime_modes`` on the minimum-time one
    (-1: left out)."""
    out = []
    for name in CATALOGUE:
        if name in ("torque-shaped", "versine") and alpha is not None:
            out.append(f"{name}:alpha={alpha:g}")
        elif name == "mintime":
            if mintime_modes >= 1:
                out.append("mintime" if mintime_modes == 2 else f"mintime:modes={mintime_modes}")
        else:
            out.append(name)
    return out


def catalogue_cases(problem: Problem, design: ModalModel, specs: Sequence[str], *,
                    elements: int = 12, optional_solved: bool = False,
                    progress: Callable[[str], None] | None = None
                    ) -> tuple[list[ReferenceCase], list[str]]:
    """Every spec built as ``slewopt.reference`` builds it
    (:func:`~slewopt.jobs.reference.build_reference` on the design model ``design``): its
    rigid profile (law II) and flexible one (Eq 20), named by its canonical spec; and notes on
    the solved references left out when ``optional_solved`` (an uncertified solve: refused
    otherwise)."""
    cases, notes = [], []
    built: dict[str, ReferenceCase] = {}
    for text in specs:
        spec = parse_reference_spec(text)
        if spec.text not in built:
            try:
                ref = build_reference(problem, spec, design, elements=elements,
                                      progress=progress)
            except ValueError as exc:
                if not (optional_solved and spec.name == "mintime"):
                    raise
                notes.append(f"{spec.text} left out: {exc}")
                continue
            built[spec.text] = ReferenceCase(spec.text, ref.rigid, ref.flexible)
        cases.append(built[spec.text])
    return cases, notes


class ClosedLoopComparison(JobResult):
    """Every reference flown in the realistic loop (``slewopt compare --closed-loop``).

    ``to_dict()`` is what ``--json`` prints: ``rows`` (same gains) and, with ``tuned``,
    ``tuned_rows``, each reference's nominal metrics, 95th percentiles over the fresh draws
    with their 95 % intervals, max mu and the constraints met; ``winner`` (and
    ``tuned_winner``). ``arrays`` hold every metric per reference and draw (SI, shape
    (references, draws), ``tuned_`` prefixed for the tuned rows), the draws' factors and
    the nominal histories; ``live`` is ``(rows, tuned_rows)`` of
    :class:`~slewopt.design.closed_loop.LoopRow`.
    """

    kind = "closed_loop_comparison"

    def summary(self) -> str:
        """The tables ``slewopt compare --closed-loop`` prints."""
        d = self.data
        u = d["units"]
        head = (f"{d['problem']}: every reference in the realistic loop (law {d['law']}, "
                f"{d['sample_rate_hz']:g} Hz, sensors, friction, disturbances), rigid + "
                f"{d['n_flexible']} modes, {d['draws']} fresh plant draws (seed {d['seed']}); "
                f"p95 [95 % interval]")
        c = d["constraints"]
        lines = [head, "constraints: " + (", ".join(f"{k} <= {v:g}" for k, v in c.items())
                                          if c else "none") +
                 " (met: each in >= 95 % of the draws)"]
        g = d["gains"]
        lines += ["", f"same gains {g[0]:g}, {g[1]:g}, {g[2]:g} ({u['gains']}):",
                  self._table(d["rows"], u, tuned=False), d["winner"]["sentence"]]
        if d.get("tuned_rows"):
            lines += ["", f"each with its own gains (tune --fleet {d['fleet']}: p95 settling "
                      "on the same fleet draws for every reference):",
                      self._table(d["tuned_rows"], u, tuned=True),
                      d["tuned_winner"]["sentence"]]
        for note in d["notes"]:
            lines.append(f"note: {note}")
        return "\n".join(lines)

    @staticmethod
    def _table(rows: list[dict], u: dict, *, tuned: bool) -> str:
        def num(x, fmt):
            return "inf" if x is None else format(x, fmt)

        def ci(e, fmt):
            return f"{num(e['value'], fmt)} [{num(e['low'], fmt)}, {num(e['high'], fmt)}]"

        pos = u["overshoot"]
        out = []
        for r in rows:
            p = r["p95"]
            fm = r["fraction_meeting"]
            row = [r["name"]]
            if tuned:
                row.append(", ".join(f"{v:.0f}" if i < 2 else f"{v:.2f}"
                                     for i, v in enumerate(r["gains"])))
            row += [f"{r['tf']:.3f}", num(r["nominal"]["settling_time_s"], ".2f"),
                    ci(p["settling_time_s"], ".2f"), num(r["nominal"]["overshoot"], ".2f"),
                    ci(p["overshoot"], ".2f"),
                    num(p["peak_root_moment"]["value"], ".0f"),
                    num(p["residual_energy"]["value"], ".1e"),
                    num(r["nominal"]["saturation_time_s"], ".2f"),
                    num(r["mu_max"], ".2f"),
                    "-" if fm is None else f"{100 * fm['fraction']:.0f}",
                    "yes" if r["constraints_met"] else "no"]
            out.append(row)
        head = ["reference", *(["gains"] if tuned else []), "t_ref [s]", "settle [s]",
                "p95 settle [s]", f"over [{pos}]", f"p95 over [{pos}]",
                f"p95 |M0| [{u['peak_root_moment']}]", f"p95 E [{u['residual_energy']}]",
                "sat [s]", f"max mu [{u['mu_max']}]", "all met %", "met"]
        return text_table(head, out)

    def table(self) -> dict[str, list]:
        """One row per reference and gain set (``gains``: ``"same"`` or ``"tuned"``): the
        nominal metrics, the p95s and their intervals (display units, as :attr:`units`)."""
        cols: dict[str, list] = {}
        for label, rows in (("same", self.data["rows"]),
                            ("tuned", self.data.get("tuned_rows") or [])):
            for r in rows:
                flat = {"reference": r["name"], "gains": label, "g1": r["gains"][0],
                        "g2": r["gains"][1], "g3": r["gains"][2], "tf_s": r["tf"]}
                for k, v in r["nominal"].items():
                    flat[f"nominal_{k}"] = np.nan if v is None else v
                for k, e in r["p95"].items():
                    for part in ("value", "low", "high"):
                        flat[f"p95_{k}" if part == "value" else f"p95_{k}_{part}"] = (
                            np.inf if e[part] is None else e[part])
                flat["mu_max"] = np.inf if r["mu_max"] is None else r["mu_max"]
                fm = r["fraction_meeting"]
                flat["fraction_meeting"] = np.nan if fm is None else fm["fraction"]
                flat["constraints_met"] = r["constraints_met"]
                for k, v in flat.items():
                    cols.setdefault(k, []).append(v)
        return cols

    def figure(self, file=None):
        """Settling against reference time (nominal and p95 with its interval, one marker per
        reference; tuned gains too) and the nominal hub-angle and torque histories."""
        from slewopt.design.plots import plot_closed_loop_comparison

        d = self.data
        return plot_closed_loop_comparison(d, self.arrays, file)


def _check_specs(references, alpha, mintime_modes) -> tuple[list[str], bool]:
    """The specs to fly and whether they are the default catalogue."""
    if references is None:
        return catalogue_specs(alpha, mintime_modes), True
    if alpha is not None or mintime_modes != 2:
        raise ValueError("--alpha, --mintime-modes: shape the default catalogue; with "
                         "--reference give them in the spec (torque-shaped:alpha=A, "
                         "mintime:modes=N)")
    specs = [r.strip() for r in references.split(";")] if isinstance(references, str) else [
        str(r).strip() for r in references]
    if not specs or any(not t for t in specs):
        raise ValueError(f"--reference = {references!r}: give one or more specs "
                         f"({SPEC_HELP})")
    for t in specs:
        parse_reference_spec(t)  # a bad spec: its one-line error
    return specs, False


def compare_closed_loop(prob: Problem, *, law: str = "II", gains=None, tuned: bool = False,
                        draws: int = 1000, seed: int = 0, fleet: int = 32,
                        modes: int | None = None, elements: int | None = None,
                        model: str = "fe", alpha: float | None = None, mintime_modes: int = 2,
                        references: Sequence[str] | str | None = None,
                        duration: float | None = None, popsize: int | None = None,
                        generations: int | None = None, workers: int = 1,
                        progress: Callable[[str], None] | None = None
                        ) -> ClosedLoopComparison:
    """The closed-loop comparison of :func:`slewopt.compare` (``closed_loop=True``); the
    problem is loaded and the open-loop options refused there."""
    from slewopt.progress import bar

    if law not in LOOP_LAWS:
        raise ValueError(f"--law = {law!r}: the closed-loop comparison flies references with "
                         f"law {' or '.join(LOOP_LAWS)}")
    if model != "fe":
        raise ValueError(f"--model = {model!r}: with --closed-loop the plant draws are "
                         "finite-element models; use --model fe (the default)")
    specs, default = _check_specs(references, alpha, mintime_modes)
    elements = check_elements(12 if elements is None else elements)
    draws = check_draws(draws)
    seed = check_int(seed, "--seed", 0)
    workers = check_int(workers, "--workers", 1, 64)
    mintime_modes = check_int(mintime_modes, "--mintime-modes", -1)
    if mintime_modes == 0:
        raise ValueError("--mintime-modes = 0: the minimum-time reference needs >= 1 mode "
                         "(-1 leaves it out)")
    if alpha is not None and not 0 <= alpha <= 0.25:
        raise ValueError(f"--alpha = {alpha:g}: must be in [0, 0.25]")
    if duration is not None:
        check_positive(duration, "--duration", "s")
    tune_flags = [f for f, v in (("--fleet", fleet != 32), ("--popsize", popsize is not None),
                                 ("--generations", generations is not None)) if v]
    if tune_flags and not tuned:
        raise ValueError(f"{', '.join(tune_flags)}: only with --tuned (the fleet search of "
                         "each reference's gains)")
    if (isinstance(fleet, bool) or not isinstance(fleet, int | np.integer)
            or not 1 <= fleet <= MAX_FLEET):
        raise ValueError(f"--fleet = {fleet!r}: must be an integer in [1, {MAX_FLEET}] (plant "
                         "draws every candidate gain set is flown on)")
    popsize = check_int(4 if popsize is None else popsize, "--popsize", 2, MAX_POPSIZE)
    generations = check_int(8 if generations is None else generations, "--generations", 1,
                            MAX_GENERATIONS)
    u = prob.units
    k = 1.0 / to_display(1.0, u.torque)
    gd = gains_display(gains, law)
    stable_gains(gd, "--gains", u.torque)
    g_same = np.array([gd[0] * k, gd[1] * k, gd[2]])
    plant = with_damping(prob, None)
    modes = fit_modes(prob, modes, 6, elements)
    say = progress or (lambda _m: None)
    cons = constraints_from(prob, law, max_overshoot=None, max_settling=None,
                            max_saturation=None, min_margin=None, max_mu=None,
                            no_constraints=False, worst_case=False)
    _, vcons = val_problem_and_constraints(prob, law, None, cons)
    run_length = duration if duration is not None else prob.experiment.duration
    if tuned and cons.max_settling is not None and cons.max_settling >= run_length:
        # as tune: the search counts a run that never settles at the run's length
        raise ValueError(f"[tuning] max_settling = {cons.max_settling:g} s: must be below the "
                         f"run's length, {run_length:g} s (--duration, default "
                         "experiment.duration), or a run that never settles would meet it in "
                         "the --tuned search")
    say(f"models: rigid + {modes} modes ({elements} elements per beam)")
    design = modal_model(prob, modes, "fe", elements)  # the shapers' model: the undamped one
    nominal = modal_model(plant, modes, "fe", elements)  # the nominal plant (simulate's)
    say(f"references: {', '.join(specs)}")
    cases, notes = catalogue_cases(prob, design, specs, elements=elements,
                                   optional_solved=default, progress=progress)
    if not cases:
        raise ValueError("no reference left to fly: " + "; ".join(notes))
    say(f"{draws} fresh plant draws of [uncertainty]")
    drawn = draw_plants(plant, draws, seed, n_flexible=modes, n_elements=elements)
    n_steps = len(cases) * (3 if tuned else 1)
    with bar(progress, n_steps, "references", unit="ref") as b:
        say(f"{len(cases)} references with gains {gd[0]:g}, {gd[1]:g}, {gd[2]:g} on "
            f"{workers} worker{'s' if workers > 1 else ''}")
        rows = fly_references(plant, nominal, drawn, cases, [g_same] * len(cases), law=law,
                              seed=seed, duration=duration, constraints=vcons,
                              mu_model=design, workers=workers, progress=say,
                              step=b.update)
        tuned_rows = None
        if tuned:
            limit = prob.maneuver.torque_limit
            box = GainBox(g1=(0.0, 10 * limit), g2=(0.0, 5 * limit))
            fcons = constraints_from(prob, law, max_overshoot=None, max_settling=None,
                                     max_saturation=None, min_margin=None, max_mu=None,
                                     no_constraints=False, worst_case=False, fleet=True)
            fcons = dataclasses.replace(fcons, max_mu=None)  # mu: reported, not constrained
            config = loop_config(plant, seed=seed, duration=duration)
            say(f"a fleet of {fleet} search draws (the fleet stream of seed {seed})")
            fl = make_fleet(plant, fleet, seed, config, n_flexible=modes, n_elements=elements)
            searches = tune_references(plant, nominal, fl, cases, box, fcons, law=law,
                                       seed=seed, duration=duration, popsize=popsize,
                                       generations=generations, workers=workers,
                                       progress=say, step=lambda: b.update(1))
            tuned_rows = fly_references(plant, nominal, drawn, cases,
                                        [s.gains for s in searches], law=law, seed=seed,
                                        duration=duration, constraints=vcons, mu_model=design,
                                        searches=searches, workers=workers, progress=say,
                                        step=b.update)
    r = readout(prob)
    dur = duration if duration is not None else prob.experiment.duration
    row_dicts = [row_dict(x, prob, vcons) for x in rows]
    d = {"problem": prob.name, "law": law, "closed_loop": True, "n_flexible": modes,
         "n_elements": elements, "draws": draws, "seed": seed, "duration_s": dur,
         "sample_rate_hz": prob.experiment.sample_rate, "gains": list(gd),
         "fleet": fleet if tuned else None, "references": [c.name for c in cases],
         "constraints": constraint_dict(vcons, prob),
         "rows": row_dicts, "winner": winner_dict(row_dicts),
         "notes": notes, "coordinate": "rotation" if r.rotation else "translation",
         "units": report_units(prob)}
    if tuned_rows is not None:
        d["tuned_rows"] = [row_dict(x, prob, vcons) for x in tuned_rows]
        d["tuned_winner"] = winner_dict(d["tuned_rows"])
    arrays = row_arrays(rows, "") | (row_arrays(tuned_rows, "tuned_") if tuned_rows else {})
    arrays["draw_factors"] = drawn.factors
    say("done")
    return ClosedLoopComparison(d, arrays, (rows, tuned_rows))
