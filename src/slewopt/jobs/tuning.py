"""The tune and validate jobs: gains (and law II's torque shape) inside the Lyapunov-stable
region, validated over the plant errors of ``[uncertainty]``.

``slewopt.tune(problem, law="II")`` is ``slewopt tune PROBLEM --law II``: the search flies the
realistic loop with the hardware damping of ``[experiment]``, takes its objective and constraints
from ``[tuning]`` unless told otherwise, searches g1 in [0, 10 u_max] and g2 in [0, 5 u_max] per
rad (the problem's torque limit), and validates the winner by Monte Carlo.
``slewopt.validate(problem, design)`` validates a design (a :class:`Tuning` or given gains) the
same way.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence

import numpy as np

from slewopt._io import atomic_write
from slewopt.design.fleet import FLEET_METRICS
from slewopt.design.search import (
    OBJECTIVES,
    GainBox,
    SearchResult,
    evaluate_fixed,
    tune_gains,
)
from slewopt.design.validate import Validation, validate_design
from slewopt.jobs.checks import (
    MAX_GENERATIONS,
    MAX_POPSIZE,
    check_arguments,
    check_draws,
    check_elements,
    check_int,
    fit_modes,
    stable_gains,
)
from slewopt.jobs.inputs import (
    as_problem,
    gains_display,
    gains_si,
    refuse_rate_limit,
    with_damping,
)
from slewopt.jobs.tuning_parts import (
    TUNE_LAWS,
    constraint_dict,
    constraints_from,
    coordinate,
    fleet_options,
    interval_lines,
    q_label,
    reference_options,
    refuse_renamed,
    shape_options,
    side_by_side,
    tuning_case,
    tuning_report,
    units_of,
    val_problem_and_constraints,
    validation_arrays,
    validation_dict,
    validation_line,
    validation_table,
)
from slewopt.loop.laws import Gains
from slewopt.problem.readout import readout
from slewopt.problem.spec import Problem
from slewopt.problem.units import to_display
from slewopt.results import JobResult

__all__ = ["TUNE_LAWS", "Tuning", "ValidationReport", "tune", "validate"]

Pair = str | Sequence[float]


class ValidationReport(JobResult):
    """A design flown over Monte Carlo plant draws (``slewopt.validate``).

    ``live`` is the :class:`~slewopt.design.validate.Validation`; ``arrays`` hold every
    metric per draw (SI, ``validation_*``) and the draws' factors (``draw_factors``: stiffness,
    tip mass, hub inertia, friction).
    """

    kind = "validation"

    @property
    def verdict(self) -> str:
        """``"pass"``, ``"no constraints given"`` or a sentence saying what fails."""
        return self.data["validation"]["verdict"]

    def summary(self) -> str:
        """The design and the validation line ``slewopt tune`` prints."""
        d = self.data
        g = d["gains"]
        u = d["units"]
        head = (f"{d['problem']}: law {d['law']} validated over plant draws (seed {d['seed']}, "
                f"damping {d['validation_damping_ratio']:g})")
        lines = [head, f"  gains          {g[0]:.1f}, {g[1]:.1f}, {g[2]:.2f} ({u['gains']})"]
        ref = d.get("reference")
        if d["alpha"] is not None:
            fam = "" if ref is None or ref.startswith("torque-shaped") else "versine "
            lines.append(f"  reference      {fam}alpha {d['alpha']:.4f}, u_max "
                         f"{d['u_max']:.1f} {u['u_max']}")
        elif ref is not None:
            lines.append(f"  reference      {ref} (flown as designed)")
        c = d["constraints"]
        lines.append("  constraints    " + (", ".join(f"{k} <= {v:g}" for k, v in c.items())
                                            if c else "none given"))
        lines.append(validation_line(d["validation"], u))
        lines += interval_lines(d["validation"], u)
        return "\n".join(lines)

    def table(self) -> dict[str, np.ndarray]:
        """One row per draw: the plant factors and every metric (SI)."""
        return validation_table(self.arrays)

    def figure(self, file=None):
        """Histograms of the overshoot, settling time and residual energy over the draws."""
        from slewopt.design.plots import plot_validation

        u = self.data["units"]
        return plot_validation(self.live, file, position_unit=u.get("overshoot", "deg"),
                               energy_unit=u["residual_energy"])


class Tuning(JobResult):
    """A tuned (or given) design, its search and its validation (``slewopt.tune``).

    ``live`` is ``(SearchResult, Validation)``; ``arrays`` hold every evaluated point
    (``evaluated_*``), the winner and the validation draws (SI), and with a fleet its draws'
    factors (``fleet_factors``) and the winner's metrics on each (``fleet_winner_*``);
    :meth:`table` is every evaluated point, also written as ``stem.csv`` by :meth:`save`.
    """

    kind = "tuning"

    @property
    def search(self) -> SearchResult | None:
        """The search's result (``None`` for a loaded result)."""
        return None if self.live is None else self.live[0]

    @property
    def validation(self) -> Validation | None:
        """The Monte Carlo validation (``None`` for a loaded result)."""
        return None if self.live is None else self.live[1]

    def summary(self) -> str:
        """The text ``slewopt tune`` prints."""
        d = self.data
        u = d["units"]
        f = d.get("fleet")
        obj = d["objective"]["name"]
        if f and obj in FLEET_METRICS:  # the others are the design's alone (t_f, mu)
            obj = f"the {q_label(f['quantile'])} of {obj} over {f['draws']} plant draws"
        elif f:
            obj = f"{obj} (a property of the design: the same on every plant draw)"
        what = "given gains" if d["given_gains"] else f"tuned for {obj}"
        n = d["evaluations"]
        sims = (f"{n} simulations" if d["simulations"] == n else
                f"{n} candidates on {d['simulations'] // n} plants, {d['simulations']} "
                "simulations")
        g = d["gains"]
        mt = d["metrics"]
        lines = [f"{d['problem']}: law {d['law']} {what} ({sims}, {d['seconds']:.1f} s)",
                 f"  gains          {g[0]:.1f}, {g[1]:.1f}, {g[2]:.2f} ({u['gains']})"]
        if d["alpha"] is not None and "maneuver_time_s" not in mt:  # the exact law
            fam = d.get("reference_family")
            lines.append(f"  reference      {f'{fam} ' if fam else ''}alpha {d['alpha']:.4f}, "
                         f"u_max {d['u_max']:.1f} "
                         f"{u['u_max']} (Eq 20: the design model's flexible response)")
        elif d["alpha"] is not None:
            mu, mu_u = (mt["mu_max_deg_s"], "deg/s") if "mu_max_deg_s" in mt else (
                mt["mu_max"], u.get("mu_max", ""))
            fam = d.get("reference_family")
            lines.append(f"  reference      {f'{fam} ' if fam else ''}alpha {d['alpha']:.4f}, "
                         f"u_max {d['u_max']:.1f} "
                         f"{u['u_max']}, t_f {mt['maneuver_time_s']:.3f} s, max mu "
                         f"{mu:.3f} {mu_u}")
        elif d.get("reference_tf_s") is not None:
            mu = ("" if not ({"mu_max_deg_s", "mu_max"} & set(mt)) else
                  f", max mu {mt.get('mu_max_deg_s', mt.get('mu_max')):.3f} "
                  f"{'deg/s' if 'mu_max_deg_s' in mt else u.get('mu_max', '')}")
            lines.append(f"  reference      {d['reference']}, t_f {d['reference_tf_s']:.3f} s"
                         f"{mu} (flown as designed; gains only)")
        over, over_u = coordinate(mt, "overshoot", u)
        settle = mt["settling_time_s"]
        settle = ("not settled in the run" if settle >= d["duration_s"]
                  else f"{settle:.2f} s")  # the search counts an unsettled run at its length
        lines.append(f"  nominal        overshoot {over:.4g} {over_u}, settling "
                     f"{settle}, sampled-loop margin "
                     f"{mt['stability_margin']:.4f}")
        lines.append(f"  vibration      residual energy at {d['duration_s']:g} s "
                     f"{mt['residual_energy']:.3e} {u['residual_energy']}, p95 over the draws "
                     f"{d['validation']['p95_residual_energy']:.3e}")
        if "robust_settling_time_s" in mt:
            ro, ro_u = coordinate(mt, "robust_overshoot", u)
            lines.append(f"  worst corner   overshoot {ro:.4g} {ro_u}, "
                         f"settling {mt['robust_settling_time_s']:.2f} s (of "
                         f"{d['simulations'] // n} plants)")
        status = "met" if d["constraints_met"] else "NOT met: " + ", ".join(d["binding"])
        if not d["constraints_met"] and not d["given_gains"] and not d.get(
                "feasible_evaluated", 1):
            closest = ("the least-violating one" if not f else
                       "the one meeting all of them on the most search draws, "
                       f"{100 * f['fraction_meeting'].get('all', 0.0):.1f} %")
            status += (f" (none of the {n - 1} designs searched in the box meets them; this "
                       f"is {closest})")
        if f:
            status += (f" (chance constraints: each in >= {100 * f['chance']:g} % of the "
                       f"{f['draws']} search draws; sampled-loop margin >= "
                       f"{d['required_stability_margin']:g} on every draw, least "
                       f"{f['min_stability_margin']:.4f})")
        lines.append(f"  constraints    {status}")
        lines.append(validation_line(d["validation"], u))
        if "out_of_sample" in d["validation"]:
            lines += side_by_side(d)
        fails = d["validation"].get("failures")
        if fails:
            lines.append(f"  failing draws  {fails['sentence']}")
        return "\n".join(lines)

    def table(self) -> dict[str, np.ndarray]:
        """Every evaluated point: gains, shape, objective, violation and metrics (SI)."""
        names = [str(v) for v in self.arrays["table_columns"]]
        return {n: self.arrays["table"][:, i] for i, n in enumerate(names)}

    def validation_table(self) -> dict[str, np.ndarray]:
        """One row per validation draw: the plant factors and every metric (SI)."""
        return validation_table(self.arrays)

    def figure(self, file=None):
        """The search over (g1, g2) with the stable region's edges and the winner, the Pareto
        fronts and the validation histograms."""
        from slewopt.design.plots import plot_search

        res, val = self.live
        translation = self.data.get("coordinate") == "translation"
        return plot_search(res, val, file, gain_scale=self.data["gain_scale"],
                           gain_unit=self.data["units"]["u_max"], translation=translation,
                           energy_unit=self.data["units"]["residual_energy"])

    def save(self, stem):
        """``stem.json`` and ``stem.npz`` (:meth:`JobResult.save`) and ``stem.csv``: every
        evaluated point, SI units (each written atomically)."""
        paths = super().save(stem)
        names = [str(v) for v in self.arrays["table_columns"]]
        table = self.arrays["table"]

        def write_csv(tmp) -> None:
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write("# every evaluated point of slewopt tune, SI units (gains N m/rad, "
                         "N m s/rad, -; angles rad; times s; energies J; torques N m)\n")
                np.savetxt(fh, table, delimiter=",", header=",".join(names), comments="",
                           fmt="%.10g")

        csv = atomic_write(paths[0].with_suffix(".csv"), write_csv)
        return (*paths, csv)


@check_arguments
def tune(problem: Problem | str | os.PathLike, law: str = "II", *,
         objective: str | None = None, max_overshoot: float | None = None,
         max_settling: float | None = None, max_saturation: float | None = None,
         min_margin: float | None = None, no_constraints: bool = False,
         g1_max: float | None = None, g2_max: float | None = None, tune_g3: bool = False,
         alpha: float | None = None, ref_umax: float | None = None, tune_alpha: bool = False,
         tune_umax: bool = False, ref_umax_range: Pair | None = None,
         max_mu: float | None = None, robust: bool = False, worst_case: bool = False,
         fleet: int | None = None, quantile: float | None = None, chance: float | None = None,
         draws: int = 100, duration: float | None = None, seed: int = 0,
         modes: int | None = None,
         elements: int = 12, damping: float | None = None, popsize: int | None = None,
         generations: int | None = None, ideal: bool = False, gains: Pair | None = None,
         reference: str | None = None,
         progress: Callable[[str], None] | None = None, **renamed) -> Tuning:
    """Tune law I or II inside the stable region and validate the winner (``slewopt tune``).

    Parameters
    ----------
    problem : Problem or path
        The problem, or its TOML file.
    law : str
        ``"I"`` or ``"II"``.
    objective : str, optional
        What to minimize, one of :data:`slewopt.design.search.OBJECTIVES` (default: the
        problem's ``[tuning]`` objective).
    max_overshoot : float, optional
        Overshoot bound in the problem's angle unit (default: ``[tuning]``, else none).
    max_settling : float, optional
        Settling-time bound [s] (default: ``[tuning]``, else none).
    max_saturation : float, optional
        Bound on the time at the torque limit [s] (default: ``[tuning]``, else none).
    min_margin : float, optional
        Required ``1 -`` spectral radius of the sampled loop (default: ``[tuning]``, else 1e-3).
    no_constraints : bool
        Ignore the problem file's ``[tuning]`` constraints.
    g1_max : float, optional
        Upper bound of g1, torque unit per rad (default: 10 x the torque limit).
    g2_max : float, optional
        Upper bound of g2, torque unit per rad/s (default: 5 x the torque limit).
    tune_g3 : bool
        Also search g3 in [-3.5, 4].
    alpha : float, optional
        Laws II and exact: the reference's alpha (default: the problem's).
    ref_umax : float, optional
        Laws II and exact: the reference's u_max in the problem's torque unit (default: the
        torque limit); the actuator keeps the problem's torque limit.
    tune_alpha : bool
        Law II: also search alpha in [0, 0.24].
    tune_umax : bool
        Law II: also search the reference's u_max in ``ref_umax_range``.
    ref_umax_range : str or pair of float, optional
        Law II: ``LO,HI`` of the u_max search, torque unit (default: 0.5 to 1 x the limit).
    max_mu : float, optional
        Law II: bound on max mu(t) of Eq 22, the problem's angle unit per second.
    robust : bool
        Also fly every candidate on four corners of the ``[uncertainty]`` box.
    worst_case : bool
        With ``robust``: check overshoot and settling on the worst corner.
    fleet : int, optional
        Fly every candidate on this many plant draws of ``[uncertainty]`` (common random
        numbers: the same draws and noise for every candidate and generation, from a stream
        of ``seed`` the validation never uses): the objective becomes its ``quantile`` over
        them and the constraints chance constraints at ``chance``.
    quantile : float, optional
        With ``fleet``: the quantile of the objective, in (0, 1) (default 0.95).
    chance : float, optional
        With ``fleet``: the fraction of the draws each constraint must hold on, in (0, 1]
        (default: ``quantile``).
    draws : int
        Monte Carlo plant draws of the validation.
    duration : float, optional
        Length of every run [s] (default: ``experiment.duration``).
    seed : int
        Seed of the search, the noise and the draws.
    modes : int, optional
        Flexible modes (default 6, or all the model has when fewer).
    elements : int
        Finite elements per beam.
    damping : float, optional
        Modal damping of the flexible modes (default: ``experiment.damping_ratio``).
    popsize : int, optional
        Population per free parameter of the differential evolution (default 16; with a
        fleet 4, since each candidate costs ``fleet`` simulations).
    generations : int, optional
        Generations of the differential evolution (default 15; with a fleet 8).
    ideal : bool
        Search in the ideal setting (the validation is always realistic).
    gains : str or sequence of float, optional
        Skip the search: evaluate and validate these gains (problem units).
    reference : str, optional
        Laws II and exact: the reference flown, a spec of :mod:`slewopt.references.spec`
        (default ``torque-shaped``, the problem's alpha and torque limit). The torque-shaped
        and versine families keep their shape knob (``alpha`` in the spec or ``--alpha``,
        ``--tune-alpha``, ``--tune-umax``, ``--max-mu``); any other reference is flown as
        designed (gains only; its max mu of Eq 22 is reported).
    progress : callable, optional
        Called with a line of progress per generation and stage (e.g. print to stderr).
    **renamed
        The old spellings ``umax`` and ``umax_range`` are refused with the new ones
        (``ref_umax``, ``ref_umax_range``).

    Returns
    -------
    Tuning
        The design, its metrics, every evaluated point and the validation.
    """
    refuse_renamed(renamed, "tune")
    base = as_problem(problem)
    refuse_rate_limit(base, "tune")
    if law not in TUNE_LAWS:
        raise ValueError(f"--law = {law!r}: must be one of {', '.join(TUNE_LAWS)}")
    prob = with_damping(base, damping, ideal=ideal)
    u = prob.units
    k = 1.0 / to_display(1.0, u.torque)
    umax_limit = prob.maneuver.torque_limit
    elements = check_elements(elements)
    modes = fit_modes(prob, modes, 6, elements)
    family, alpha, ref_umax, fixed, ref_text = reference_options(
        reference, law, base, modes, elements, alpha, ref_umax)
    if fixed is not None:
        knobs = [f for f, on in (("--tune-alpha", tune_alpha), ("--tune-umax", tune_umax),
                                 ("--ref-umax-range", ref_umax_range is not None),
                                 ("--max-mu", max_mu is not None)) if on]
        if knobs:
            raise ValueError(f"{', '.join(knobs)}: only for the torque-shaped and versine "
                             f"references; --reference = {ref_text!r} is flown as designed "
                             "(gains only)")
        if law == "II" and prob.tuning.max_mu is not None and not no_constraints:
            raise ValueError(f"[tuning] max_mu: constrains the torque-shaped and versine "
                             f"references' search; --reference = {ref_text!r} has no shape "
                             "to tune (use --no-constraints or another problem file)")
        a_ref = u_ref = u_rng = None
    else:
        a_ref, u_ref, u_rng = shape_options(law, prob, k, alpha, ref_umax, tune_alpha,
                                            tune_umax, ref_umax_range, max_mu)
    if worst_case and not robust:
        raise ValueError("--worst-case: only with --robust")
    fleet, quantile, chance = fleet_options(fleet, quantile, chance, robust=robust)
    popsize = (4 if fleet else 16) if popsize is None else popsize
    generations = (8 if fleet else 15) if generations is None else generations
    draws = check_draws(draws)
    seed = check_int(seed, "--seed", 0)
    popsize = check_int(popsize, "--popsize", 2, MAX_POPSIZE)
    generations = check_int(generations, "--generations", 1, MAX_GENERATIONS)
    if gains is not None:
        search_only = [f for f, on in (("--tune-alpha", tune_alpha), ("--tune-umax", tune_umax),
                                       ("--tune-g3", tune_g3), ("--g1-max", g1_max is not None),
                                       ("--g2-max", g2_max is not None)) if on]
        if search_only:
            raise ValueError(f"{', '.join(search_only)}: search options, not for --gains "
                             "(which evaluates and validates the given design)")
    for flag, value in (("--g1-max", g1_max), ("--g2-max", g2_max), ("--duration", duration)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ValueError(f"{flag} = {value:g}: must be a finite number > 0")
    box = GainBox(g1=(0.0, g1_max * k if g1_max is not None else 10 * umax_limit),
                  g2=(0.0, g2_max * k if g2_max is not None else 5 * umax_limit),
                  g3=(-3.5, 4.0) if tune_g3 else None,
                  alpha=(0.0, 0.24) if tune_alpha else None, u_ref=u_rng)
    cons = constraints_from(prob, law, max_overshoot=max_overshoot, max_settling=max_settling,
                        max_saturation=max_saturation, min_margin=min_margin, max_mu=max_mu,
                        no_constraints=no_constraints, worst_case=worst_case, fleet=bool(fleet))
    run_length = duration if duration is not None else prob.experiment.duration
    if cons.max_settling is not None and cons.max_settling >= run_length:
        # the search counts a run that never settles at the run's length: a bound at or
        # beyond it could never fail, and an unsettled design would read as meeting it
        raise ValueError(f"--max-settling (or [tuning] max_settling) = {cons.max_settling:g} s: "
                         "must be below the run's "
                         f"length, {run_length:g} s (--duration, default experiment.duration), "
                         "or a run that never settles would meet it")
    objective = objective or prob.tuning.objective
    if objective not in OBJECTIVES:
        raise ValueError(f"--objective = {objective!r}: must be one of "
                         f"{', '.join(sorted(OBJECTIVES))}")
    say = progress or (lambda _m: None)
    if fleet:
        say(f"drawing a fleet of {fleet} plants (quantile {quantile:g}, chance {chance:g})")
    case = tuning_case(prob, law, modes, elements, seed, duration, a_ref, u_ref, ideal=ideal,
                       robust=robust, model_problem=base, fleet=fleet, quantile=quantile,
                       chance=chance, family=family, fixed=fixed)
    if gains is not None:
        gd = gains_display(gains, law)
        stable_gains(gd, "--gains", u.torque)
        given = Gains(gd[0] * k, gd[1] * k, gd[2])
        res = evaluate_fixed(case, given.as_array(), objective, cons)
    else:
        res = tune_gains(case, box, objective=objective, constraints=cons, seed=seed,
                         popsize=popsize, maxiter=generations, progress=say)
    say(f"validating over {draws} fresh plant draws")
    realistic, vcons = val_problem_and_constraints(base, law, damping, cons)
    a_win, u_win = (a_ref, u_ref) if res.shape is None else (float(res.shape[0]),
                                                             float(res.shape[1]))
    val = validate_design(realistic, law, res.gains, draws=draws, seed=seed, n_flexible=modes,
                          n_elements=elements, constraints=vcons, alpha=a_win, u_ref=u_win,
                          duration=duration, family=family or "torque-shaped",
                          **({} if fixed is None else fixed.run_kwargs()))
    n_plants = 1 + len(case.robust_plants) + (fleet or 0)
    d = tuning_report(prob, law, objective, res, val, n_plants, realistic.structure.damping_ratio,
                      quantile=quantile or 0.95)
    if law == "exact" and fixed is None:
        d.update(alpha=a_ref, u_max=u_ref * to_display(1.0, u.torque))
    d["reference"] = ref_text
    if family not in (None, "torque-shaped"):
        d["reference_family"] = family
    if fixed is not None:
        d["reference_tf_s"] = fixed.tf
        if law == "II" and res.gains[1] > 0:
            r = readout(prob)
            d["metrics"][r.key("mu_max", "deg_s")] = float(r.pos(fixed.mu(res.gains)[2]))
    d.update(given_gains=gains is not None, seed=seed, modes=modes, elements=elements,
             duration_s=duration if duration is not None else prob.experiment.duration,
             gain_scale=to_display(1.0, u.torque),
             validation_constraints=constraint_dict(vcons, u),
             required_stability_margin=cons.min_stability_margin)
    names, table = res.table()
    arrays = {"evaluated_gains": res.evaluated, "evaluated_objective": res.evaluated_objective,
              "evaluated_violation": res.evaluated_violation, "winner": res.gains,
              **{f"evaluated_{key}": v for key, v in res.evaluated_metrics.items()},
              **validation_arrays(val), "table": table, "table_columns": np.array(names)}
    if res.shape is not None:
        arrays["winner_shape"] = res.shape
    if case.fleet is not None:  # the search fleet's draws and the winner on each
        arrays["fleet_factors"] = case.fleet.factors
        arrays.update({f"fleet_winner_{key}": v for key, v in res.fleet_draws.items()})
    return Tuning(d, arrays, (res, val))


@check_arguments
def validate(problem: Problem | str | os.PathLike, design: Tuning | Pair, *,
             law: str | None = None, draws: int = 100, seed: int = 0,
             modes: int | None = None,
             elements: int = 12, alpha: float | None = None, ref_umax: float | None = None,
             max_overshoot: float | None = None, max_settling: float | None = None,
             max_saturation: float | None = None, no_constraints: bool = False,
             duration: float | None = None, damping: float | None = None,
             reference: str | None = None, **renamed) -> ValidationReport:
    """Fly a design over Monte Carlo plant draws of ``[uncertainty]`` in the realistic loop.

    The same validation ``slewopt tune`` runs on its winner (``tune(...).data["validation"]``
    equals ``validate(problem, that_tuning, ...)``'s for the same draws, seed and modes).

    Parameters
    ----------
    problem : Problem or path
        The problem, or its TOML file.
    design : Tuning, str or sequence of float
        A :class:`Tuning` (its law, gains and reference shape), or gains ``G1,G2,G3`` in the
        problem's torque unit per rad, per rad/s and dimensionless.
    law : str, optional
        ``"I"`` or ``"II"`` (default: the tuning's, else ``"II"``).
    draws : int
        Plant draws.
    seed : int
        Seed of the draws, noise and disturbances.
    modes : int, optional
        Flexible modes (default 6, or all the model has when fewer).
    elements : int
        Finite elements per beam.
    alpha : float, optional
        Law II's reference alpha for given gains (default: the problem's).
    ref_umax : float, optional
        Law II's (or exact's) reference u_max for given gains, the problem's torque unit
        (default: the torque limit).
    max_overshoot : float, optional
        Overshoot bound, the problem's angle unit (default: ``[tuning]``).
    max_settling : float, optional
        Settling bound [s] (default: ``[tuning]``).
    max_saturation : float, optional
        Saturation-time bound [s] (default: ``[tuning]``).
    no_constraints : bool
        Ignore ``[tuning]``'s bounds (the verdict is then "no constraints given").
    duration : float, optional
        Length of every run [s] (default: ``experiment.duration``).
    damping : float, optional
        Modal damping (default: ``experiment.damping_ratio``).
    reference : str, optional
        For given gains: the reference flown, a spec of :mod:`slewopt.references.spec`
        (default torque-shaped; a :class:`Tuning` carries its own).
    **renamed
        The old spelling ``umax`` is refused with the new one (``ref_umax``).

    Returns
    -------
    ValidationReport
        Percentiles, the fraction of draws meeting each bound, the verdict and every draw.
    """
    refuse_renamed(renamed, "validate")
    base = as_problem(problem)
    refuse_rate_limit(base, "validate")
    u = base.units
    k = 1.0 / to_display(1.0, u.torque)
    elements = check_elements(elements)
    modes = fit_modes(base, modes, 6, elements)
    if isinstance(design, Tuning):
        if alpha is not None or ref_umax is not None or reference is not None:
            raise ValueError("alpha, ref_umax, reference: a Tuning carries its own reference")
        dlaw = design.data["law"]
        if law is not None and law != dlaw:
            raise ValueError(f"law = {law!r}: the design was tuned for law {dlaw}")
        law = dlaw
        g = np.asarray(design.arrays["winner"], float)
        a_win = design.data["alpha"]
        u_win = None if design.data["u_max"] is None else design.data["u_max"] * k
        family, _, _, fixed, ref_text = reference_options(
            design.data.get("reference"), law, base, modes, elements, None, None)
    else:
        law = "II" if law is None else law
        if law not in TUNE_LAWS:
            raise ValueError(f"law = {law!r}: must be one of {', '.join(TUNE_LAWS)}")
        gd = gains_display(design, law, flag="design")
        stable_gains(gd, "design", u.torque)
        g = np.array(gains_si(design, law, u.torque, flag="design"))
        family, alpha, ref_umax, fixed, ref_text = reference_options(
            reference, law, base, modes, elements, alpha, ref_umax)
        a_win, u_win = None, None
        if fixed is None:
            a_win, u_win, _ = shape_options(law, base, k, alpha, ref_umax, False, False, None,
                                            None)
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"--duration = {duration:g}: must be a finite number > 0 [s]")
    draws = check_draws(draws)
    seed = check_int(seed, "--seed", 0)
    cons = constraints_from(base, law, max_overshoot=max_overshoot, max_settling=max_settling,
                        max_saturation=max_saturation, min_margin=None, max_mu=None,
                        no_constraints=no_constraints, worst_case=False)
    realistic, vcons = val_problem_and_constraints(base, law, damping, cons)
    val = validate_design(realistic, law, g, draws=draws, seed=seed, n_flexible=modes,
                          n_elements=elements, constraints=vcons, alpha=a_win, u_ref=u_win,
                          duration=duration, family=family or "torque-shaped",
                          **({} if fixed is None else fixed.run_kwargs()))
    gs = to_display(1.0, u.torque)
    d = {"problem": base.name, "law": law, "gains": [g[0] * gs, g[1] * gs, g[2]],
         "reference": ref_text,
         "alpha": a_win, "u_max": None if u_win is None else u_win * gs, "seed": seed,
         "modes": modes, "elements": elements,
         "validation_damping_ratio": realistic.structure.damping_ratio,
         "constraints": constraint_dict(vcons, u),
         # a fleet tuning's validation states its quantile, as slewopt tune printed it
         "validation": validation_dict(val, readout(base), _tuned_quantile(design)),
         "coordinate": "rotation" if readout(base).rotation else "translation",
         "units": units_of(readout(base))}
    return ValidationReport(d, validation_arrays(val), val)


def _tuned_quantile(design) -> float:
    """The quantile a fleet-tuned design was tuned for (0.95 otherwise)."""
    fleet = design.data.get("fleet") if isinstance(design, Tuning) else None
    return float(fleet["quantile"]) if fleet else 0.95
