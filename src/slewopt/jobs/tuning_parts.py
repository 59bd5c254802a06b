"""The pieces of the tune and validate jobs (:mod:`slewopt.jobs.tuning`): the flags turned into
a search case and constraints, the fleet of plant draws, and the report in display units
(nominal, search-fleet and fresh-draw statistics side by side).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from slewopt.design.fleet import make_fleet
from slewopt.design.robust import corner_factors, perturbed_plant
from slewopt.design.search import ALL_AS_VALIDATED, Constraints, ShapeFamily, TuningCase
from slewopt.design.validate import Validation
from slewopt.jobs.checks import MAX_FLEET, check_positive, parse_pair
from slewopt.jobs.inputs import with_damping
from slewopt.loop.experiment import loop_config, make_reference
from slewopt.loop.plant import FrictionPlant
from slewopt.model import build_model, truncate
from slewopt.problem.readout import Readout, readout
from slewopt.problem.units import to_display
from slewopt.references.torque_shaped import TorqueShapedProfile
from slewopt.references.versine import VersineProfile
from slewopt.sweep.stats import order_statistic_ranks

__all__ = [
    "RENAMED",
    "TUNE_LAWS",
    "constraint_dict",
    "constraints_from",
    "coordinate",
    "family_profiles",
    "fleet_dict",
    "fleet_options",
    "q_label",
    "reference_options",
    "refuse_renamed",
    "shape_options",
    "side_by_side",
    "tuning_case",
    "tuning_report",
    "units_of",
    "val_problem_and_constraints",
    "validation_arrays",
    "validation_dict",
    "validation_line",
    "validation_table",
]

TUNE_LAWS = ("I", "II", "exact")
"""The laws ``slewopt tune`` searches (exact: Eq 20, the design model's flexible response)."""


def shape_options(law, problem, k, alpha, ref_umax, tune_alpha, tune_umax, ref_umax_range,
                  max_mu):
    """The reference's nominal (alpha, u_ref) (laws II and exact) and law II's search range
    of u_ref; ``None`` for law I, which has no reference torque shape."""
    m = problem.maneuver
    limit = m.torque_limit
    shape_flags = {"--alpha": alpha is not None, "--ref-umax": ref_umax is not None,
                   "--tune-alpha": tune_alpha, "--tune-umax": tune_umax,
                   "--ref-umax-range": ref_umax_range is not None,
                   "--max-mu": max_mu is not None}
    if law == "I":
        used = [f for f, on in shape_flags.items() if on]
        if used:
            raise ValueError(f"{', '.join(used)}: only for --law II or exact (law I has no "
                             "reference torque shape)")
        return None, None, None
    if law == "exact":
        used = [f for f in ("--tune-alpha", "--tune-umax", "--ref-umax-range", "--max-mu")
                if shape_flags[f]]
        if used:
            raise ValueError(f"{', '.join(used)}: only for --law II (the exact law's reference "
                             "is the design model's flexible response to one shape; its gains "
                             "are searched with the shape given by --alpha and --ref-umax)")
    alpha = m.alpha if alpha is None else alpha
    if not 0 <= alpha < 0.25:
        raise ValueError(f"--alpha = {float(alpha):g}: must be in [0, 0.25)")
    u_ref = limit if ref_umax is None else ref_umax * k
    if not 0 < u_ref <= limit * (1 + 1e-12):
        raise ValueError(f"--ref-umax = {float(ref_umax):g}: must be in (0, torque_limit = "
                         f"{limit / k:g}] (the reference never asks more than the actuator)")
    rng = None
    if tune_umax:
        lo, hi = (0.5 * limit, limit) if ref_umax_range is None else (
            v * k for v in parse_pair(ref_umax_range, "--ref-umax-range"))
        if not 0 < lo < hi <= limit * (1 + 1e-12):
            raise ValueError(f"--ref-umax-range = {lo / k:g},{hi / k:g}: need 0 < LO < HI <= "
                             f"torque_limit = {limit / k:g}")
        rng = (lo, hi)
    elif ref_umax_range is not None:
        raise ValueError("--ref-umax-range: only with --tune-umax")
    return alpha, u_ref, rng


def constraints_from(problem, law, *, max_overshoot, max_settling, max_saturation, min_margin,
                 max_mu, no_constraints, worst_case, fleet=False) -> Constraints:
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
        min_stability_margin=margin, max_mu=mu, worst_case=worst_case, fleet=fleet)


RENAMED = {"umax": ("ref_umax", "--ref-umax"), "umax_range": ("ref_umax_range", "--ref-umax-range")}
"""Old spellings of the reference's torque (``--umax`` means the actuator's limit, as in
``slewopt simulate``)."""


def refuse_renamed(kwargs: dict, job: str) -> None:
    """Refuse the old spellings (:data:`RENAMED`) with the new one; any other unknown keyword
    is a TypeError, as Python's own."""
    for old, (new, flag) in RENAMED.items():
        if old in kwargs:
            raise ValueError(f"{old} (--{old.replace('_', '-')}): the reference's u_max is now "
                             f"{new} ({flag}); --umax means the actuator's torque limit, as in "
                             "slewopt simulate")
    if kwargs:
        raise TypeError(f"{job}() got an unexpected keyword argument {next(iter(kwargs))!r}")


def fleet_options(fleet, quantile, chance, *, robust: bool):
    """Checked ``(K, q, p)`` of a fleet search (``(None, None, None)`` without one)."""
    if fleet is None:
        used = [f for f, v in (("--quantile", quantile), ("--chance", chance)) if v is not None]
        if used:
            raise ValueError(f"{', '.join(used)}: only with --fleet K (statistics over K plant "
                             "draws)")
        return None, None, None
    if (isinstance(fleet, bool) or not isinstance(fleet, int | np.integer)
            or not 1 <= fleet <= MAX_FLEET):
        raise ValueError(f"--fleet = {fleet!r}: must be an integer in [1, {MAX_FLEET}] (plant "
                         "draws every candidate is flown on)")
    if robust:
        raise ValueError("--robust: not with --fleet (the fleet's draws replace the four "
                         "corners)")
    q = 0.95 if quantile is None else quantile
    if not (isinstance(q, float | int) and 0 < q < 1):
        raise ValueError(f"--quantile = {q!r}: must be in (0, 1) (0.95: the 95th percentile)")
    p = q if chance is None else chance
    if not (isinstance(p, float | int) and 0 < p <= 1):
        raise ValueError(f"--chance = {p!r}: must be in (0, 1] (the fraction of draws each "
                         "constraint must hold on)")
    return int(fleet), float(q), float(p)


def tuning_case(problem, law, modes, elements, seed, duration, alpha, u_ref, *, ideal, robust,
                model_problem, fleet=None, quantile=0.95, chance=None,
                family: str = "torque-shaped", fixed=None) -> TuningCase:
    """The nominal plant, loop and reference a candidate is flown on (and the corners, or a
    fleet of ``fleet`` plant draws from the seed's fleet stream); mu of Eq 22 on
    ``model_problem``'s structure, the paper's model (as for Fig 7).

    ``family``: the shape family of ``(alpha, u_ref)`` (torque-shaped or versine); ``fixed``:
    a built reference (:class:`~slewopt.jobs.reference.SlewReference`) flown as it is
    instead (no shape knob)."""
    modal = truncate(build_model(problem, elements), modes)
    config = loop_config(problem, ideal=ideal, seed=seed, duration=duration)
    e = problem.experiment
    plant = FrictionPlant(modal, 0.0 if ideal else e.friction_coulomb,
                          0.0 if ideal else e.friction_viscous)
    m = problem.maneuver
    shape = None
    if fixed is not None:
        ref = make_reference(problem, modal, law, config, **fixed.run_kwargs())
    elif family != "torque-shaped":
        ref = make_reference(problem, modal, law, config,
                             **family_profiles(problem, family, alpha, u_ref, modal))
    else:
        ref = make_reference(problem, modal, law, config, alpha=alpha, u_max=u_ref)
    if law == "II" and fixed is None:
        paper = truncate(build_model(model_problem, elements), modes)
        shape = ShapeFamily(m.angle, problem.design_inertia, m.start, problem.beam_inertia,
                            alpha, u_ref, model=paper, family=family)
    corners: list[FrictionPlant] = []
    if robust:
        corners = [perturbed_plant(problem, f, elements, modes, ideal=ideal)
                   for f in corner_factors(problem)]
    drawn = None if fleet is None else make_fleet(
        problem, fleet, seed, config, n_flexible=modes, n_elements=elements, ideal=ideal,
        quantile=quantile, chance=chance)
    return TuningCase(plant, config, ref, modal.rest_state(m.start), m.start, m.final,
                      shape=shape, robust_plants=tuple(corners), fleet=drawn)


def family_profiles(problem, family: str, alpha: float, u_ref: float, modal) -> dict:
    """``profile`` (law II: the design inertia) and ``flexible`` (Eq 20: ``modal``'s rigid
    inertia) of a shape family's reference, as :func:`make_reference` takes them."""
    make = TorqueShapedProfile if family == "torque-shaped" else VersineProfile
    m = problem.maneuver
    return {"profile": make(m.angle, u_ref, problem.design_inertia, alpha, m.start),
            "flexible": make(m.angle, u_ref, modal.model.rigid_inertia, alpha, m.start)}


def reference_options(reference, law, base, modes, elements, alpha, ref_umax):
    """A tune / validate ``--reference`` spec as ``(family, alpha, ref_umax, fixed, text)``:
    the torque-shaped and versine families (their knobs merged with ``--alpha`` and
    ``--ref-umax``, never both), or any other reference built on the design model (``fixed``,
    a :class:`~slewopt.jobs.reference.SlewReference`; no shape knob); ``text`` its canonical
    spec (``None`` for law I, which flies none)."""
    from slewopt.jobs.reference import build_reference
    from slewopt.model import modal_model
    from slewopt.references.spec import parse_reference_spec

    if reference is None:
        return "torque-shaped", alpha, ref_umax, None, None if law == "I" else "torque-shaped"
    spec = parse_reference_spec(reference)
    if law == "I":
        raise ValueError(f"--reference = {spec.text!r}: law I regulates to a fixed point and "
                         "flies no reference; use --law II or exact")
    if spec.name in ("torque-shaped", "versine"):
        a, u = spec.get("alpha"), spec.get("umax")
        both = [f for f, x, y in (("--alpha", a, alpha), ("--ref-umax", u, ref_umax))
                if x is not None and y is not None]
        if both:
            raise ValueError(f"--reference = {spec.text!r} and {both[0]}: give the reference's "
                             "shape once (in the spec or by the flag)")
        return (spec.name, alpha if a is None else a, ref_umax if u is None else u, None,
                spec.text)
    given = [f for f, v in (("--alpha", alpha), ("--ref-umax", ref_umax)) if v is not None]
    if given:
        raise ValueError(f"{', '.join(given)}: shape the torque-shaped and versine references; "
                         f"--reference = {spec.text!r} has no such knob")
    design = modal_model(base, modes, "fe", elements)
    return None, None, None, build_reference(base, spec, design, elements=elements), spec.text


def validation_dict(val: Validation, r: Readout, q: float = 0.95, level: float = 0.95) -> dict:
    """The validation in display units: percentiles, fractions and verdict, and the
    out-of-sample statistics with their intervals at ``level`` (Wilson for each fraction
    meeting a constraint, order statistics for the ``q``-quantiles) and the failing draws'
    factors."""
    s = val.summary()
    settle = s["settling_time"]["p95"]

    def est(name, scale):
        e = val.quantile(name, q, level)
        return {"value": scale(e.value), "low": scale(e.lo), "high": scale(e.hi)}

    return {"draws": val.draws,
            r.key("p95_overshoot"): r.pos(s["overshoot"]["p95"]),
            "p95_settling_time_s": None if not np.isfinite(settle) else settle,
            r.key("median_residual_angle", neutral="median_residual_position"):
                r.pos(s["residual_angle"]["median"]),
            "p95_residual_energy": r.en(s["residual_energy"]["p95"]),
            "fraction_meeting": val.fraction_meeting, "verdict": val.verdict,
            "out_of_sample": {
                "quantile": q, "level": level,
                "fraction_meeting": {k: {"fraction": f, "low": lo, "high": hi} for k, (
                    f, lo, hi) in val.meeting_intervals(level).items()},
                r.key("overshoot"): est("overshoot", r.pos),
                "settling_time_s": est("settling_time", float),
                "residual_energy": est("residual_energy", r.en)},
            "failures": val.failures().to_dict() if val.meets else None}


def fleet_dict(res, r: Readout) -> dict | None:
    """The search fleet's statistics of the design (in-sample, display units), ``None``
    without a fleet."""
    if not res.fleet_draws:
        return None
    m = res.metrics
    o = res.options
    return {"draws": o["fleet"], "quantile": o["quantile"], "chance": o["chance"],
            r.key("overshoot"): r.pos(m["fleet_overshoot"]),
            "settling_time_s": m["fleet_settling_time"],
            "residual_energy": r.en(m["fleet_residual_energy"]),
            r.key("chance_overshoot"): r.pos(m["chance_overshoot"]),
            "chance_settling_time_s": m["chance_settling_time"],
            "min_stability_margin": m["fleet_stability_margin"],
            "fraction_meeting": res.fleet_meeting}


def interval_lines(v: dict, units: dict) -> list[str]:
    """The out-of-sample quantiles and fractions with their intervals, and the failing draws,
    as summary lines (none for a result saved before they existed)."""
    oos = v.get("out_of_sample")
    if not oos:
        return []
    ql = q_label(oos["quantile"])
    e, unit = coordinate(oos, "overshoot", units)
    # an interval end is open (-inf or inf) when the draws are too few to bound the quantile;
    # a saved None is then that end, not an unsettled run
    low_rank, high_rank = order_statistic_ranks(v["draws"], oos["quantile"], oos["level"])
    open_low, open_high = low_rank < 1, high_rank > v["draws"]

    def ci(x, fmt):
        def f(y, none="inf"):
            return none if y is None else format(y, fmt)
        return (f"{f(x['value'])} [{f(x['low'], '-inf' if open_low else 'inf')}, "
                f"{f(x['high'])}]")

    line = (f"  out of sample  {ql} overshoot {ci(e, '.3g')} {unit}, {ql} settling "
            f"{ci(oos['settling_time_s'], '.2f')} s")
    fm = oos["fraction_meeting"].get("all")
    if fm:
        line += (f"; all constraints met in {100 * fm['fraction']:.1f} % [{100 * fm['low']:.1f}, "
                 f"{100 * fm['high']:.1f}]")
    line += f" ({100 * oos['level']:g} % intervals"
    if open_low or open_high:
        line += (f"; {v['draws']} draw{'s are' if v['draws'] != 1 else ' is'} too few to "
                 f"bound the {ql} on {'both sides' if open_low and open_high else 'one side'}")
    out = [line + ")"]
    if v.get("failures"):
        out.append(f"  failing draws  {v['failures']['sentence']}")
    return out


def q_label(q: float) -> str:
    """``p95`` for 0.95."""
    return f"p{100 * q:g}"


def side_by_side(d: dict) -> list[str]:
    """Nominal, search-fleet and fresh-draw statistics of a tuning report as table rows."""
    from slewopt.results import text_table

    u = d["units"]
    f, v = d["fleet"], d["validation"]
    oos = v["out_of_sample"]
    ql = q_label(oos["quantile"])
    over_n, unit = coordinate(d["metrics"], "overshoot", u)
    over_f, _ = coordinate(f, "overshoot", u) if f else (None, "")
    over_v, _ = coordinate(oos, "overshoot", u)

    def num(x, fmt):
        return "inf" if x is None else format(x, fmt)

    def ci(e, fmt):
        return f"{num(e['value'], fmt)} [{num(e['low'], fmt)}, {num(e['high'], fmt)}]"

    def settle(x):  # the search counts a run that never settles at the run's length
        return "inf" if x is None or x >= d["duration_s"] else format(x, ".2f")

    rows = [[f"overshoot [{unit}]", num(over_n, ".3g"), num(over_f, ".3g") if f else "-",
             ci(over_v, ".3g")],
            ["settling [s]", settle(d["metrics"]["settling_time_s"]),
             settle(f["settling_time_s"]) if f else "-", ci(oos["settling_time_s"], ".2f")],
            [f"residual energy [{u['residual_energy']}]",
             num(d["metrics"]["residual_energy"], ".2e"),
             num(f["residual_energy"], ".2e") if f else "-", ci(oos["residual_energy"], ".2e")]]
    fin_all = dict(f["fraction_meeting"]) if f else {}
    if ALL_AS_VALIDATED in fin_all:  # the same constraints on both sides of the "all" row
        fin_all["all"] = fin_all.pop(ALL_AS_VALIDATED)
    for name, e in oos["fraction_meeting"].items():
        fin = fin_all.get(name)
        rows.append([f"meets {name} [%]", "-", "-" if fin is None else f"{100 * fin:.1f}",
                     f"{100 * e['fraction']:.1f} [{100 * e['low']:.1f}, {100 * e['high']:.1f}]"])
    if "sampled stability" in fin_all and "sampled stability" not in oos["fraction_meeting"]:
        rows.append(["meets sampled stability [%]", "-",
                     f"{100 * fin_all['sampled stability']:.1f}", "not checked"])
    head = ["", "nominal", f"{ql} of {f['draws']} search draws" if f else "(no fleet)",
            f"{ql} of {v['draws']} fresh draws [{100 * oos['level']:g} % CI]"]
    return ["  " + line for line in text_table(head, rows).splitlines()]


def units_of(r: Readout) -> dict[str, str]:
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


def coordinate(d: dict, name: str, units: dict) -> tuple[float, str]:
    """The value and unit of coordinate ``name`` in ``d`` (``name_deg``, or ``name`` with its
    unit in ``units``)."""
    if f"{name}_deg" in d:
        return d[f"{name}_deg"], "deg"
    return d[name], units.get(name, "")


def validation_line(v: dict, units: dict) -> str:
    """The one-line validation summary (draws, p95 overshoot and settling, verdict)."""
    p95s = "inf" if v["p95_settling_time_s"] is None else f"{v['p95_settling_time_s']:.2f}"
    over, unit = coordinate(v, "p95_overshoot", units)
    return (f"  validation     {v['draws']} draws: p95 overshoot {over:.4g} "
            f"{unit}, p95 settling {p95s} s; {v['verdict']}")


def validation_arrays(val: Validation) -> dict[str, np.ndarray]:
    """The validation's per-draw arrays (SI): factors and every metric."""
    return {"draw_factors": val.factors,
            **{f"validation_{k}": v for k, v in val.metrics.items()}}


def validation_table(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """One column per factor and metric of the validation draws (SI)."""
    f = arrays["draw_factors"]
    cols = {name: f[:, i] for i, name in enumerate(("stiffness_factor", "tip_mass_factor",
                                                    "hub_inertia_factor", "friction_factor"))}
    cols.update({k.removeprefix("validation_"): v for k, v in arrays.items()
                 if k.startswith("validation_")})
    return cols


def val_problem_and_constraints(base, law, damping, cons: Constraints):
    """The realistic problem the validation flies and the constraints it checks per draw
    (the search-only ones dropped)."""
    realistic = with_damping(base, damping)
    return realistic, dataclasses.replace(cons, min_stability_margin=None, max_mu=None,
                                          worst_case=False, fleet=False)


def constraint_dict(c: Constraints, u) -> dict[str, float]:
    """The active validation bounds in display units (angle unit, s)."""
    out = {}
    if c.max_overshoot is not None:
        out[f"max_overshoot_{u.angle}"] = to_display(c.max_overshoot, u.angle)
    if c.max_settling is not None:
        out["max_settling_s"] = c.max_settling
    if c.max_saturation is not None:
        out["max_saturation_s"] = c.max_saturation
    return out


def tuning_report(problem, law, objective, res, val, n_plants, val_damping, *,
                  quantile: float = 0.95) -> dict:
    """What ``slewopt tune --json`` prints: the design, its metrics, the fleet and the
    validation statistics, the Pareto fronts (display units)."""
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
        "feasible_evaluated": int(np.sum(np.asarray(res.evaluated_violation) <= 0)),
        "metrics": metrics,
        "validation": validation_dict(val, r, quantile),
        "coordinate": "rotation" if r.rotation else "translation",
        "evaluations": res.evaluations, "simulations": res.evaluations * n_plants,
        "seconds": res.seconds,
        "plant_damping_ratio": problem.structure.damping_ratio,
        "validation_damping_ratio": val_damping,
        "pareto": front("settling_time", "residual_energy", r.en(1.0), "residual_energy"),
        "units": units_of(r),
        "fleet": fleet_dict(res, r),
    }
    if "fleet_settling_time" in em:
        d["pareto_fleet"] = front("fleet_settling_time", "fleet_residual_energy", r.en(1.0),
                                  "fleet_residual_energy")
    if "robust_settling_time" in em:
        d["pareto_robust"] = front("settling_time", "robust_settling_time", 1.0,
                                   "robust_settling_time_s")
    return d
