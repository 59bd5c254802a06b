"""Gain search inside the Lyapunov-stable region, every candidate flown in batched simulation.

The design space is a box of gains strictly inside the stable region of Eq 11
(``g1 >= 0, g2 >= 0, g3 > -4``, kept ``margin`` away from the open edge), so no evaluation ever
leaves it. Candidates are evaluated a population at a time with
:func:`~slewopt.loop.simulate.simulate_loop`; constraints (overshoot, settling, saturation, the
sampled loop's spectral radius, the tracking bound mu of Eq 22) enter as penalties during the
search and are reported exactly for the winner. The search is scipy's differential evolution,
deterministic for a seed.

For law II the torque shape of the reference, ``alpha`` and ``u_max`` of Eqs 12-16, can be
searched with the gains (:class:`ShapeFamily`): each candidate then flies its own reference. A
candidate can also be flown on a few perturbed plants at once (``TuningCase.robust_plants``):
the worst case over them is a robustness metric, an objective and (``Constraints.worst_case``)
what the constraints are checked on. Or on a fleet of ``K`` plant draws
(``TuningCase.fleet``, :mod:`slewopt.design.fleet`): the objective is then its sample quantile
over the draws (``fleet_*`` metrics) and the constraints (``Constraints.fleet``) chance
constraints, with common random numbers across candidates and generations.

:class:`GainBox` and :class:`Constraints` live in :mod:`slewopt.design.space` (importable from
here too).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

from slewopt.design.fleet import FLEET_METRICS, Fleet, fly_fleet, sample_quantile
from slewopt.design.sampled import sampled_loop_stability
from slewopt.design.space import Constraints, GainBox
from slewopt.design.sweeps import MU_RATE, mu_max, mu_times, tracking_deltas
from slewopt.loop.laws import Reference, ReferenceBatch
from slewopt.loop.metrics import slew_metrics
from slewopt.loop.plant import FrictionPlant
from slewopt.loop.simulate import LoopConfig, SimulationHistory, simulate_loop
from slewopt.model.modal import ModalModel
from slewopt.references.torque_shaped import TorqueShapedProfile
from slewopt.references.versine import VersineProfile

__all__ = [
    "ALL_AS_VALIDATED",
    "OBJECTIVES",
    "SHAPE_FAMILIES",
    "Constraints",
    "GainBox",
    "SearchResult",
    "ShapeFamily",
    "TuningCase",
    "evaluate",
    "evaluate_draws",
    "evaluate_fixed",
    "in_sample_fractions",
    "meeting_all",
    "mu_max",
    "objective_key",
    "tune_gains",
]


def _itae(h: SimulationHistory, target: float) -> np.ndarray:
    return np.trapezoid(h.t * np.abs(h.theta - target), h.t, axis=1)


def _ise(h: SimulationHistory, target: float) -> np.ndarray:
    return np.trapezoid((h.theta - target) ** 2, h.t, axis=1)


OBJECTIVES: dict[str, str] = {
    "settling_time": "settling time [s] (the run's length if it never settles)",
    "overshoot": "overshoot [rad]",
    "itae": "integral of t |theta - theta_f| [rad s^2]",
    "ise": "integral of (theta - theta_f)^2 [rad^2 s]",
    "residual_energy": "vibration energy at the end of the run [J]",
    "peak_root_moment": "largest |M0| [N m]",
    "peak_torque": "largest |u| [N m]",
    "saturation_time": "time at the torque limit [s]",
    "maneuver_time": "t_f of law II's torque-shaped reference (Eq 16) [s]",
    "mu_max": "largest mu(t) of Eq 22 along law II's reference [rad/s]",
    "robust_settling_time": "worst settling time over the nominal and robustness plants [s]",
    "robust_overshoot": "worst overshoot over the nominal and robustness plants [rad]",
}
_NEEDS_SHAPE = ("maneuver_time", "mu_max")
_NEEDS_ROBUST = ("robust_settling_time", "robust_overshoot")


SHAPE_FAMILIES = ("torque-shaped", "versine")
"""The reference families with a shape knob ``(alpha, u_max)`` a search can tune."""


@dataclass(frozen=True)
class ShapeFamily:
    """Law II's torque-shaped rigid references (Eqs 12-16) for one slew, any ``(alpha, u_max)``
    (or, with ``family="versine"``, the versine-blended bang-bangs of the same two knobs).

    Attributes
    ----------
    angle : float
        Slew [rad].
    inertia : float
        Design inertia the references are made with [SI].
    start : float
        Initial angle [rad].
    beam_inertia : float
        ``J_b`` of the rigid root quantity (0 for lumped systems).
    alpha, u_ref : float
        The nominal shape (used where the search keeps it fixed).
    mu_rate : float
        Sampling rate of mu(t) on ``[0, t_f]`` [Hz].
    model : ModalModel or None
        The flexible model whose open-loop response is ``()_r`` of Eq 22 (the paper's Eqs 5,
        as Fig 7 uses); ``None``: the plant the candidates are flown on.
    family : str
        ``"torque-shaped"`` (:class:`~slewopt.references.torque_shaped.TorqueShapedProfile`)
        or ``"versine"`` (:class:`~slewopt.references.versine.VersineProfile`).
    """

    angle: float
    inertia: float
    start: float = 0.0
    beam_inertia: float = 0.0
    alpha: float = 0.2
    u_ref: float = 1.0
    mu_rate: float = MU_RATE
    model: ModalModel | None = None
    family: str = "torque-shaped"

    def __post_init__(self) -> None:
        if self.family not in SHAPE_FAMILIES:
            raise ValueError(f"family = {self.family!r}: must be one of "
                             f"{', '.join(SHAPE_FAMILIES)}")
        mu_times(1.0, self.mu_rate)  # validates the rate
        if not (np.isfinite(self.beam_inertia) and self.beam_inertia >= 0):
            raise ValueError(f"beam_inertia = {self.beam_inertia!r}: must be >= 0")
        self.profile(self.alpha, self.u_ref)  # validates angle, inertia, alpha, u_ref

    def profile(self, alpha: float, u_ref: float) -> TorqueShapedProfile | VersineProfile:
        """The rigid profile of one shape."""
        make = TorqueShapedProfile if self.family == "torque-shaped" else VersineProfile
        return make(self.angle, float(u_ref), self.inertia, float(alpha), self.start)

    def references(self, shapes: np.ndarray) -> ReferenceBatch:
        """One reference per row ``[alpha, u_ref]``."""
        return ReferenceBatch(tuple(self.profile(a, u) for a, u in np.atleast_2d(shapes)),
                              self.beam_inertia)

    def deltas(self, modal: ModalModel, alpha: float, u_ref: float) -> np.ndarray:
        """``Delta = ()_r - ()_ref`` of Eq 21 on ``[0, t_f]`` sampled at ``mu_rate``: rows
        angle, rate, root quantity (:func:`~slewopt.design.sweeps.tracking_deltas`)."""
        prof = self.profile(alpha, u_ref)
        return tracking_deltas(self.model or modal, prof, self.beam_inertia,
                               mu_times(prof.tf, self.mu_rate))


@dataclass(frozen=True)
class TuningCase:
    """What a candidate is flown on.

    Attributes
    ----------
    plant : FrictionPlant
        The nominal plant.
    config : LoopConfig
        The loop (realistic or ideal).
    reference : Reference
        The reference flown when the shape is not searched.
    x0 : ndarray
        Initial modal state of the nominal plant.
    start, target : float
        The slew [rad].
    shape : ShapeFamily or None
        Law II's reference family (needed to search ``alpha``/``u_max`` and for mu of Eq 22).
    robust_plants : tuple of FrictionPlant
        Perturbed plants every candidate is also flown on (empty: nominal only).
    fleet : Fleet or None
        Plant draws every candidate is also flown on: ``fleet_<metric>`` is the sample
        ``fleet.quantile`` of each metric of :data:`~slewopt.design.fleet.FLEET_METRICS` over
        them, ``chance_<metric>`` its ``fleet.level`` quantile (for the chance constraints),
        ``fleet_stability_margin`` the least sampled-loop margin over the draws and the
        nominal plant.

    Every candidate is flown with the same noise realization (``common_noise``: common random
    numbers), so a candidate's metrics do not depend on its place in a batch.
    """

    plant: FrictionPlant
    config: LoopConfig
    reference: Reference | ReferenceBatch
    x0: np.ndarray
    start: float
    target: float
    shape: ShapeFamily | None = None
    robust_plants: tuple[FrictionPlant, ...] = ()
    fleet: Fleet | None = None

    def __post_init__(self) -> None:
        prof = getattr(self.reference, "profile", None)
        if self.shape is not None and prof is not None:
            if not (np.isclose(prof.alpha, self.shape.alpha, rtol=0, atol=1e-12)
                    and np.isclose(prof.u_max, self.shape.u_ref, rtol=1e-12)):
                raise ValueError(f"reference (alpha {prof.alpha!r}, u_max {prof.u_max!r}) is not "
                                 f"the shape's nominal one (alpha {self.shape.alpha!r}, u_ref "
                                 f"{self.shape.u_ref!r}): the reported t_f and mu would "
                                 "describe a reference never flown")

    def available(self) -> tuple[str, ...]:
        """The objectives this case can evaluate."""
        return tuple(k for k in OBJECTIVES
                     if not (k in _NEEDS_SHAPE and self.shape is None)
                     and not (k in _NEEDS_ROBUST and not self.robust_plants))


def _metrics(case: TuningCase, plants: list[FrictionPlant] | FrictionPlant, reference,
             gains: np.ndarray, x0: np.ndarray):
    # common random numbers: every candidate flies the same disturbance and gauge noise, so
    # candidates are compared on the design alone, whatever their row or batch
    config = dataclasses.replace(case.config, common_noise=True)
    h = simulate_loop(plants, reference, gains, x0, config, store_outputs=False)
    m = slew_metrics(h, case.plant.modal, case.start, case.target, u_max=case.config.u_max)
    settle = np.where(np.isfinite(m.settling_time), m.settling_time, case.config.duration)
    return h, m, settle


def objective_key(case: TuningCase, objective: str) -> str:
    """The metric a search on ``case`` minimizes for ``objective``: its fleet quantile
    (``fleet_<objective>``) when the case has a fleet and the objective depends on the plant,
    else the objective itself."""
    return f"fleet_{objective}" if case.fleet is not None and objective in FLEET_METRICS else (
        objective)


def evaluate(case: TuningCase, gains: np.ndarray,
             shapes: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Every metric and objective of a batch of gain rows (shape (n, 3)), each with its own
    reference shape ``[alpha, u_ref]`` if ``shapes`` is given (law II); with a fleet also the
    ``fleet_*`` and ``chance_*`` statistics over its draws."""
    return evaluate_draws(case, gains, shapes)[0]


def evaluate_draws(case: TuningCase, gains: np.ndarray, shapes: np.ndarray | None = None
                   ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """:func:`evaluate`, and every fleet metric per candidate and draw (shape (n, K), with
    ``stability_margin``; empty without a fleet)."""
    gains = np.atleast_2d(gains)
    n = gains.shape[0]
    if shapes is not None:
        if case.shape is None:
            raise ValueError("shapes given but the case has no ShapeFamily (law II only)")
        shapes = np.atleast_2d(shapes)
        reference = case.shape.references(shapes)
    else:
        reference = case.reference
    modal: ModalModel = case.plant.modal
    h, m, settle = _metrics(case, case.plant, reference, gains, case.x0)
    stab = np.array([sampled_loop_stability(modal, g, case.config.sample_rate,
                                            case.config.sensors.rate).margin for g in gains])
    out = {
        "overshoot": m.overshoot, "settling_time": settle, "residual_energy": m.residual_energy,
        "peak_root_moment": m.peak_root_moment, "peak_torque": m.peak_torque,
        "saturation_time": m.saturation_time, "itae": _itae(h, case.target),
        "ise": _ise(h, case.target), "residual_angle": m.residual_angle,
        "stability_margin": stab,
    }
    if case.shape is not None:
        sh = shapes if shapes is not None else np.tile([case.shape.alpha, case.shape.u_ref],
                                                       (n, 1))
        out["alpha"], out["u_ref"] = sh[:, 0].copy(), sh[:, 1].copy()
        out["maneuver_time"] = np.array([case.shape.profile(a, u).tf for a, u in sh])
        mu = np.empty(n)
        cache: dict[tuple[float, float], np.ndarray] = {}
        for i, (a, u) in enumerate(sh):
            key = (float(a), float(u))
            if key not in cache:
                cache[key] = case.shape.deltas(modal, a, u)
            mu[i] = mu_max(cache[key], gains[i])[0]
        out["mu_max"] = mu
    if case.robust_plants:
        k = len(case.robust_plants)
        plants = [p for _ in range(n) for p in case.robust_plants]
        x0 = np.array([p.modal.rest_state(case.start) for p in plants])
        g_rep = np.repeat(gains, k, axis=0)
        ref_rep = (ReferenceBatch(tuple(pr for pr in reference.profiles for _ in range(k)),
                                  reference.beam_inertia)
                   if isinstance(reference, ReferenceBatch) else reference)
        _, mr, settle_r = _metrics(case, plants, ref_rep, g_rep, x0)
        out["robust_settling_time"] = np.maximum(settle, settle_r.reshape(n, k).max(axis=1))
        out["robust_overshoot"] = np.maximum(m.overshoot, mr.overshoot.reshape(n, k).max(axis=1))
    per: dict[str, np.ndarray] = {}
    if case.fleet is not None:
        fl = case.fleet
        per = fly_fleet(fl, reference, gains, case.config, case.start, case.target)
        # a run that never settles counts as the run's length, as on the nominal plant
        per["settling_time"] = np.where(np.isfinite(per["settling_time"]),
                                        per["settling_time"], case.config.duration)
        per["stability_margin"] = fl.margins(gains)
        for name in FLEET_METRICS:
            out[f"fleet_{name}"] = sample_quantile(per[name], fl.quantile, axis=1)
        for name in ("overshoot", "settling_time", "saturation_time"):
            out[f"chance_{name}"] = sample_quantile(per[name], fl.level, axis=1)
        out["fleet_stability_margin"] = np.minimum(stab, per["stability_margin"].min(axis=1))
    return out, per


@dataclass(frozen=True)
class SearchResult:
    """The tuned gains and every point evaluated.

    Attributes
    ----------
    gains : ndarray, shape (3,)
        Winner ``[g1, g2, g3]`` (SI).
    objective : str
        What was minimized.
    value : float
        Its value at the winner.
    constraints_met : bool
        All active constraints hold at the winner.
    binding : tuple of str
        Constraints violated at the winner (for an infeasible set: the ones that bind at the
        least-violating design found).
    metrics : dict of str to float
        Every metric at the winner.
    evaluated : ndarray, shape (n_eval, 3)
        Every gain set flown, in order.
    evaluated_objective : ndarray
        The objective of each.
    evaluated_violation : ndarray
        The largest relative constraint violation of each (<= 0: feasible).
    evaluations : int
        Number of simulations.
    seconds : float
        Wall time.
    options : dict
        The search's settings.
    evaluated_metrics : dict of str to ndarray
        Every metric of every evaluated point (with ``alpha`` and ``u_ref`` for law II).
    shape : ndarray or None
        The winner's ``[alpha, u_ref]`` (law II), searched or as given.
    fleet_draws : dict of str to ndarray
        The winner's metrics on each draw of the search fleet (shape (K,); empty without
        one), with its ``stability_margin``.
    fleet_meeting : dict of str to float
        Per constraint (and ``"all"``), the fraction of the search fleet's draws the winner
        meets it on (in-sample; empty without a fleet or constraints).
    """

    gains: np.ndarray
    objective: str
    value: float
    constraints_met: bool
    binding: tuple[str, ...]
    metrics: dict[str, float]
    evaluated: np.ndarray
    evaluated_objective: np.ndarray
    evaluated_violation: np.ndarray
    evaluations: int
    seconds: float
    options: dict = field(default_factory=dict)
    evaluated_metrics: dict[str, np.ndarray] = field(default_factory=dict)
    shape: np.ndarray | None = None
    fleet_draws: dict[str, np.ndarray] = field(default_factory=dict)
    fleet_meeting: dict[str, float] = field(default_factory=dict)

    def table(self) -> tuple[list[str], np.ndarray]:
        """Every evaluated point as columns (for CSV): gains, shape, objective, violation,
        metrics (SI)."""
        names = ["g1", "g2", "g3"]
        cols = [self.evaluated[:, 0], self.evaluated[:, 1], self.evaluated[:, 2]]
        names += ["objective", "violation"]
        cols += [self.evaluated_objective, self.evaluated_violation]
        for k in sorted(self.evaluated_metrics):
            names.append(k)
            cols.append(np.asarray(self.evaluated_metrics[k], float))
        return names, np.column_stack(cols)

    def pareto(self, first: str = "settling_time", second: str = "residual_energy",
               *, feasible_only: bool = True) -> np.ndarray:
        """Indices of the evaluated points on the Pareto front of two metrics (both minimized),
        sorted by the first."""
        a = np.asarray(self.evaluated_metrics[first], float)
        b = np.asarray(self.evaluated_metrics[second], float)
        keep = np.flatnonzero(self.evaluated_violation <= 0) if feasible_only else (
            np.arange(a.size))
        order = keep[np.lexsort((b[keep], a[keep]))]
        front, best = [], np.inf
        for i in order:
            if b[i] < best:
                front.append(i)
                best = b[i]
        return np.array(front, dtype=int)


def tune_gains(case: TuningCase, box: GainBox, *, objective: str = "settling_time",
               constraints: Constraints | None = None, seed: int = 0, popsize: int = 16,
               maxiter: int = 30, penalty: float = 1e3,
               progress: Callable[[str], None] | None = None) -> SearchResult:
    """Minimize ``objective`` over ``box`` subject to ``constraints`` (differential evolution).

    The population (``popsize`` x number of free gains) is flown as one batch per generation.
    A final local polish is not done: the box's corners are part of the design space and the
    winner is the best candidate actually simulated. With a fleet (``case.fleet``) the
    objective is its sample quantile over the draws (:func:`objective_key`) and
    ``constraints`` should be chance constraints (``Constraints(fleet=True)``).
    """
    import time

    _check_objective(case, objective)
    if box.searches_shape and case.shape is None:
        raise ValueError("box searches alpha/u_ref but the case has no ShapeFamily (law II)")
    constraints = constraints or Constraints()
    key = objective_key(case, objective)
    say = progress or (lambda _m: None)
    log_g: list[np.ndarray] = []
    log_f: list[np.ndarray] = []
    log_v: list[np.ndarray] = []
    log_m: list[dict[str, np.ndarray]] = []
    t0 = time.perf_counter()

    def batch(zt: np.ndarray) -> np.ndarray:
        z = np.asarray(zt).T
        g = box.gains(z)
        if not np.all(box.contains(g)):  # never happens: DE keeps to its bounds
            raise RuntimeError("a candidate left the stable-region box")
        shapes = (box.shape(z, case.shape.alpha, case.shape.u_ref)
                  if box.searches_shape else None)
        met, per = evaluate_draws(case, g, shapes)
        viol = constraints.violations(met, per)
        if per:
            met["fleet_meeting_all"] = meeting_all(constraints, per)
        worst = np.max(np.column_stack(list(viol.values())), axis=1) if viol else (
            np.full(g.shape[0], -np.inf))
        f = met[key]
        log_m.append(met)
        log_g.append(g)
        log_f.append(f)
        log_v.append(worst)
        say(f"generation {len(log_g)}: {g.shape[0]} candidates, best {key} "
            f"{np.min(f):.4g}, feasible {int(np.sum(worst <= 0))}")
        return f + penalty * np.maximum(worst, 0.0) * (1.0 + np.abs(f))

    scipy.optimize.differential_evolution(
        batch, box.bounds, seed=seed, popsize=popsize, maxiter=maxiter, polish=False,
        vectorized=True, updating="deferred", tol=1e-8, init="sobol")
    G = np.vstack(log_g)
    F = np.concatenate(log_f)
    V = np.concatenate(log_v)
    feasible = V <= 0
    if np.any(feasible):
        i = int(np.flatnonzero(feasible)[np.argmin(F[feasible])])
    em = {k: np.concatenate([m[k] for m in log_m]) for k in log_m[0]}
    if not np.any(feasible) and "fleet_meeting_all" in em:
        # the closest design to chance constraints: the most draws meeting all, then the
        # least worst violation
        i = int(np.lexsort((V, -em["fleet_meeting_all"]))[0])
    elif not np.any(feasible):
        i = int(np.argmin(V))  # the closest design: least worst violation
    best = G[i]
    shape = (np.array([em["alpha"][i], em["u_ref"][i]]) if case.shape is not None else None)
    out, per = evaluate_draws(case, best[None, :], shape[None, :] if box.searches_shape else None)
    met = {k: float(v[0]) for k, v in out.items()}
    viol = constraints.violations({k: np.array([v]) for k, v in met.items()}, per)
    binding = tuple(k for k, v in viol.items() if v[0] > 0)
    return SearchResult(
        gains=best, objective=objective, value=met[key], constraints_met=not binding,
        binding=binding, metrics=met, evaluated=G, evaluated_objective=F,
        evaluated_violation=V, evaluations=G.shape[0] + 1,
        seconds=time.perf_counter() - t0,
        options={"seed": seed, "popsize": popsize, "maxiter": maxiter, "box": box.bounds,
                 **_fleet_options(case)},
        evaluated_metrics=em, shape=shape, fleet_draws={k: v[0] for k, v in per.items()},
        fleet_meeting=in_sample_fractions(constraints, {k: v[0] for k, v in per.items()}),
    )


def _fleet_options(case: TuningCase) -> dict:
    f = case.fleet
    return {} if f is None else {"fleet": f.size, "quantile": f.quantile, "chance": f.level}


def in_sample_fractions(constraints: Constraints, draws: dict[str, np.ndarray]
                        ) -> dict[str, float]:
    """Per constraint (and ``"all"`` at once), the fraction of a design's fleet draws that
    meet it; ``draws`` holds one value per draw of every fleet metric and
    ``stability_margin`` (empty: no fleet, no fractions)."""
    if not draws:
        return {}
    plain = dataclasses.replace(constraints, fleet=False, worst_case=False, max_mu=None)
    viol = plain.violations(draws)
    if not viol:
        return {}
    out = {k: float(np.mean(v <= 0)) for k, v in viol.items()}
    out["all"] = float(meeting_all(constraints, draws))
    if "sampled stability" in viol:
        # the fresh-draw validation flies the loop without its sampled-stability check: the
        # in-sample fraction on the same footing, to set beside it
        out[ALL_AS_VALIDATED] = float(meeting_all(
            dataclasses.replace(constraints, min_stability_margin=None), draws))
    return out


ALL_AS_VALIDATED = "all but sampled stability"
"""Key of :func:`in_sample_fractions`: all constraints at once except the sampled-loop
stability margin (which the fresh-draw validation does not check)."""


def meeting_all(constraints: Constraints, draws: dict[str, np.ndarray]) -> np.ndarray:
    """The fraction of the fleet draws (last axis of every array in ``draws``) on which all
    per-draw constraints hold at once (mu of Eq 22 is a property of the reference, not of a
    draw, and is left out); 1 when there is none."""
    plain = dataclasses.replace(constraints, fleet=False, worst_case=False, max_mu=None)
    viol = plain.violations(draws)
    if not viol:
        return np.ones(np.shape(draws["overshoot"])[:-1])
    return np.mean(np.all(np.stack([v <= 0 for v in viol.values()]), axis=0), axis=-1)


def _check_objective(case: TuningCase, objective: str) -> None:
    if objective not in OBJECTIVES:
        raise ValueError(f"objective = {objective!r}: must be one of {', '.join(OBJECTIVES)}")
    if objective not in case.available():
        need = ("law II's reference (a ShapeFamily)" if objective in _NEEDS_SHAPE
                else "robustness plants (TuningCase.robust_plants)")
        raise ValueError(f"objective = {objective!r} needs {need}")


def evaluate_fixed(case: TuningCase, gains: np.ndarray, objective: str,
                   constraints: Constraints | None = None,
                   shape: np.ndarray | None = None) -> SearchResult:
    """A :class:`SearchResult` for given gains (and law II shape ``[alpha, u_ref]``; default
    the case's reference), no search: to set hand-tuned designs beside tuned ones on the same
    footing."""
    import time

    _check_objective(case, objective)
    t0 = time.perf_counter()
    g = np.asarray(gains, float)
    sh = None if shape is None else np.asarray(shape, float)[None, :]
    out, per = evaluate_draws(case, g[None, :], sh)
    met = {k: float(v[0]) for k, v in out.items()}
    constraints = constraints or Constraints()
    viol = constraints.violations({k: np.array([v]) for k, v in met.items()}, per)
    binding = tuple(k for k, v in viol.items() if v[0] > 0)
    worst = max((float(v[0]) for v in viol.values()), default=-np.inf)
    key = objective_key(case, objective)
    draws = {k: v[0] for k, v in per.items()}
    return SearchResult(gains=g, objective=objective, value=met[key],
                        constraints_met=not binding, binding=binding, metrics=met,
                        evaluated=g[None, :], evaluated_objective=np.array([met[key]]),
                        evaluated_violation=np.array([worst]), evaluations=1,
                        seconds=time.perf_counter() - t0,
                        options={"search": False, **_fleet_options(case)},
                        evaluated_metrics={k: np.array([v]) for k, v in met.items()},
                        shape=(np.array([met["alpha"], met["u_ref"]]) if "alpha" in met
                               else None),
                        fleet_draws=draws,
                        fleet_meeting=in_sample_fractions(constraints, draws))
