"""The jobs a sweep task runs: one function per job, the same library calls and defaults as
the command of the same name (``slewopt modes``, ``mintime``, ``compare``, ``simulate``, and
``tune --gains``'s Monte Carlo validation), returning table columns in the problem's units.

Each job function takes the validated :class:`~slewopt.problem.spec.Problem` and the job's
options (checked by :func:`check_options`) and returns a :class:`JobResult`: a status
(``"ok"``, or ``"uncertified"`` for a minimum-time answer that misses its certificate), the
reason, and columns of equal length (one row per task, per profile, or per draw).

``validate`` differs from ``tune --gains`` in one respect, on purpose: every draw ``i`` has its
own plant factors and its own noise stream, both derived from ``(seed, i)`` by
:class:`numpy.random.SeedSequence`, so a draw's result does not depend on the chunk (the task)
it is flown in, and draw ``i`` is exactly a one-member run of its plant with
``seed = noise_seed`` (``slewopt simulate --seed``). ``tune --gains`` draws one batch from one
seed; the distributions are the same, the individual draws are not.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from slewopt.design.robust import FACTOR_NAMES, perturbed_problem
from slewopt.design.sampled import sampled_loop_stability
from slewopt.design.search import Constraints
from slewopt.loop.experiment import LAWS, loop_config, make_reference, plant_problem, run_problem
from slewopt.loop.laws import Gains
from slewopt.loop.metrics import slew_metrics
from slewopt.loop.plant import FrictionPlant
from slewopt.loop.simulate import simulate_loop
from slewopt.model import DEFAULT_ELEMENTS, build_model, truncate
from slewopt.model.frequencies import compare_frequencies
from slewopt.ocp.solve import TRANSCRIPTIONS, solve_min_time
from slewopt.problem.readout import readout
from slewopt.problem.spec import Problem
from slewopt.problem.units import to_display
from slewopt.references.catalog import standard_profiles
from slewopt.references.compare import compare_profiles
from slewopt.references.torque_shaped import TorqueShapedProfile
from slewopt.sweep.errors import SweepSpecError

__all__ = ["JOBS", "OPTIONS", "PAPER_GAINS", "JobResult", "check_options", "draw_factors",
           "job_compare", "job_mintime", "job_modes", "job_simulate", "job_validate",
           "noise_seed", "unit_suffix"]

#: The paper's gains of law I and II (the problem's torque unit per rad, per rad/s, -), the
#: defaults of ``slewopt simulate``.
PAPER_GAINS = {"I": (600.0, 800.0, 0.0), "II": (3000.0, 800.0, 0.0), "exact": (3000.0, 800.0, 0.0)}


@dataclass(frozen=True)
class JobResult:
    """What a job returns: ``status`` (``"ok"`` or ``"uncertified"``), why, and columns."""

    status: str
    columns: dict[str, Any]
    reason: str = ""
    rows: int = 1


@dataclass(frozen=True)
class _Opt:
    """One option: its kind (int, float, str, bool, gains), default and rule."""

    kind: str
    default: Any
    rule: str = ""
    choices: tuple[str, ...] = ()
    nullable: bool = False


def _elements(default: int) -> _Opt:
    return _Opt("int", default, ">=1")


_SIM_SHARED = {
    "gains": _Opt("gains", None, nullable=True), "alpha": _Opt("float", None, "alpha",
                                                                nullable=True),
    "umax": _Opt("float", None, ">0", nullable=True),
    "duration": _Opt("float", None, ">0", nullable=True),
    "damping": _Opt("float", None, "[0,1)", nullable=True),
}

#: Options of every job, with the defaults of the command of the same name.
OPTIONS: dict[str, dict[str, _Opt]] = {
    "modes": {"modes": _Opt("int", 6, ">=1"), "elements": _elements(DEFAULT_ELEMENTS)},
    "mintime": {"modes": _Opt("int", 2, ">=0"), "elements": _elements(DEFAULT_ELEMENTS),
                "transcription": _Opt("str", "trapezoidal", choices=tuple(sorted(TRANSCRIPTIONS))),
                "mesh": _Opt("int", None, ">=1", nullable=True),
                "rate_limit": _Opt("float", None, ">0", nullable=True)},
    "compare": {"modes": _Opt("int", 10, ">=1"), "elements": _elements(DEFAULT_ELEMENTS),
                "alpha": _Opt("float", None, "alpha", nullable=True),
                "mintime_modes": _Opt("int", 2, ">=-1")},
    "simulate": {"law": _Opt("str", None, choices=LAWS), **_SIM_SHARED,
                 "ideal": _Opt("bool", False), "seed": _Opt("int", 0, ">=0"),
                 "modes": _Opt("int", 10, ">=1"), "elements": _elements(DEFAULT_ELEMENTS),
                 "band": _Opt("float", 0.02, ">0"),
                 "plant": _Opt("str", "linear", choices=("linear", "nonlinear")),
                 "allow_unstable": _Opt("bool", False)},
    "validate": {"law": _Opt("str", None, choices=("I", "II")), **_SIM_SHARED,
                 "modes": _Opt("int", 6, ">=1"), "elements": _elements(12),
                 "max_overshoot": _Opt("float", None, ">=0", nullable=True),
                 "max_settling": _Opt("float", None, ">0", nullable=True),
                 "max_saturation": _Opt("float", None, ">=0", nullable=True)},
}
_RULES = {">=0": (lambda v: v >= 0, "must be >= 0"), ">=1": (lambda v: v >= 1, "must be >= 1"),
          ">=-1": (lambda v: v >= -1, "must be >= -1"), ">0": (lambda v: v > 0, "must be > 0"),
          "[0,1)": (lambda v: 0 <= v < 1, "must be in [0, 1)"),
          "alpha": (lambda v: 0 <= v < 0.25, "must be in [0, 0.25)"), "": (lambda v: True, "")}


def check_options(job: str, given: dict[str, Any]) -> dict[str, Any]:
    """The job's options with defaults filled in; a :class:`SweepSpecError` names a bad one.

    Options in the problem's units where they carry one (gains, ``umax``, ``rate_limit``,
    ``max_overshoot`` ...), as on the command line.
    """
    schema = OPTIONS[job]
    for key in given:
        if key not in schema:
            raise SweepSpecError(f"options.{key}", None, f"unknown option of job {job!r}; "
                                 f"allowed: {', '.join(schema)}")
    out: dict[str, Any] = {}
    for key, opt in schema.items():
        name = f"options.{key}"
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
        elif opt.kind == "str":
            ok, what = isinstance(v, str) and v in opt.choices, f"one of {', '.join(opt.choices)}"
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
    return out


def unit_suffix(unit: str) -> str:
    """A unit as a column-name suffix: ``"ozf*in"`` -> ``"ozf_in"``."""
    return re.sub(r"[^A-Za-z0-9]+", "_", unit).strip("_")


def job_modes(problem: Problem, opts: dict) -> JobResult:
    """``slewopt modes``: coupled and clamped natural frequencies [Hz], discretized and exact."""
    model = build_model(problem, opts["elements"])
    cmp = compare_frequencies(problem.structure, model, opts["modes"])
    hz = 1.0 / (2 * np.pi)
    cols: dict[str, Any] = {}
    for k in range(opts["modes"]):
        cols[f"f{k + 1}_hz"] = cmp.coupled[k] * hz
        cols[f"f{k + 1}_exact_hz"] = cmp.coupled_exact[k] * hz
        cols[f"f{k + 1}_clamped_hz"] = cmp.clamped_exact[k] * hz
    u = problem.units
    cols[f"total_inertia_{unit_suffix(u.inertia)}"] = to_display(
        problem.structure.total_inertia, u.inertia)
    return JobResult("ok", cols)


def job_mintime(problem: Problem, opts: dict) -> JobResult:
    """``slewopt mintime``: the certified minimum-time slew (status ``uncertified`` if not)."""
    m, u = problem.maneuver, problem.units
    modal = truncate(build_model(problem, opts["elements"]), opts["modes"])
    rate = opts["rate_limit"]
    rate = None if rate is None else rate / to_display(1.0, u.torque)
    res = solve_min_time(modal, m.start, m.angle, m.torque_limit,
                         transcription=TRANSCRIPTIONS[opts["transcription"]](),
                         mesh=opts["mesh"], rate_limit=rate)
    tf_shaped = TorqueShapedProfile(m.angle, m.torque_limit, problem.structure.total_inertia,
                                    m.alpha).tf
    freqs = modal.frequencies_hz
    cols = {
        "tf_s": res.tf, "tf_rigid_s": res.tf_rigid,
        "tf_excess_pct": 100 * (res.tf / res.tf_rigid - 1), "tf_torque_shaped_s": tf_shaped,
        "n_switches": len(res.switch_times), "terminal_error": res.terminal_error,
        "certified": bool(res.certified),
        "f1_hz": float(freqs[0]) if len(freqs) else math.nan,
    }
    reason = "; ".join(res.reasons)
    return JobResult("ok" if res.certified else "uncertified", cols, reason)


def job_compare(problem: Problem, opts: dict) -> JobResult:
    """``slewopt compare``: one row per profile (bang-bang, shaped, shapers, minimum time)."""
    modal = truncate(build_model(problem, opts["elements"]), opts["modes"])
    profiles = standard_profiles(problem, modal, alpha=opts["alpha"])
    note = ""
    if opts["mintime_modes"] >= 0:
        k = min(opts["mintime_modes"], opts["modes"])
        m = problem.maneuver
        opt = solve_min_time(truncate(modal.model, k), m.start, m.angle, m.torque_limit)
        if opt.certified:
            profiles.append(dataclasses.replace(opt.profile(), name=f"minimum-time ({k} modes)"))
        else:
            note = f"minimum-time ({k} modes) not certified, left out: {'; '.join(opt.reasons)}"
    cmp = compare_profiles(modal, profiles, reference_tf=profiles[0].tf)
    u = problem.units
    t, e, ang = unit_suffix(u.torque), unit_suffix(u.torque), unit_suffix(u.angle)
    has_moment = "root_moment" in modal.output_names
    cols: dict[str, list] = {k: [] for k in (
        "profile", "tf_s", "time_penalty", f"residual_energy_{e}", f"peak_root_moment_{t}",
        f"peak_tip_deflection_{unit_suffix(u.length)}", f"peak_torque_{t}", f"angle_error_{ang}",
        "band_lo", "band_hi")}
    for mt in cmp.metrics:
        lo, hi = mt.robustness.band
        row = [mt.name, mt.tf, mt.time_penalty, to_display(mt.residual_energy, u.torque),
               to_display(mt.peak_root_moment, u.torque) if has_moment else math.nan,
               to_display(mt.peak_tip_deflection, u.length) if has_moment else math.nan,
               to_display(mt.peak_torque, u.torque), to_display(mt.angle_error, u.angle),
               float(lo), float(hi)]
        for key, value in zip(cols, row, strict=True):
            cols[key].append(value)
    return JobResult("ok", cols, note, rows=len(cmp.metrics))


def _gains(opts: dict, law: str, problem: Problem) -> tuple[float, float, float]:
    g = PAPER_GAINS[law] if opts["gains"] is None else opts["gains"]
    k = 1.0 / to_display(1.0, problem.units.torque)
    return g[0] * k, g[1] * k, g[2]


def _with_damping(problem: Problem, damping: float | None) -> Problem:
    if damping is None:
        return problem
    return dataclasses.replace(problem, structure=dataclasses.replace(
        problem.structure, damping_ratio=damping))


def job_simulate(problem: Problem, opts: dict) -> JobResult:
    """``slewopt simulate``: one closed-loop run and its metrics (and the sampled loop's
    spectral radius of a realistic linear run)."""
    law = opts["law"]
    problem = _with_damping(plant_problem(problem, ideal=opts["ideal"]), opts["damping"])
    u = problem.units
    g = _gains(opts, law, problem)
    gains = Gains(*g, allow_unstable=opts["allow_unstable"])
    u_max = None if opts["umax"] is None else opts["umax"] / to_display(1.0, u.torque)
    common = dict(ideal=opts["ideal"], alpha=opts["alpha"], u_max=u_max, seed=opts["seed"],
                  duration=opts["duration"], band_fraction=opts["band"])
    if opts["plant"] == "nonlinear":
        from slewopt.loop.nonlinear import run_problem_nonlinear

        result = run_problem_nonlinear(problem, law, gains, n_elements=opts["elements"],
                                       n_flexible=opts["modes"], hot=True, **common)
        modal = result.modal
    else:
        modal = truncate(build_model(problem, opts["elements"]), opts["modes"])
        result = run_problem(problem, modal, law, gains, **common)
    met = result.metrics.member(0)
    r = readout(problem)  # the conversions of `slewopt simulate`, to the last bit
    ang, t = unit_suffix(r.position), unit_suffix(u.torque)
    cols = {
        f"overshoot_{ang}": float(r.pos(met["overshoot"])),
        "settling_time_s": met["settling_time"],
        f"residual_angle_{ang}": float(r.pos(met["residual_angle"])),
        f"peak_torque_{t}": to_display(met["peak_torque"], u.torque),
        "saturation_time_s": met["saturation_time"],
        f"residual_energy_{unit_suffix(r.energy)}": float(r.en(met["residual_energy"])),
        f"peak_root_moment_{t}": to_display(met["peak_root_moment"], u.torque),
    }
    if not opts["ideal"] and opts["plant"] == "linear":
        cfg = result.config
        stab = sampled_loop_stability(modal, gains.as_array(), cfg.sample_rate, cfg.sensors.rate)
        cols["spectral_radius"] = stab.spectral_radius
    return JobResult("ok", cols)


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


def job_validate(problem: Problem, opts: dict, draws: tuple[int, int, int]) -> JobResult:
    """``slewopt tune --gains``'s validation for draws ``start <= i < stop`` of ``seed``: one
    batched realistic run, one plant and one noise stream per draw; one row per draw."""
    start, stop, seed = draws
    law = opts["law"]
    problem = _with_damping(plant_problem(problem), opts["damping"])
    u = problem.units
    gains = Gains(*_gains(opts, law, problem)).as_array()
    k_ang = 1.0 / to_display(1.0, u.angle)
    t = problem.tuning

    def pick(value: float | None, default: float | None, scale: float = 1.0) -> float | None:
        return default if value is None else value * scale

    cons = Constraints(max_overshoot=pick(opts["max_overshoot"], t.max_overshoot, k_ang),
                       max_settling=pick(opts["max_settling"], t.max_settling),
                       max_saturation=pick(opts["max_saturation"], t.max_saturation))
    index = range(start, stop)
    factors = draw_factors(problem, seed, index)
    seeds = tuple(noise_seed(seed, i) for i in index)
    config = dataclasses.replace(loop_config(problem, duration=opts["duration"]),
                                 member_seeds=seeds)
    ne, nf = opts["elements"], opts["modes"]
    nominal = truncate(build_model(problem, ne), nf)
    u_ref = None if opts["umax"] is None else opts["umax"] / to_display(1.0, u.torque)
    ref = make_reference(problem, nominal, law, config, alpha=opts["alpha"], u_max=u_ref)
    m = problem.maneuver
    plants, x0 = [], []
    for f in factors:
        p = perturbed_problem(problem, f)
        modal = truncate(build_model(p, ne), nf)
        plants.append(FrictionPlant(modal, p.experiment.friction_coulomb,
                                    p.experiment.friction_viscous))
        x0.append(modal.rest_state(m.start))
    hist = simulate_loop(plants, ref, gains, np.array(x0), config, store_outputs=False)
    met = slew_metrics(hist, nominal, m.start, m.final, u_max=config.u_max)
    energy = np.array([pl.modal.vibration_energy(x)
                       for pl, x in zip(plants, hist.x_final, strict=True)])
    si = {"overshoot": met.overshoot, "settling_time": met.settling_time,
          "residual_angle": np.abs(met.residual_angle), "peak_torque": met.peak_torque,
          "saturation_time": met.saturation_time, "residual_energy": energy,
          "peak_root_moment": met.peak_root_moment}
    ang, tq = unit_suffix(u.angle), unit_suffix(u.torque)
    ka, kt = to_display(1.0, u.angle), to_display(1.0, u.torque)
    scale = {"overshoot": (f"overshoot_{ang}", ka), "settling_time": ("settling_time_s", 1.0),
             "residual_angle": (f"abs_residual_angle_{ang}", ka),
             "peak_torque": (f"peak_torque_{tq}", kt),
             "saturation_time": ("saturation_time_s", 1.0),
             "residual_energy": (f"residual_energy_{tq}", kt),
             "peak_root_moment": (f"peak_root_moment_{tq}", kt)}
    cols: dict[str, Any] = {"draw": np.arange(start, stop), "noise_seed": np.array(
        seeds, dtype=np.uint64)}
    for i, name in enumerate(FACTOR_NAMES):
        cols[f"factor_{name}"] = factors[:, i]
    for key, values in si.items():
        col, k = scale[key]
        cols[col] = np.asarray(values, float) * k
    viol = cons.violations({**si, "stability_margin": np.ones(len(index))})
    ok = np.ones(len(index), bool)
    for key, v in viol.items():
        cols[f"meets_{key}"] = v <= 0
        ok &= v <= 0
    cols["meets_all"] = ok
    return JobResult("ok", cols, rows=len(index))


JOBS = ("modes", "mintime", "compare", "simulate", "validate")
