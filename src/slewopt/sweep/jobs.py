"""The jobs a sweep task runs: one function per job, each a call of the front door
(:mod:`slewopt.jobs`: ``min_time``, ``compare``, ``simulate``, and the checks and defaults of
``modes`` and of ``validate``) with the spec's options as its keywords, so a task gets the
command's flag checks, defaults and units; the job's numbers come back as table columns in the
problem's units (its :func:`~slewopt.problem.readout.readout`: a translation problem's columns
name its length and force units, not degrees and torques).

Each job function takes the validated :class:`~slewopt.problem.spec.Problem` and the job's
options (checked by :func:`check_options`) and returns a :class:`JobResult`: a status
(``"ok"``, or ``"uncertified"`` for a minimum-time answer that misses its certificate), the
reason, and columns of equal length (one row per task, per profile, or per draw).

``validate`` differs from ``slewopt.validate`` (``tune --gains``) in one respect, on purpose:
every draw ``i`` has its own plant factors and its own noise stream, both derived from
``(seed, i)`` by :class:`numpy.random.SeedSequence`, so a draw's result does not depend on the
chunk (the task) it is flown in, and draw ``i`` is exactly a one-member run of its plant with
``seed = noise_seed`` (``slewopt simulate --seed``). ``slewopt.validate`` draws one batch from
one seed; the distributions are the same, the individual draws are not. Its options are
checked by the same functions as ``slewopt.validate``'s.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from slewopt.design.robust import FACTOR_NAMES, perturbed_plant
from slewopt.design.search import Constraints
from slewopt.jobs import compare, frontier, min_time, simulate
from slewopt.jobs.checks import (
    check_elements,
    check_positive,
    fit_modes,
    stable_gains,
)
from slewopt.jobs.inputs import (
    PAPER_GAINS,
    gains_display,
    gains_si,
    refuse_rate_limit,
    with_damping,
)
from slewopt.loop.experiment import LAWS, loop_config, make_reference
from slewopt.loop.metrics import slew_metrics
from slewopt.loop.simulate import simulate_loop
from slewopt.model import DEFAULT_ELEMENTS, MODEL_KINDS, build_model, modal_model, truncate
from slewopt.model.frequencies import compare_frequencies
from slewopt.ocp.solve import TRANSCRIPTIONS
from slewopt.problem.readout import readout
from slewopt.problem.spec import Problem
from slewopt.problem.units import to_display
from slewopt.references.spec import DEFAULT_REFERENCE, SPEC_HELP, parse_reference_spec
from slewopt.references.torque_shaped import TorqueShapedProfile
from slewopt.sweep.errors import SweepSpecError

__all__ = ["JOBS", "OPTIONS", "PAPER_GAINS", "JobResult", "check_options", "draw_factors",
           "job_compare", "job_frontier", "job_mintime", "job_modes", "job_simulate",
           "job_validate", "noise_seed", "unit_suffix"]


@dataclass(frozen=True)
class JobResult:
    """What a job returns: ``status`` (``"ok"`` or ``"uncertified"``), why, columns, and
    the time histories when asked (name -> array, SI)."""

    status: str
    columns: dict[str, Any]
    reason: str = ""
    rows: int = 1
    histories: dict[str, np.ndarray] | None = None


@dataclass(frozen=True)
class _Opt:
    """One option: its kind (int, float, floats, str, bool, gains), default and rule."""

    kind: str
    default: Any
    rule: str = ""
    choices: tuple[str, ...] = ()
    nullable: bool = False


def _elements(default: int) -> _Opt:
    return _Opt("int", default, ">=1")


def _modes(lowest: str = ">=1") -> _Opt:
    """``modes``: unset means the command's default (or all the model has when fewer)."""
    return _Opt("int", None, lowest, nullable=True)


_MODEL = _Opt("str", "fe", choices=MODEL_KINDS)
_SIM_SHARED = {
    "gains": _Opt("gains", None, nullable=True), "alpha": _Opt("float", None, "alpha",
                                                                nullable=True),
    "duration": _Opt("float", None, ">0", nullable=True),
    "damping": _Opt("float", None, "[0,1)", nullable=True),
}

#: Options of every job: the keywords of the front-door function of the same name (the
#: command's flags), with its defaults (``modes`` unset: the command's default).
OPTIONS: dict[str, dict[str, _Opt]] = {
    "modes": {"modes": _modes(), "elements": _elements(DEFAULT_ELEMENTS)},
    "mintime": {"modes": _modes(">=0"), "elements": _elements(DEFAULT_ELEMENTS),
                "model": _MODEL,
                "method": _Opt("str", "auto", choices=("auto", "costate", "collocation")),
                "transcription": _Opt("str", "trapezoidal", choices=tuple(sorted(TRANSCRIPTIONS))),
                "mesh": _Opt("int", None, ">=1", nullable=True),
                "rate_limit": _Opt("float", None, ">0", nullable=True)},
    "frontier": {"modes": _modes(">=0"), "elements": _elements(DEFAULT_ELEMENTS),
                 "rates": _Opt("floats", None, ">0", nullable=True)},
    "compare": {"modes": _modes(), "elements": _elements(DEFAULT_ELEMENTS), "model": _MODEL,
                "alpha": _Opt("float", None, "alpha", nullable=True),
                "mintime_modes": _Opt("int", 2, ">=-1")},
    "simulate": {"law": _Opt("str", None, choices=LAWS), **_SIM_SHARED,
                 "umax": _Opt("float", None, ">0", nullable=True),
                 "ideal": _Opt("bool", False), "seed": _Opt("int", 0, ">=0"),
                 "modes": _modes(), "elements": _elements(DEFAULT_ELEMENTS), "model": _MODEL,
                 "band": _Opt("float", 0.02, ">0"),
                 "plant": _Opt("str", "linear", choices=("linear", "nonlinear")),
                 "allow_unstable": _Opt("bool", False), "no_friction": _Opt("bool", False),
                 "open_loop": _Opt("bool", False),
                 "reference": _Opt("reference", None, nullable=True)},
    "validate": {"law": _Opt("str", None, choices=("I", "II")), **_SIM_SHARED,
                 "ref_umax": _Opt("float", None, ">0", nullable=True),
                 "modes": _modes(), "elements": _elements(12),
                 "max_overshoot": _Opt("float", None, ">=0", nullable=True),
                 "max_settling": _Opt("float", None, ">0", nullable=True),
                 "max_saturation": _Opt("float", None, ">=0", nullable=True),
                 "no_constraints": _Opt("bool", False)},
}
_RULES = {">=0": (lambda v: v >= 0, "must be >= 0"), ">=1": (lambda v: v >= 1, "must be >= 1"),
          ">=-1": (lambda v: v >= -1, "must be >= -1"), ">0": (lambda v: v > 0, "must be > 0"),
          "[0,1)": (lambda v: 0 <= v < 1, "must be in [0, 1)"),
          "alpha": (lambda v: 0 <= v <= 0.25, "must be in [0, 0.25]"), "": (lambda v: True, "")}


def check_options(job: str, given: dict[str, Any]) -> dict[str, Any]:
    """The job's options with defaults filled in; a :class:`SweepSpecError` names a bad one.

    Options in the problem's units where they carry one (gains, ``umax``, ``ref_umax``,
    ``rate_limit``, ``max_overshoot`` ...), as on the command line.
    """
    schema = OPTIONS[job]
    for key in given:
        if key == "umax" and "ref_umax" in schema:
            raise SweepSpecError(f"options.{key}", None, f"job {job!r} has no actuator "
                                 "option; the reference's torque of law II is options.ref_umax "
                                 "(as `slewopt tune --ref-umax`)")
        if key not in schema:
            raise SweepSpecError(f"options.{key}", None, f"unknown option of job {job!r}; "
                                 f"allowed: {', '.join(schema)}")
    out: dict[str, Any] = {}
    for key, opt in schema.items():
        name = f"options.{key}"
        if key not in given and opt.kind == "reference":
            continue  # left out when unset, so the tasks' keys stay those of before it existed
        if key not in given:
            if opt.default is None and not opt.nullable:
                raise SweepSpecError(name, None, f"missing required option of job {job!r}"
                                     + (f"; one of {', '.join(opt.choices)}" if opt.choices
                                        else ""))
            out[key] = opt.default
            continue
        v = given[key]
        if opt.kind == "int":
            ok = isinstance(v, int) and not isinstance(v, bool)
            what = "an integer"
        elif opt.kind == "float":
            ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            what = "a finite number"
            v = float(v) if ok else v
        elif opt.kind == "bool":
            ok, what = isinstance(v, bool), "true or false"
        elif opt.kind == "reference":
            if not isinstance(v, str):
                raise SweepSpecError(name, v, f"must be a reference spec text: {SPEC_HELP}")
            try:
                spec = parse_reference_spec(v)
            except ValueError as exc:
                raise SweepSpecError(name, v, str(exc)) from None
            if spec.is_file:
                raise SweepSpecError(name, v, "a reference file is not allowed in a sweep (its "
                                     "contents are not part of the tasks' keys, so a changed "
                                     "file would reuse stale results); use a named reference")
            ok, what, v = True, "", spec.text
        elif opt.kind == "str":
            ok, what = isinstance(v, str) and v in opt.choices, f"one of {', '.join(opt.choices)}"
        elif opt.kind == "floats":
            ok = (isinstance(v, list) and len(v) > 0 and all(
                isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
                and x > 0 for x in v))
            what = "a non-empty list of finite numbers > 0"
            v = [float(x) for x in v] if ok else v
        else:  # gains
            ok = (isinstance(v, list) and len(v) == 3 and all(
                isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
                for x in v))
            what = "three numbers [g1, g2, g3] in the problem's torque unit per rad, per rad/s, -"
            v = [float(x) for x in v] if ok else v
        if not ok:
            raise SweepSpecError(name, given[key], f"must be {what}")
        test, msg = _RULES[opt.rule]
        if opt.kind in ("int", "float") and not test(v):
            raise SweepSpecError(name, given[key], msg)
        out[key] = v
    ref = out.get("reference")
    if ref is not None and out.get("law") == "I" and ref != DEFAULT_REFERENCE:
        raise SweepSpecError("options.reference", given["reference"], "law I flies no "
                             "reference (it regulates to the target); use law II or exact")
    return out


def unit_suffix(unit: str) -> str:
    """A unit as a column-name suffix: ``"ozf*in"`` -> ``"ozf_in"``."""
    return re.sub(r"[^A-Za-z0-9]+", "_", unit).strip("_")


def job_modes(problem: Problem, opts: dict) -> JobResult:
    """``slewopt modes``: coupled and clamped natural frequencies [Hz], discretized and exact
    (the command's checks: ``--elements``, ``--modes`` fitted to the model, default 6)."""
    elements = check_elements(opts["elements"])
    modes = fit_modes(problem, opts["modes"], 6, elements, lowest=1)
    model = build_model(problem, elements)
    cmp = compare_frequencies(problem.structure, model, modes)
    hz = 1.0 / (2 * np.pi)
    cols: dict[str, Any] = {}
    for k in range(modes):
        cols[f"f{k + 1}_hz"] = cmp.coupled[k] * hz
        cols[f"f{k + 1}_exact_hz"] = cmp.coupled_exact[k] * hz
        cols[f"f{k + 1}_clamped_hz"] = cmp.clamped_exact[k] * hz
    u = problem.units
    cols[f"total_inertia_{unit_suffix(u.inertia)}"] = to_display(
        problem.structure.total_inertia, u.inertia)
    return JobResult("ok", cols)


def _none_nan(v) -> float:
    return math.nan if v is None else float(v)


def job_mintime(problem: Problem, opts: dict, *, histories: bool = False) -> JobResult:
    """``slewopt.min_time`` (``slewopt mintime``): the certified minimum-time slew (status
    ``uncertified`` if not), with the problem's torque-rate limit when it has one
    (``histories``: its arrays, e.g. ``t``, ``x``, ``u``)."""
    elements = check_elements(opts["elements"])
    modes = fit_modes(problem, opts["modes"], 2, elements)
    res = min_time(problem, modes, elements=elements, model=opts["model"],
                   method=opts["method"], transcription=opts["transcription"],
                   mesh=opts["mesh"], rate_limit=opts["rate_limit"])
    d = res.data
    m = problem.maneuver
    tf_shaped = d.get("tf_torque_shaped")
    if tf_shaped is None:
        tf_shaped = TorqueShapedProfile(m.angle, m.torque_limit, problem.structure.total_inertia,
                                        m.alpha).tf
    freqs = modal_model(problem, modes, opts["model"], elements).frequencies_hz
    cols = {
        "tf_s": d["tf"], "tf_rigid_s": d["tf_rigid"],
        "tf_excess_pct": 100 * (d["tf"] / d["tf_rigid"] - 1), "tf_torque_shaped_s": tf_shaped,
        "n_switches": len(d["switch_times"]), "terminal_error": _none_nan(d["terminal_error"]),
        "certified": bool(d["certified"]),
        "f1_hz": float(freqs[0]) if len(freqs) else math.nan,
    }
    reason = "; ".join(d["reasons"])
    hist = {k: np.asarray(v) for k, v in res.arrays.items()} if histories else None
    return JobResult("ok" if d["certified"] else "uncertified", cols, reason, histories=hist)


def job_compare(problem: Problem, opts: dict) -> JobResult:
    """``slewopt.compare`` (``slewopt compare``): one row per profile (bang-bang, shaped,
    shapers, minimum time), in the units of its ``units`` map."""
    res = compare(problem, modes=opts["modes"], elements=opts["elements"], model=opts["model"],
                  alpha=opts["alpha"], mintime_modes=opts["mintime_modes"])
    d = res.data
    u = d["units"]
    rows = d["profiles"]
    cols: dict[str, list] = {"profile": [r["name"] for r in rows], "tf_s": [r["tf"] for r in rows],
                             "time_penalty": [r["time_penalty"] for r in rows]}
    for name in ("residual_energy", "peak_root_moment", "peak_tip_deflection", "peak_torque",
                 "angle_error"):
        cols[f"{name}_{unit_suffix(u[name])}"] = [_none_nan(r[name]) for r in rows]
    cols["band_lo"] = [math.nan if r["robustness_band"] is None else r["robustness_band"][0]
                       for r in rows]
    cols["band_hi"] = [math.nan if r["robustness_band"] is None else r["robustness_band"][1]
                       for r in rows]
    return JobResult("ok", cols, "; ".join(d["notes"]), rows=len(rows))


def _metric_columns(problem: Problem) -> dict[str, tuple[str, Any]]:
    """Column name and SI-to-display conversion of every closed-loop metric, in the problem's
    readout (a rotation problem: ``overshoot_deg``; a translation one: ``overshoot_mm``)."""
    r = readout(problem)
    pos, eff, en = unit_suffix(r.position), unit_suffix(r.effort), unit_suffix(r.energy)
    moment = unit_suffix(problem.units.torque)
    k_moment = to_display(1.0, problem.units.torque)
    return {"overshoot": (f"overshoot_{pos}", r.pos), "settling_time": ("settling_time_s", None),
            "residual_angle": (f"abs_residual_{r.position_name}_{pos}", r.pos),
            "peak_torque": (f"peak_{r.effort_name}_{eff}", r.eff),
            "saturation_time": ("saturation_time_s", None),
            "residual_energy": (f"residual_energy_{en}", r.en),
            "peak_root_moment": (f"peak_root_moment_{moment}",
                                 lambda v: np.asarray(v, float) * k_moment)}


def job_simulate(problem: Problem, opts: dict, *, histories: bool = False) -> JobResult:
    """``slewopt.simulate`` (``slewopt simulate``): one closed-loop run and its metrics (and
    the sampled loop's spectral radius of a realistic linear run; ``histories``: ``t``,
    ``theta``, ``rate``, ``torque``, SI)."""
    res = simulate(problem, opts["law"], gains=opts["gains"], alpha=opts["alpha"],
                   umax=opts["umax"], ideal=opts["ideal"], seed=opts["seed"], modes=opts["modes"],
                   elements=opts["elements"], model=opts["model"], duration=opts["duration"],
                   band=opts["band"], damping=opts["damping"], plant=opts["plant"],
                   allow_unstable=opts["allow_unstable"], no_friction=opts["no_friction"],
                   open_loop=opts["open_loop"], reference=opts.get("reference"))
    d = res.data
    r = readout(problem)
    names = _metric_columns(problem)
    over, resid = r.key("overshoot"), r.key("residual_angle", neutral="residual_position")
    settle = d["settling_time_s"]
    cols = {
        names["overshoot"][0]: d[over],
        "settling_time_s": math.inf if settle is None else settle,
        # signed, as `slewopt simulate` prints it
        names["residual_angle"][0].replace("abs_", "", 1): d[resid],
        names["peak_torque"][0]: d["peak_torque"],
        "saturation_time_s": d["saturation_time_s"],
        names["residual_energy"][0]: d["residual_energy"],
    }
    if d["peak_root_moment"] is not None:  # a structure with beams
        cols[names["peak_root_moment"][0]] = d["peak_root_moment"]
    loop = d.get("sampled_loop")
    if loop is not None:
        cols["spectral_radius"] = loop["spectral_radius"]
    if opts.get("reference") is not None:  # the reference's time and Eq 22 bound
        if "reference_tf_s" in d:
            cols["reference_tf_s"] = d["reference_tf_s"]
        mu = "mu_max_deg_s" if "mu_max_deg_s" in d else "mu_max" if "mu_max" in d else None
        if mu is not None:
            cols[mu if r.rotation else f"mu_max_{unit_suffix(r.position)}_s"] = d[mu]
    hist = {k: np.asarray(v) for k, v in res.arrays.items()} if histories else None
    return JobResult("ok", {k: float(v) for k, v in cols.items()}, histories=hist)


def draw_factors(problem: Problem, seed: int, draws: range) -> np.ndarray:
    """Plant factors (stiffness, tip mass, hub inertia, friction) of ``draws``: draw ``i`` from
    its own stream ``SeedSequence(seed, spawn_key=(i, 0))``, uniform in ``1 +- [uncertainty]``."""
    u = problem.uncertainty
    half = np.array([u.stiffness, u.tip_mass, u.hub_inertia, u.friction])
    rows = [np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i, 0))).uniform(
        -1.0, 1.0, 4) for i in draws]
    return 1.0 + np.array(rows).reshape(-1, 4) * half


def noise_seed(seed: int, draw: int) -> int:
    """The noise seed of draw ``draw`` (a one-member run with this seed is the draw)."""
    ss = np.random.SeedSequence(seed, spawn_key=(draw, 1))
    return int(ss.generate_state(1, np.uint64)[0])


def _validation_inputs(problem: Problem, opts: dict):
    """The checks and defaults of ``slewopt.validate`` for given gains: the realistic plant,
    the gains (SI), law II's reference shape and the constraints (SI)."""
    law = opts["law"]
    refuse_rate_limit(problem, "validate")
    u = problem.units
    k = 1.0 / to_display(1.0, u.torque)
    gd = gains_display(opts["gains"], law, flag="gains")
    stable_gains(gd, "gains", u.torque)
    gains = np.array(gains_si(opts["gains"], law, u.torque, flag="gains"))
    m = problem.maneuver
    if law == "II":
        alpha = m.alpha if opts["alpha"] is None else opts["alpha"]
        if not 0 <= alpha < 0.25:
            raise ValueError(f"alpha = {alpha:g}: must be in [0, 0.25)")
        u_ref = m.torque_limit if opts["ref_umax"] is None else opts["ref_umax"] * k
        if not 0 < u_ref <= m.torque_limit * (1 + 1e-12):
            raise ValueError(f"ref_umax = {opts['ref_umax']:g}: must be in (0, torque_limit = "
                             f"{m.torque_limit / k:g}] (the reference never asks more than the "
                             "actuator)")
    else:
        used = [f for f in ("alpha", "ref_umax") if opts[f] is not None]
        if used:
            raise ValueError(f"{', '.join(used)}: only for law II (law I has no reference "
                             "torque shape)")
        alpha = u_ref = None
    t = problem.tuning
    k_ang = 1.0 / to_display(1.0, u.angle)

    def pick(given, from_file, scale, name, unit, zero=True):
        if given is not None:
            return check_positive(given, name, unit, zero=zero) * scale
        return None if opts["no_constraints"] else from_file

    cons = Constraints(
        max_overshoot=pick(opts["max_overshoot"], t.max_overshoot, k_ang, "max_overshoot",
                           u.angle),
        max_settling=pick(opts["max_settling"], t.max_settling, 1.0, "max_settling", "s",
                          zero=False),
        max_saturation=pick(opts["max_saturation"], t.max_saturation, 1.0, "max_saturation",
                            "s"))
    return with_damping(problem, opts["damping"]), gains, alpha, u_ref, cons


def job_validate(problem: Problem, opts: dict, draws: tuple[int, int, int], *,
                 histories: bool = False) -> JobResult:
    """``slewopt.validate``'s Monte Carlo validation of given gains for draws
    ``start <= i < stop`` of ``seed``: one batched realistic run, one plant and one noise
    stream per draw; one row per draw (``histories``: ``t`` and, one row per draw, ``draw``,
    ``theta``, ``rate``, ``torque``, ``stuck``, SI)."""
    start, stop, seed = draws
    law = opts["law"]
    problem, gains, alpha, u_ref, cons = _validation_inputs(problem, opts)
    ne = check_elements(opts["elements"])
    nf = fit_modes(problem, opts["modes"], 6, ne)
    index = range(start, stop)
    factors = draw_factors(problem, seed, index)
    seeds = tuple(noise_seed(seed, i) for i in index)
    config = dataclasses.replace(loop_config(problem, duration=opts["duration"]),
                                 member_seeds=seeds)
    nominal = truncate(build_model(problem, ne), nf)
    ref = make_reference(problem, nominal, law, config, alpha=alpha, u_max=u_ref)
    m = problem.maneuver
    plants, x0 = [], []
    for f in factors:
        plants.append(perturbed_plant(problem, f, ne, nf))
        x0.append(plants[-1].modal.rest_state(m.start))
    hist = simulate_loop(plants, ref, gains, np.array(x0), config, store_outputs=False)
    met = slew_metrics(hist, nominal, m.start, m.final, u_max=config.u_max)
    energy = np.array([pl.modal.vibration_energy(x)
                       for pl, x in zip(plants, hist.x_final, strict=True)])
    si = {"overshoot": met.overshoot, "settling_time": met.settling_time,
          "residual_angle": np.abs(met.residual_angle), "peak_torque": met.peak_torque,
          "saturation_time": met.saturation_time, "residual_energy": energy,
          "peak_root_moment": met.peak_root_moment}
    cols: dict[str, Any] = {"draw": np.arange(start, stop), "noise_seed": np.array(
        seeds, dtype=np.uint64)}
    for i, name in enumerate(FACTOR_NAMES):
        cols[f"factor_{name}"] = factors[:, i]
    for key, (col, conv) in _metric_columns(problem).items():
        if key == "peak_root_moment" and "root_moment" not in nominal.output_names:
            continue  # no beams: no root moment
        values = np.asarray(si[key], float)
        cols[col] = values if conv is None else np.asarray(conv(values), float)
    viol = cons.violations({**si, "stability_margin": np.ones(len(index))})
    ok = np.ones(len(index), bool)
    for key, v in viol.items():
        cols[f"meets_{key}"] = v <= 0
        ok &= v <= 0
    if viol:  # nothing to check is not a pass: no meets_ columns at all
        cols["meets_all"] = ok
    saved = None
    if histories:
        saved = {"t": hist.t, "draw": np.arange(start, stop), "theta": hist.theta,
                 "rate": hist.rate, "torque": hist.torque, "stuck": hist.stuck}
    return JobResult("ok", cols, rows=len(index), histories=saved)


def job_frontier(problem: Problem, opts: dict) -> JobResult:
    """``slewopt.frontier`` (``slewopt frontier``): the certified minimum time at each
    torque-rate limit, one row per rate (status ``uncertified`` if a rate's answer misses its
    certificate, with its reasons)."""
    res = frontier(problem, modes=opts["modes"], elements=opts["elements"],
                   rates=opts["rates"])
    d = res.data
    pts = d["points"]
    rate_col = f"rate_{unit_suffix(d['rate_unit'])}"
    cols: dict[str, list] = {
        rate_col: [p["rate"] for p in pts], "tf_s": [p["tf"] for p in pts],
        "tf_rigid_s": [p["tf_rigid"] for p in pts],
        "tf_excess_pct": [100 * (p["tf"] / d["tf_bang_bang"] - 1) for p in pts],
        "certified": [bool(p["certified"]) for p in pts], "method": [p["method"] for p in pts],
        "n_holds": [p["n_holds"] for p in pts], "n_switches": [p["n_switches"] for p in pts],
        "relative_gap": [_none_nan(p["relative_gap"]) for p in pts],
        "terminal_error": [_none_nan(p["terminal_error"]) for p in pts]}
    reasons = [f"rate {p['rate']:.6g}: {r}" for p in pts for r in p["reasons"]]
    ok = all(p["certified"] for p in pts)
    return JobResult("ok" if ok else "uncertified", cols, "; ".join(reasons), rows=len(pts))


JOBS = ("modes", "mintime", "frontier", "compare", "simulate", "validate")
