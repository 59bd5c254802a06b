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

import dataclasses
import math
import os
from collections.abc import Callable, Sequence

import numpy as np

from slewopt._io import atomic_write
from slewopt.design.robust import corner_factors, perturbed_problem
from slewopt.design.search import (
    OBJECTIVES,
    Constraints,
    GainBox,
    SearchResult,
    ShapeFamily,
    TuningCase,
    evaluate_fixed,
    tune_gains,
)
from slewopt.design.validate import Validation, validate_design
from slewopt.jobs.checks import (
    check_elements,
    check_int,
    check_positive,
    fit_modes,
    parse_pair,
    stable_gains,
)
from slewopt.jobs.inputs import (
    as_problem,
    gains_display,
    gains_si,
    refuse_rate_limit,
    with_damping,
)
from slewopt.loop.experiment import loop_config, make_reference
from slewopt.loop.laws import Gains
from slewopt.loop.plant import FrictionPlant
from slewopt.model import build_model, truncate
from slewopt.problem.readout import Readout, readout
from slewopt.problem.spec import Problem
from slewopt.problem.units import to_display
from slewopt.results import JobResult

__all__ = ["TUNE_LAWS", "Tuning", "ValidationReport", "tune", "validate"]

TUNE_LAWS = ("I", "II")
Pair = str | Sequence[float]


def _shape_options(law, problem, k, alpha, umax, tune_alpha, tune_umax, umax_range, max_mu):
    """Law II's nominal (alpha, u_ref) and the search range of u_ref."""
    m = problem.maneuver
    limit = m.torque_limit
    shape_flags = {"--alpha": alpha is not None, "--umax": umax is not None,
                   "--tune-alpha": tune_alpha, "--tune-umax": tune_umax,
                   "--umax-range": umax_range is not None, "--max-mu": max_mu is not None}
    if law != "II":
        used = [f for f, on in shape_flags.items() if on]
        if used:
            raise ValueError(f"{', '.join(used)}: only for --law II (law I has no reference "
                             "torque shape)")
        return None, None, None
    alpha = m.alpha if alpha is None else alpha
    if not 0 <= alpha < 0.25:
        raise ValueError(f"--alpha = {float(alpha):g}: must be in [0, 0.25)")
    u_ref = limit if umax is None else umax * k
    if not 0 < u_ref <= limit * (1 + 1e-12):
        raise ValueError(f"--umax = {float(umax):g}: must be in (0, torque_limit = "
                         f"{limit / k:g}] (the reference never asks more than the actuator)")
    rng = None
    if tune_umax:
        lo, hi = (0.5 * limit, limit) if umax_range is None else (
            v * k for v in parse_pair(umax_range, "--umax-range"))
        if not 0 < lo < hi <= limit * (1 + 1e-12):
            raise ValueError(f"--umax-range = {lo / k:g},{hi / k:g}: need 0 < LO < HI <= "
                             f"torque_limit = {limit / k:g}")
        rng = (lo, hi)
    elif umax_range is not None:
        raise ValueError("--umax-range: only with --tune-umax")
    return alpha, u_ref, rng


def _constraints(problem, law, *, max_overshoot, max_settling, max_saturation, min_margin,
                 max_mu, no_constraints, worst_case) -> Constraints:
    """Given bounds, else the problem file's ``[tuning]`` ones (unless ``no_constraints``).
    Angles are in the problem's angle unit (deg for tamu1991; the displacement unit for
    translation problems), per second for ``max_mu``."""
    t = problem.tuning
    k_ang = 1.0 / to_display(1.0, problem.units.angle)

    def pick(flag, from_file, scale=1.0, name="", unit="", zero=True):
        if flag is not None:
            return check_positive(flag, name, unit, zero=zero) * scale
        return None if no_constraints else from_file

    ang = problem.units.angle
    mu = None if law != "II" and max_mu is None else pick(max_mu, t.max_mu, k_ang, "--max-mu",
                                                          f"{ang}/s")
    if min_margin is not None:
        if not 0 <= min_margin < 1:
            raise ValueError(f"--min-margin = {min_margin!r}: must be in [0, 1) (1 - the "
                             "sampled loop's spectral radius)")
        margin = min_margin
    else:
        margin = 1e-3 if no_constraints else t.min_stability_margin
    return Constraints(
        max_overshoot=pick(max_overshoot, t.max_overshoot, k_ang, "--max-overshoot", ang),
        max_settling=pick(max_settling, t.max_settling, 1.0, "--max-settling", "s", zero=False),
        max_saturation=pick(max_saturation, t.max_saturation, 1.0, "--max-saturation", "s"),
        min_stability_margin=margin, max_mu=mu, worst_case=worst_case)


def _case(problem, law, modes, elements, seed, duration, alpha, u_ref, *, ideal, robust,
          model_problem) -> TuningCase:
    """The nominal plant, loop and reference a candidate is flown on (and the corners);
    mu of Eq 22 on ``model_problem``'s structure, the paper's model (as for Fig 7)."""
    modal = truncate(build_model(problem, elements), modes)
    config = loop_config(problem, ideal=ideal, seed=seed, duration=duration)
    e = problem.experiment
    plant = FrictionPlant(modal, 0.0 if ideal else e.friction_coulomb,
                          0.0 if ideal else e.friction_viscous)
    m = problem.maneuver
    ref = make_reference(problem, modal, law, config, alpha=alpha, u_max=u_ref)
    shape = None
    if law == "II":
        paper = truncate(build_model(model_problem, elements), modes)
        shape = ShapeFamily(m.angle, problem.design_inertia, m.start, problem.beam_inertia,
                            alpha, u_ref, model=paper)
    corners: list[FrictionPlant] = []
    if robust:
        for f in corner_factors(problem):
            p = perturbed_problem(problem, f)
            cm = truncate(build_model(p, elements), modes)
            pe = p.experiment
            corners.append(FrictionPlant(cm, 0.0 if ideal else pe.friction_coulomb,
                                         0.0 if ideal else pe.friction_viscous))
    return TuningCase(plant, config, ref, modal.rest_state(m.start), m.start, m.final,
                      shape=shape, robust_plants=tuple(corners))


def _validation_dict(val: Validation, r: Readout) -> dict:
    s = val.summary()
    settle = s["settling_time"]["p95"]
    return {"draws": val.draws,
            r.key("p95_overshoot"): r.pos(s["overshoot"]["p95"]),
            "p95_settling_time_s": None if not np.isfinite(settle) else settle,
            r.key("median_residual_angle", neutral="median_residual_position"):
                r.pos(s["residual_angle"]["median"]),
            "p95_residual_energy": r.en(s["residual_energy"]["p95"]),
            "fraction_meeting": val.fraction_meeting, "verdict": val.verdict}


def _units_of(r: Readout) -> dict[str, str]:
    """The ``units`` entries of the coordinate keys (translation problems; rotation keys say
    ``_deg`` in their names) and of the energies and gains."""
    per = "rad" if r.rotation else "m"
    out = {"gains": f"{r.effort}/{per}, {r.effort}*s/{per}, -", "u_max": r.effort,
           "residual_energy": r.energy, "p95_residual_energy": r.energy}
    if not r.rotation:
        out.update({k: r.position for k in ("overshoot", "robust_overshoot", "p95_overshoot",
                                            "median_residual_position")})
        out["mu_max"] = r.rate
    return out


def _coord(d: dict, name: str, units: dict) -> tuple[float, str]:
    """The value and unit of coordinate ``name`` in ``d`` (``name_deg``, or ``name`` with its
    unit in ``units``)."""
    if f"{name}_deg" in d:
        return d[f"{name}_deg"], "deg"
    return d[name], units.get(name, "")


def _validation_line(v: dict, units: dict) -> str:
    p95s = "inf" if v["p95_settling_time_s"] is None else f"{v['p95_settling_time_s']:.2f}"
    over, unit = _coord(v, "p95_overshoot", units)
    return (f"  validation     {v['draws']} draws: p95 overshoot {over:.4g} "
            f"{unit}, p95 settling {p95s} s; {v['verdict']}")


def _validation_arrays(val: Validation) -> dict[str, np.ndarray]:
    return {"draw_factors": val.factors,
            **{f"validation_{k}": v for k, v in val.metrics.items()}}


def _validation_table(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    f = arrays["draw_factors"]
    cols = {name: f[:, i] for i, name in enumerate(("stiffness_factor", "tip_mass_factor",
                                                    "hub_inertia_factor", "friction_factor"))}
    cols.update({k.removeprefix("validation_"): v for k, v in arrays.items()
                 if k.startswith("validation_")})
    return cols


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
        if d["alpha"] is not None:
            lines.append(f"  reference      alpha {d['alpha']:.4f}, u_max {d['u_max']:.1f} "
                         f"{u['u_max']}")
        c = d["constraints"]
        lines.append("  constraints    " + (", ".join(f"{k} <= {v:g}" for k, v in c.items())
                                            if c else "none given"))
        lines.append(_validation_line(d["validation"], u))
        return "\n".join(lines)

    def table(self) -> dict[str, np.ndarray]:
        """One row per draw: the plant factors and every metric (SI)."""
        return _validation_table(self.arrays)

    def figure(self, file=None):
        """Histograms of the overshoot, settling time and residual energy over the draws."""
        from slewopt.design.plots import plot_validation

        return plot_validation(self.live, file)


class Tuning(JobResult):
    """A tuned (or given) design, its search and its validation (``slewopt.tune``).

    ``live`` is ``(SearchResult, Validation)``; ``arrays`` hold every evaluated point
    (``evaluated_*``), the winner and the validation draws (SI); :meth:`table` is every
    evaluated point, also written as ``stem.csv`` by :meth:`save`.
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
        what = "given gains" if d["given_gains"] else f"tuned for {d['objective']['name']}"
        n = d["evaluations"]
        sims = (f"{n} simulations" if d["simulations"] == n else
                f"{n} candidates on {d['simulations'] // n} plants, {d['simulations']} "
                "simulations")
        g = d["gains"]
        mt = d["metrics"]
        lines = [f"{d['problem']}: law {d['law']} {what} ({sims}, {d['seconds']:.1f} s)",
                 f"  gains          {g[0]:.1f}, {g[1]:.1f}, {g[2]:.2f} ({u['gains']})"]
        if d["alpha"] is not None:
            mu, mu_u = (mt["mu_max_deg_s"], "deg/s") if "mu_max_deg_s" in mt else (
                mt["mu_max"], u.get("mu_max", ""))
            lines.append(f"  reference      alpha {d['alpha']:.4f}, u_max {d['u_max']:.1f} "
                         f"{u['u_max']}, t_f {mt['maneuver_time_s']:.3f} s, max mu "
                         f"{mu:.3f} {mu_u}")
        over, over_u = _coord(mt, "overshoot", u)
        lines.append(f"  nominal        overshoot {over:.4g} {over_u}, settling "
                     f"{mt['settling_time_s']:.2f} s, sampled-loop margin "
                     f"{mt['stability_margin']:.4f}")
        lines.append(f"  vibration      residual energy at {d['duration_s']:g} s "
                     f"{mt['residual_energy']:.3e} {u['residual_energy']}, p95 over the draws "
                     f"{d['validation']['p95_residual_energy']:.3e}")
        if "robust_settling_time_s" in mt:
            ro, ro_u = _coord(mt, "robust_overshoot", u)
            lines.append(f"  worst corner   overshoot {ro:.4g} {ro_u}, "
                         f"settling {mt['robust_settling_time_s']:.2f} s (of "
                         f"{d['simulations'] // n} plants)")
        status = "met" if d["constraints_met"] else "NOT met: " + ", ".join(d["binding"])
        lines.append(f"  constraints    {status}")
        lines.append(_validation_line(d["validation"], u))
        return "\n".join(lines)

    def table(self) -> dict[str, np.ndarray]:
        """Every evaluated point: gains, shape, objective, violation and metrics (SI)."""
        names = [str(v) for v in self.arrays["table_columns"]]
        return {n: self.arrays["table"][:, i] for i, n in enumerate(names)}

    def validation_table(self) -> dict[str, np.ndarray]:
        """One row per validation draw: the plant factors and every metric (SI)."""
        return _validation_table(self.arrays)

    def figure(self, file=None):
        """The search over (g1, g2) with the stable region's edges and the winner, the Pareto
        fronts and the validation histograms."""
        from slewopt.design.plots import plot_search

        res, val = self.live
        translation = self.data.get("coordinate") == "translation"
        return plot_search(res, val, file, gain_scale=self.data["gain_scale"],
                           gain_unit=self.data["units"]["u_max"], translation=translation)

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


def _val_problem_and_constraints(base, law, damping, cons: Constraints):
    realistic = with_damping(base, damping)
    return realistic, dataclasses.replace(cons, min_stability_margin=None, max_mu=None,
                                          worst_case=False)


def tune(problem: Problem | str | os.PathLike, law: str = "II", *,
         objective: str | None = None, max_overshoot: float | None = None,
         max_settling: float | None = None, max_saturation: float | None = None,
         min_margin: float | None = None, no_constraints: bool = False,
         g1_max: float | None = None, g2_max: float | None = None, tune_g3: bool = False,
         alpha: float | None = None, umax: float | None = None, tune_alpha: bool = False,
         tune_umax: bool = False, umax_range: Pair | None = None,
         max_mu: float | None = None, robust: bool = False, worst_case: bool = False,
         draws: int = 100, duration: float | None = None, seed: int = 0,
         modes: int | None = None,
         elements: int = 12, damping: float | None = None, popsize: int = 16,
         generations: int = 15, ideal: bool = False, gains: Pair | None = None,
         progress: Callable[[str], None] | None = None) -> Tuning:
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
        Law II: the reference's alpha (default: the problem's).
    umax : float, optional
        Law II: the reference's u_max in the problem's torque unit (default: the torque
        limit); the actuator keeps the problem's torque limit.
    tune_alpha : bool
        Law II: also search alpha in [0, 0.24].
    tune_umax : bool
        Law II: also search the reference's u_max in ``umax_range``.
    umax_range : str or pair of float, optional
        Law II: ``LO,HI`` of the u_max search, torque unit (default: 0.5 to 1 x the limit).
    max_mu : float, optional
        Law II: bound on max mu(t) of Eq 22, the problem's angle unit per second.
    robust : bool
        Also fly every candidate on four corners of the ``[uncertainty]`` box.
    worst_case : bool
        With ``robust``: check overshoot and settling on the worst corner.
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
    popsize : int
        Population per free parameter of the differential evolution.
    generations : int
        Generations of the differential evolution.
    ideal : bool
        Search in the ideal setting (the validation is always realistic).
    gains : str or sequence of float, optional
        Skip the search: evaluate and validate these gains (problem units).
    progress : callable, optional
        Called with a line of progress per generation and stage (e.g. print to stderr).

    Returns
    -------
    Tuning
        The design, its metrics, every evaluated point and the validation.
    """
    base = as_problem(problem)
    refuse_rate_limit(base, "tune")
    if law not in TUNE_LAWS:
        raise ValueError(f"--law = {law!r}: must be one of {', '.join(TUNE_LAWS)}")
    prob = with_damping(base, damping, ideal=ideal)
    u = prob.units
    k = 1.0 / to_display(1.0, u.torque)
    umax_limit = prob.maneuver.torque_limit
    a_ref, u_ref, u_rng = _shape_options(law, prob, k, alpha, umax, tune_alpha, tune_umax,
                                         umax_range, max_mu)
    if worst_case and not robust:
        raise ValueError("--worst-case: only with --robust")
    elements = check_elements(elements)
    modes = fit_modes(prob, modes, 6, elements)
    draws = check_int(draws, "--draws", 1)
    seed = check_int(seed, "--seed", 0)
    popsize = check_int(popsize, "--popsize", 2)
    generations = check_int(generations, "--generations", 1)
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
    cons = _constraints(prob, law, max_overshoot=max_overshoot, max_settling=max_settling,
                        max_saturation=max_saturation, min_margin=min_margin, max_mu=max_mu,
                        no_constraints=no_constraints, worst_case=worst_case)
    objective = objective or prob.tuning.objective
    if objective not in OBJECTIVES:
        raise ValueError(f"--objective = {objective!r}: must be one of "
                         f"{', '.join(sorted(OBJECTIVES))}")
    case = _case(prob, law, modes, elements, seed, duration, a_ref, u_ref, ideal=ideal,
                 robust=robust, model_problem=base)
    say = progress or (lambda _m: None)
    if gains is not None:
        gd = gains_display(gains, law)
        stable_gains(gd, "--gains", u.torque)
        given = Gains(gd[0] * k, gd[1] * k, gd[2])
        res = evaluate_fixed(case, given.as_array(), objective, cons)
    else:
        res = tune_gains(case, box, objective=objective, constraints=cons, seed=seed,
                         popsize=popsize, maxiter=generations, progress=say)
    say(f"validating over {draws} plant draws")
    realistic, vcons = _val_problem_and_constraints(base, law, damping, cons)
    a_win, u_win = (None, None) if res.shape is None else (float(res.shape[0]),
                                                           float(res.shape[1]))
    val = validate_design(realistic, law, res.gains, draws=draws, seed=seed, n_flexible=modes,
                          n_elements=elements, constraints=vcons, alpha=a_win, u_ref=u_win,
                          duration=duration)
    n_plants = 1 + len(case.robust_plants)
    d = _report(prob, law, objective, res, val, n_plants, realistic.structure.damping_ratio)
    d.update(given_gains=gains is not None, seed=seed, modes=modes, elements=elements,
             duration_s=duration if duration is not None else prob.experiment.duration,
             gain_scale=to_display(1.0, u.torque),
             validation_constraints=_constraint_dict(vcons, u))
    names, table = res.table()
    arrays = {"evaluated_gains": res.evaluated, "evaluated_objective": res.evaluated_objective,
              "evaluated_violation": res.evaluated_violation, "winner": res.gains,
              **{f"evaluated_{key}": v for key, v in res.evaluated_metrics.items()},
              **_validation_arrays(val), "table": table, "table_columns": np.array(names)}
    if res.shape is not None:
        arrays["winner_shape"] = res.shape
    return Tuning(d, arrays, (res, val))


def _constraint_dict(c: Constraints, u) -> dict[str, float]:
    """The active validation bounds in display units (angle unit, s)."""
    out = {}
    if c.max_overshoot is not None:
        out[f"max_overshoot_{u.angle}"] = to_display(c.max_overshoot, u.angle)
    if c.max_settling is not None:
        out["max_settling_s"] = c.max_settling
    if c.max_saturation is not None:
        out["max_saturation_s"] = c.max_saturation
    return out


def _report(problem, law, objective, res, val, n_plants, val_damping) -> dict:
    u = problem.units
    r = readout(problem)
    gs = to_display(1.0, u.torque)
    ang = r.pos  # deg for rotation problems (the key names say so), else the length unit

    def gains_of(g) -> list[float]:
        return [float(g[0]) * gs, float(g[1]) * gs, float(g[2])]

    em = res.evaluated_metrics
    metrics = {r.key("overshoot"): ang(res.metrics["overshoot"]),
               "settling_time_s": res.metrics["settling_time"],
               "stability_margin": res.metrics["stability_margin"],
               "residual_energy": r.en(res.metrics["residual_energy"])}
    for key in ("maneuver_time", "robust_settling_time"):
        if key in res.metrics:
            metrics[f"{key}_s"] = res.metrics[key]
    if "mu_max" in res.metrics:
        metrics[r.key("mu_max", "deg_s")] = ang(res.metrics["mu_max"])
    if "robust_overshoot" in res.metrics:
        metrics[r.key("robust_overshoot")] = ang(res.metrics["robust_overshoot"])

    def front(first: str, second: str, scale: float, name: str) -> list[dict]:
        return [{"gains": gains_of(res.evaluated[i]),
                 **({"alpha": float(em["alpha"][i]), "u_max": float(em["u_ref"][i]) * gs}
                    if "alpha" in em else {}),
                 f"{first}_s": float(em[first][i]), name: float(em[second][i]) * scale}
                for i in res.pareto(first, second)]

    d = {
        "problem": problem.name, "law": law, "gains": gains_of(res.gains),
        "alpha": None if res.shape is None else float(res.shape[0]),
        "u_max": None if res.shape is None else float(res.shape[1]) * gs,
        "objective": {"name": objective, "value": res.value},
        "constraints_met": res.constraints_met, "binding": list(res.binding),
        "metrics": metrics,
        "validation": _validation_dict(val, r),
        "coordinate": "rotation" if r.rotation else "translation",
        "evaluations": res.evaluations, "simulations": res.evaluations * n_plants,
        "seconds": res.seconds,
        "plant_damping_ratio": problem.structure.damping_ratio,
        "validation_damping_ratio": val_damping,
        "pareto": front("settling_time", "residual_energy", r.en(1.0), "residual_energy"),
        "units": _units_of(r),
    }
    if "robust_settling_time" in em:
        d["pareto_robust"] = front("settling_time", "robust_settling_time", 1.0,
                                   "robust_settling_time_s")
    return d


def validate(problem: Problem | str | os.PathLike, design: Tuning | Pair, *,
             law: str | None = None, draws: int = 100, seed: int = 0,
             modes: int | None = None,
             elements: int = 12, alpha: float | None = None, umax: float | None = None,
             max_overshoot: float | None = None, max_settling: float | None = None,
             max_saturation: float | None = None, no_constraints: bool = False,
             duration: float | None = None, damping: float | None = None) -> ValidationReport:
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
    umax : float, optional
        Law II's reference u_max for given gains, the problem's torque unit (default: the
        torque limit).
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

    Returns
    -------
    ValidationReport
        Percentiles, the fraction of draws meeting each bound, the verdict and every draw.
    """
    base = as_problem(problem)
    refuse_rate_limit(base, "validate")
    u = base.units
    k = 1.0 / to_display(1.0, u.torque)
    if isinstance(design, Tuning):
        if alpha is not None or umax is not None:
            raise ValueError("alpha, umax: a Tuning carries its own reference shape")
        dlaw = design.data["law"]
        if law is not None and law != dlaw:
            raise ValueError(f"law = {law!r}: the design was tuned for law {dlaw}")
        law = dlaw
        g = np.asarray(design.arrays["winner"], float)
        a_win = design.data["alpha"]
        u_win = None if design.data["u_max"] is None else design.data["u_max"] * k
    else:
        law = "II" if law is None else law
        if law not in TUNE_LAWS:
            raise ValueError(f"law = {law!r}: must be one of {', '.join(TUNE_LAWS)}")
        gd = gains_display(design, law, flag="design")
        stable_gains(gd, "design", u.torque)
        g = np.array(gains_si(design, law, u.torque, flag="design"))
        a_win, u_win, _ = _shape_options(law, base, k, alpha, umax, False, False, None, None)
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"--duration = {duration:g}: must be a finite number > 0 [s]")
    elements = check_elements(elements)
    modes = fit_modes(base, modes, 6, elements)
    draws = check_int(draws, "--draws", 1)
    seed = check_int(seed, "--seed", 0)
    cons = _constraints(base, law, max_overshoot=max_overshoot, max_settling=max_settling,
                        max_saturation=max_saturation, min_margin=None, max_mu=None,
                        no_constraints=no_constraints, worst_case=False)
    realistic, vcons = _val_problem_and_constraints(base, law, damping, cons)
    val = validate_design(realistic, law, g, draws=draws, seed=seed, n_flexible=modes,
                          n_elements=elements, constraints=vcons, alpha=a_win, u_ref=u_win,
                          duration=duration)
    gs = to_display(1.0, u.torque)
    d = {"problem": base.name, "law": law, "gains": [g[0] * gs, g[1] * gs, g[2]],
         "alpha": a_win, "u_max": None if u_win is None else u_win * gs, "seed": seed,
         "modes": modes, "elements": elements,
         "validation_damping_ratio": realistic.structure.damping_ratio,
         "constraints": _constraint_dict(vcons, u),
         "validation": _validation_dict(val, readout(base)),
         "coordinate": "rotation" if readout(base).rotation else "translation",
         "units": _units_of(readout(base))}
    return ValidationReport(d, _validation_arrays(val), val)
