"""Every reference flown in the realistic loop: the closed-loop comparison (issue #19).

Each reference (a rigid :class:`~slewopt.references.profile.Profile` for law II, and for law
exact the profile whose design-model response is Eq 20's reference) is flown with its gains on
the nominal plant (one run with the problem's noise seed, as ``slewopt simulate`` flies it) and
on the *same* fresh plant draws of ``[uncertainty]`` (:func:`~slewopt.design.validate.draw_plants`,
built once; member ``k`` sees the same disturbance and gauge noise whatever the reference), so
the rows differ by the reference and the gains alone. The statistics over the draws are sample
95th percentiles with distribution-free order-statistic intervals
(:func:`~slewopt.sweep.stats.quantile_interval`) and the fraction of draws meeting the
constraints with its Wilson interval.

:func:`tune_for_fleet` gives a reference its own gains: the fleet search of ``slewopt tune
--fleet`` (:func:`~slewopt.design.search.tune_gains` on a :class:`~slewopt.design.fleet.Fleet`),
the same fleet (draws and noise seeds) for every reference. :func:`pick_winner` names the
reference that settles the fleet fastest among those meeting the constraints.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from slewopt.design.fleet import Fleet, chance_met
from slewopt.design.search import GainBox, SearchResult, TuningCase, tune_gains
from slewopt.design.space import Constraints
from slewopt.design.sweeps import mu_max, mu_times, tracking_deltas
from slewopt.design.validate import DrawnPlants, Validation, fly_validation
from slewopt.loop.experiment import ClosedLoopRun, loop_config, make_reference, run_problem
from slewopt.loop.laws import Gains
from slewopt.loop.plant import FrictionPlant
from slewopt.model.modal import ModalModel
from slewopt.problem.readout import readout
from slewopt.problem.spec import Problem
from slewopt.problem.units import to_display
from slewopt.references.profile import Profile
from slewopt.sweep.stats import QuantileEstimate

__all__ = ["REPORTED", "ROW_METRICS", "LoopRow", "ReferenceCase", "Winner", "constraint_dict",
           "fly_references", "max_mu", "pick_winner", "report_units", "row_arrays", "row_dict",
           "row_met", "run_pool", "standard_cases", "tune_for_fleet", "tune_references",
           "winner_dict"]

ROW_METRICS = ("settling_time", "overshoot", "peak_root_moment", "residual_energy",
               "saturation_time", "peak_torque", "residual_angle")
"""The metrics every row carries, nominal and per draw (SI)."""

REPORTED = ("settling_time", "overshoot", "peak_root_moment", "residual_energy",
            "saturation_time")
"""The metrics a row reports (nominal and p95 with its interval)."""


@dataclass(frozen=True)
class ReferenceCase:
    """One reference of the comparison.

    Attributes
    ----------
    name : str
        Its name in the table.
    profile : Profile
        The rigid reference (law II; its time ``tf`` is the reference time).
    flexible : Profile or None
        Law exact: the profile whose open-loop response on the design model is Eq 20's
        reference (designed with that model's rigid inertia); ``None``: ``profile``.
    """

    name: str
    profile: Profile
    flexible: Profile | None = None


@dataclass(frozen=True)
class LoopRow:
    """A reference flown with its gains: nominal run, fresh draws, Eq 22's bound.

    Attributes
    ----------
    name : str
        The reference.
    tf : float
        Its reference time [s].
    gains : ndarray, shape (3,)
        ``[g1, g2, g3]`` flown (SI).
    nominal : dict of str to float
        Every metric of :data:`ROW_METRICS` on the nominal plant (SI).
    run : ClosedLoopRun
        The nominal run (histories).
    validation : Validation
        The fresh draws (every metric per draw, the constraints met).
    mu_max : float
        Largest mu(t) of Eq 22 along the rigid reference with these gains [rad/s] (``inf``
        for ``g2 = 0``).
    search : SearchResult or None
        The fleet search that gave the gains (``None``: given gains).
    """

    name: str
    tf: float
    gains: np.ndarray
    nominal: dict[str, float]
    run: ClosedLoopRun
    validation: Validation
    mu_max: float
    search: SearchResult | None = None

    def p95(self, name: str, level: float = 0.95) -> QuantileEstimate:
        """The 95th percentile of metric ``name`` over the draws with its interval."""
        return self.validation.quantile(name, 0.95, level)

    @property
    def meets(self) -> np.ndarray | None:
        """Per draw, whether every constraint holds (``None`` without constraints)."""
        return self.validation.meets.get("all")


def max_mu(model: ModalModel, profile: Profile, gains: np.ndarray, beam_inertia: float
           ) -> float:
    """max mu(t) of Eq 22 along ``profile`` with ``gains`` on ``model`` (the paper's model, as
    Fig 7 and ``tune --max-mu``): the model's open-loop response minus the rigid reference, on
    ``[0, tf]`` sampled at 1 kHz."""
    d = tracking_deltas(model, profile, beam_inertia, mu_times(profile.tf))
    return float(mu_max(d, np.asarray(gains, float))[0])


_SHARED: dict = {}
"""What the pool's workers read (set before the pool forks, so nothing is pickled to them)."""


def _draws_task(i: int) -> Validation:
    s = _SHARED
    case = s["cases"][i]
    ref = make_reference(s["problem"], s["drawn"].nominal, s["law"], s["config"],
                         profile=case.profile, flexible=case.flexible)
    return fly_validation(s["problem"], s["drawn"], ref, s["gains"][i], s["config"],
                          s["constraints"])


def _tune_task(i: int) -> SearchResult:
    s = _SHARED
    return tune_for_fleet(s["problem"], s["nominal"], s["fleet"], s["cases"][i], s["box"],
                          s["constraints"], law=s["law"], seed=s["seed"],
                          duration=s["duration"], popsize=s["popsize"],
                          generations=s["generations"], objective=s["objective"])


def run_pool(task: Callable[[int], object], n: int, shared: dict, workers: int,
             done: Callable[[int, object], None], between: Callable[[], None] | None = None
             ) -> list:
    """``[task(i) for i in range(n)]`` with ``shared`` readable by the tasks, on ``workers``
    forked processes (one BLAS thread each) or in this one; ``done(i, result)`` as each ends,
    ``between()`` run here while the workers work. The results do not depend on ``workers``."""
    _SHARED.clear()
    _SHARED.update(shared)
    out: list = [None] * n
    try:
        if workers <= 1 or n <= 1:
            if between is not None:
                between()
            for i in range(n):
                out[i] = task(i)
                done(i, out[i])
            return out
        import multiprocessing
        import os
        from concurrent.futures import ProcessPoolExecutor, as_completed

        env = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
        old = {k: os.environ.get(k) for k in env}
        os.environ.update(env)
        try:
            with ProcessPoolExecutor(max_workers=min(workers, n),
                                     mp_context=multiprocessing.get_context("fork")) as pool:
                futures = {pool.submit(task, i): i for i in range(n)}
                if between is not None:
                    between()
                for f in as_completed(futures):
                    i = futures[f]
                    out[i] = f.result()
                    done(i, out[i])
        finally:
            for k, v in old.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        return out
    finally:
        _SHARED.clear()


def fly_references(problem: Problem, nominal: ModalModel, drawn: DrawnPlants,
                   cases: Sequence[ReferenceCase], gains: Sequence[np.ndarray], *,
                   law: str = "II", seed: int = 0, duration: float | None = None,
                   constraints: Constraints | None = None, mu_model: ModalModel | None = None,
                   searches: Sequence[SearchResult | None] | None = None, workers: int = 1,
                   progress: Callable[[str], None] | None = None,
                   step: Callable[[], None] | None = None) -> list[LoopRow]:
    """Fly every case with its gains on the nominal plant and on ``drawn``'s plants.

    Parameters
    ----------
    problem : Problem
        The closed-loop plant's problem (the realistic one: hardware damping).
    nominal : ModalModel
        The nominal plant's model (``slewopt simulate``'s run with the same modes, elements
        and seed is the nominal row).
    drawn : DrawnPlants
        The fresh draws, shared by every case (each case's draws are one batch: the
        torque-shaped row's equal ``validate``'s with the same draws and seed).
    cases : sequence of ReferenceCase
        The references.
    gains : sequence of ndarray
        ``[g1, g2, g3]`` (SI) per case, inside the stable region.
    law : str
        ``"II"`` or ``"exact"``.
    seed : int
        Noise seed of the nominal run and of the draws (as ``validate``).
    duration : float, optional
        Length of every run [s] (default: ``experiment.duration``).
    constraints : Constraints, optional
        Bounds checked per draw (overshoot, settling, saturation).
    mu_model : ModalModel, optional
        The model of Eq 22's mu (default: ``nominal``).
    searches : sequence, optional
        The fleet search behind each case's gains.
    workers : int
        Processes flying the draws (one reference each at a time; same numbers for any).
    progress, step : callable, optional
        A line per reference; a tick after each.
    """
    if law not in ("II", "exact"):
        raise ValueError(f"law = {law!r}: the comparison flies references, law II or exact")
    if len(gains) != len(cases):
        raise ValueError(f"{len(gains)} gain rows for {len(cases)} references")
    say = progress or (lambda _m: None)
    config = loop_config(problem, seed=seed, duration=duration)
    jb = problem.beam_inertia
    model = mu_model or nominal
    gains = [np.asarray(g, float) for g in gains]
    runs: list = [None] * len(cases)
    mus: list = [None] * len(cases)

    def nominal_runs() -> None:
        for i, (case, g) in enumerate(zip(cases, gains, strict=True)):
            runs[i] = run_problem(problem, nominal, law, Gains(*g, allow_unstable=True),
                                  seed=seed, duration=duration, profile=case.profile,
                                  flexible=case.flexible)
            mus[i] = max_mu(model, case.profile, g, jb) if g[1] > 0 else math.inf

    def done(i: int, _val) -> None:
        say(f"{cases[i].name}: {drawn.draws} plant draws flown")
        if step is not None:
            step()

    shared = {"problem": problem, "drawn": drawn, "law": law, "config": config,
              "cases": list(cases), "gains": gains, "constraints": constraints}
    vals = run_pool(_draws_task, len(cases), shared, workers, done, between=nominal_runs)
    rows = []
    for i, case in enumerate(cases):
        met = runs[i].metrics.member(0)
        rows.append(LoopRow(case.name, float(case.profile.tf), gains[i],
                            {k: met[k] for k in ROW_METRICS}, runs[i], vals[i], mus[i],
                            None if searches is None else searches[i]))
    return rows


def tune_references(problem: Problem, nominal: ModalModel, fleet: Fleet,
                    cases: Sequence[ReferenceCase], box: GainBox, constraints: Constraints, *,
                    law: str = "II", seed: int = 0, duration: float | None = None,
                    popsize: int = 4, generations: int = 8, objective: str = "settling_time",
                    workers: int = 1, progress: Callable[[str], None] | None = None,
                    step: Callable[[], None] | None = None) -> list[SearchResult]:
    """:func:`tune_for_fleet` for every case on the same fleet (draws and noise seeds), on
    ``workers`` processes (same numbers for any)."""
    say = progress or (lambda _m: None)

    def done(i: int, res) -> None:
        say(f"{cases[i].name}: gains tuned on {fleet.size} fleet draws "
            f"({res.evaluations} candidates)")
        if step is not None:
            step()

    shared = {"problem": problem, "nominal": nominal, "fleet": fleet, "cases": list(cases),
              "box": box, "constraints": constraints, "law": law, "seed": seed,
              "duration": duration, "popsize": popsize, "generations": generations,
              "objective": objective}
    return run_pool(_tune_task, len(cases), shared, workers, done)


def tune_for_fleet(problem: Problem, nominal: ModalModel, fleet: Fleet, case: ReferenceCase,
                   box: GainBox, constraints: Constraints, *, law: str = "II", seed: int = 0,
                   duration: float | None = None, popsize: int = 4, generations: int = 8,
                   objective: str = "settling_time",
                   progress: Callable[[str], None] | None = None) -> SearchResult:
    """Gains of ``case`` searched over ``fleet`` as ``slewopt tune --fleet`` searches them
    (the fleet's quantile of ``objective``, chance constraints at its level, every
    candidate also flown on the nominal plant), the reference fixed."""
    config = loop_config(problem, seed=seed, duration=duration)
    e = problem.experiment
    plant = FrictionPlant(nominal, e.friction_coulomb, e.friction_viscous)
    ref = make_reference(problem, nominal, law, config, profile=case.profile,
                         flexible=case.flexible)
    m = problem.maneuver
    tc = TuningCase(plant, config, ref, nominal.rest_state(m.start), m.start, m.final,
                    fleet=fleet)
    return tune_gains(tc, box, objective=objective, constraints=constraints, seed=seed,
                      popsize=popsize, maxiter=generations, progress=progress)


@dataclass(frozen=True)
class Winner:
    """The reference that settles the draws fastest among those meeting the constraints.

    Attributes
    ----------
    name : str
        The winner (``None`` when no row settles).
    runner_up : str or None
        The next best of the same pool.
    margin : float
        Runner-up's p95 settling time minus the winner's [s] (``inf`` if the runner-up's
        never settles; ``nan`` without a runner-up).
    relative : float
        ``margin`` over the runner-up's p95 settling time.
    separated : bool
        The 95 % intervals do not overlap: the winner's upper end below the runner-up's lower.
    feasible : bool
        The winner meets the constraints (in at least the chance level of the draws); False
        when no row does and the fastest row is named instead.
    """

    name: str | None
    runner_up: str | None
    margin: float
    relative: float
    separated: bool
    feasible: bool

    def sentence(self) -> str:
        """The verdict in words."""
        if self.name is None:
            return "no reference settles in 95 % of the draws within the run"
        pool = "" if self.feasible else " (none meets the constraints: the fastest named)"
        if self.runner_up is None:
            return f"winner: {self.name}, the only candidate{pool}"
        sep = ("the 95 % intervals separate" if self.separated
               else "the 95 % intervals overlap: not a clear win")
        margin = ("the runner-up never settles in 95 % of the draws"
                  if not math.isfinite(self.margin)
                  else f"{self.margin:.2f} s ({100 * self.relative:.0f} %)")
        return (f"winner: {self.name}, p95 settling {margin} ahead of {self.runner_up}; "
                f"{sep}{pool}")


def pick_winner(names: Sequence[str], p95: Sequence[float], lo: Sequence[float],
                hi: Sequence[float], feasible: Sequence[bool]) -> Winner:
    """The row with the smallest p95 settling time among the feasible ones (all rows when none
    is), its margin over the next and whether their intervals separate.

    Ties go to the first row. A p95 of ``inf`` (settles in fewer than 95 % of the draws)
    never wins.
    """
    p95 = np.asarray(p95, float)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    ok = np.asarray(feasible, bool)
    if not (len(names) == p95.size == lo.size == hi.size == ok.size):
        raise ValueError("names, p95, lo, hi and feasible must have one entry per row")
    any_ok = bool(np.any(ok & np.isfinite(p95)))
    pool = np.flatnonzero(ok if any_ok else np.ones(ok.size, bool))
    pool = pool[np.argsort(p95[pool], kind="stable")]
    if pool.size == 0 or not math.isfinite(p95[pool[0]]):
        return Winner(None, None, math.nan, math.nan, False, False)
    w = int(pool[0])
    if pool.size == 1:
        return Winner(names[w], None, math.nan, math.nan, False, any_ok)
    r = int(pool[1])
    margin = float(p95[r] - p95[w])
    rel = margin / p95[r] if math.isfinite(p95[r]) and p95[r] > 0 else (
        math.inf if margin > 0 else 0.0)
    return Winner(names[w], names[r], margin, float(rel), bool(hi[w] < lo[r]), any_ok)


def standard_cases(problem: Problem, design: ModalModel, *, mintime_modes: int = 2,
                   elements: int = 12) -> tuple[list[ReferenceCase], list[str]]:
    """The eight references of the closed-loop comparison (torque-shaped, bang-bang, versine,
    zv, zvd, zvdd, ei, mintime) built below the front door, as ``slewopt.reference`` builds
    them: the shaped families with the design inertia (rigid) and ``design``'s rigid inertia
    (flexible), the shapers on ``design``'s first flexible mode, the certified minimum-time
    slew of rigid + ``mintime_modes`` finite-element modes of the structure (left out, with
    a note, if it is not certified). For the paper's report, which sits below the jobs."""
    from slewopt.model import modal_model
    from slewopt.ocp.result import MinTimeProfile
    from slewopt.ocp.solve import solve_min_time
    from slewopt.references.shapers import ShapedProfile, ei, zv, zvd, zvdd
    from slewopt.references.torque_shaped import BangBangProfile, TorqueShapedProfile
    from slewopt.references.versine import VersineProfile

    m = problem.maneuver
    jd, jm, u = problem.design_inertia, float(design.model.rigid_inertia), m.torque_limit
    cases = [ReferenceCase("torque-shaped",
                           TorqueShapedProfile(m.angle, u, jd, m.alpha, m.start),
                           TorqueShapedProfile(m.angle, u, jm, m.alpha, m.start)),
             ReferenceCase("bang-bang", BangBangProfile(m.angle, u, jd, m.start),
                           BangBangProfile(m.angle, u, jm, m.start)),
             ReferenceCase("versine", VersineProfile(m.angle, u, jd, m.alpha, m.start),
                           VersineProfile(m.angle, u, jm, m.alpha, m.start))]
    notes: list[str] = []
    if design.n_modes >= 2:
        w1, z1 = float(design.omega[1]), float(design.zeta[1])
        for name, make in (("zv", zv), ("zvd", zvd), ("zvdd", zvdd), ("ei", ei)):
            s = make(w1, z1)
            cases.append(ReferenceCase(
                name, ShapedProfile(BangBangProfile(m.angle, u, jd, m.start), s),
                ShapedProfile(BangBangProfile(m.angle, u, jm, m.start), s)))
    if mintime_modes >= 1:
        small = modal_model(problem, mintime_modes, "fe", elements)
        opt = solve_min_time(small, m.start, m.angle, u)
        if opt.certified:
            p = opt.profile()
            p = MinTimeProfile(p.bang, p.inertia, m.start,
                               name=f"minimum-time ({mintime_modes} modes)")
            cases.append(ReferenceCase("mintime" if mintime_modes == 2
                                       else f"mintime:modes={mintime_modes}", p, p))
        else:
            notes.append(f"mintime left out: not certified ({'; '.join(opt.reasons)})")
    return cases, notes


def constraint_dict(c: Constraints, problem: Problem) -> dict[str, float]:
    """The bounds checked per draw, in the problem's display units (keys name the unit)."""
    r = readout(problem)
    out = {}
    if c.max_overshoot is not None:
        out[f"overshoot [{r.position}]"] = float(r.pos(c.max_overshoot))
    if c.max_settling is not None:
        out["settling [s]"] = c.max_settling
    if c.max_saturation is not None:
        out["saturation [s]"] = c.max_saturation
    return out


def row_met(row: LoopRow, c: Constraints) -> bool:
    """Each constraint holds in at least 95 % of the draws (the chance constraints of the
    fleet search, :func:`~slewopt.design.fleet.chance_met`)."""
    v = row.validation.metrics
    checks = [(v["overshoot"], c.max_overshoot), (v["settling_time"], c.max_settling),
              (v["saturation_time"], c.max_saturation)]
    return all(bool(chance_met(x, b, 0.95)) for x, b in checks if b is not None)


def row_dict(row: LoopRow, problem: Problem, c: Constraints) -> dict:
    """A row in the problem's display units, as ``compare --closed-loop --json`` prints it:
    name, reference time, gains, the nominal metrics, the p95 of each over the draws with its
    95 % interval (``value``, ``low``, ``high``; ``None`` for infinite), max mu, the fraction
    of draws meeting every constraint with its Wilson interval, and whether each constraint
    holds in >= 95 % of the draws."""
    r = readout(problem)
    u = problem.units
    def scale(name):
        if name == "overshoot":
            return lambda x: float(r.pos(x))
        if name == "peak_root_moment":
            return lambda x: to_display(x, u.torque)
        if name == "residual_energy":
            return lambda x: float(r.en(x))
        return float

    def key(name):
        return f"{name}_s" if name in ("settling_time", "saturation_time") else name

    nom = {key(n): scale(n)(row.nominal[n]) for n in REPORTED}
    p95 = {}
    for n in REPORTED:
        e = row.p95(n)
        f = scale(n)
        p95[key(n)] = {"value": f(e.value), "low": f(e.lo), "high": f(e.hi)}
    iv = row.validation.meeting_intervals(0.95).get("all")
    return {"name": row.name, "tf": row.tf,
            "gains": [to_display(row.gains[0], u.torque), to_display(row.gains[1], u.torque),
                      float(row.gains[2])],
            "nominal": nom, "p95": p95, "mu_max": float(r.pos(row.mu_max)),
            "fraction_meeting": None if iv is None else
            {"fraction": iv[0], "low": iv[1], "high": iv[2]},
            "constraints_met": row_met(row, c),
            "tuned": row.search is not None}


def winner_dict(rows: list[dict]) -> dict:
    """:func:`pick_winner` of rows made by :func:`row_dict` (p95 settling times), as a dict
    with its sentence."""
    def val(x):
        return math.inf if x is None else x

    s = [r["p95"]["settling_time_s"] for r in rows]
    w: Winner = pick_winner([r["name"] for r in rows], [val(e["value"]) for e in s],
                            [val(e["low"]) for e in s], [val(e["high"]) for e in s],
                            [r["constraints_met"] for r in rows])
    return {"name": w.name, "runner_up": w.runner_up, "margin_s": w.margin,
            "relative_margin": w.relative, "intervals_separate": w.separated,
            "meets_constraints": w.feasible, "sentence": w.sentence()}


def row_arrays(rows: list[LoopRow], prefix: str = "") -> dict[str, np.ndarray]:
    """Every metric per row and draw (SI, shape (rows, draws)), the gains, reference times and
    the nominal histories (``t``, ``theta``, ``torque``), names prefixed by ``prefix``."""
    out = {f"{prefix}{n}": np.array([x.validation.metrics[n] for x in rows])
           for n in rows[0].validation.metrics}
    out[f"{prefix}gains"] = np.array([x.gains for x in rows])
    out[f"{prefix}t"] = rows[0].run.history.t
    for name in ("theta", "torque"):
        out[f"{prefix}{name}"] = np.array([getattr(x.run.history, name)[0] for x in rows])
    out[f"{prefix}tf"] = np.array([x.tf for x in rows])
    return out


def report_units(problem: Problem) -> dict[str, str]:
    """The display unit of every dimensional entry of :func:`row_dict`'s rows."""
    r = readout(problem)
    u = problem.units
    return {"tf": "s", "overshoot": r.position, "peak_root_moment": u.torque,
            "torque": u.torque, "residual_energy": r.energy, "mu_max": r.rate,
            "gains": f"{u.torque}/rad, {u.torque}*s/rad, -" if r.rotation
            else f"{u.torque}/m, {u.torque}*s/m, -"}
