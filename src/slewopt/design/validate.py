"""Monte Carlo validation of a design over plant errors and disturbance realizations.

Each draw scales the plant's stiffness, tip masses, hub inertia and bearing friction by uniform
factors (ranges from the problem's ``[uncertainty]``), rebuilds its finite-element and modal
model, and flies the design in the realistic loop with its own disturbance and gauge noise
(one batched simulation, one plant per member). The design model (reference maneuver, gains)
stays as designed, so every draw also carries its own design-inertia mismatch.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from slewopt.design.failures import FailureReport, failure_drivers
from slewopt.design.fleet import draw_factors, stream
from slewopt.design.robust import perturbed_plant, perturbed_problem
from slewopt.design.space import Constraints
from slewopt.loop.experiment import loop_config, make_reference
from slewopt.loop.metrics import slew_metrics
from slewopt.loop.plant import FrictionPlant
from slewopt.loop.simulate import LoopConfig, simulate_loop
from slewopt.model import build_model, truncate
from slewopt.model.modal import ModalModel
from slewopt.problem.spec import Problem
from slewopt.references.profile import Profile
from slewopt.references.versine import VersineProfile
from slewopt.sweep.stats import QuantileEstimate, quantile_interval, wilson

__all__ = ["NO_CONSTRAINTS", "DrawnPlants", "Validation", "draw_plants", "draw_problems",
           "fly_validation", "validate_design", "validation_factors"]

NO_CONSTRAINTS = "no constraints given"
"""The verdict of a validation with nothing to check (never a "pass")."""


def draw_problems(problem: Problem, draws: int, seed: int) -> tuple[list[Problem], np.ndarray]:
    """``draws`` perturbed copies of ``problem`` and their factors (draws x 4: stiffness,
    tip mass, hub inertia, friction), from the root stream of ``seed`` (a search fleet's draws
    come from another, :func:`~slewopt.design.fleet.make_fleet`)."""
    f = validation_factors(problem, draws, seed)
    return [perturbed_problem(problem, row) for row in f], f


def validation_factors(problem: Problem, draws: int, seed: int) -> np.ndarray:
    """The factors of :func:`draw_problems` alone (draws x 4), without building the
    problems."""
    if draws < 1:
        raise ValueError(f"draws = {draws!r}: must be >= 1")
    return draw_factors(problem, draws, stream(seed))


@dataclass(frozen=True)
class Validation:
    """Distributions of the metrics over the draws, and the verdict.

    Attributes
    ----------
    draws : int
        Number of plant draws.
    metrics : dict of str to ndarray
        Every metric per draw (SI).
    factors : ndarray, shape (draws, 4)
        Stiffness, tip-mass, hub-inertia and friction factors of each draw.
    fraction_meeting : dict of str to float
        Per constraint, the fraction of draws that meet it; ``"all"`` for all at once.
    verdict : str
        ``"pass"`` if every draw meets every constraint, :data:`NO_CONSTRAINTS` when there is
        none to check (``fraction_meeting`` is then empty), else a sentence saying what fails.
    meets : dict of str to ndarray of bool
        Per constraint (and ``"all"``), whether each draw meets it.
    """

    draws: int
    metrics: dict[str, np.ndarray]
    factors: np.ndarray
    fraction_meeting: dict[str, float]
    verdict: str
    meets: dict[str, np.ndarray] = field(default_factory=dict)

    def meeting_intervals(self, level: float = 0.95) -> dict[str, tuple[float, float, float]]:
        """Per constraint (and ``"all"``): the fraction of draws meeting it and its Wilson
        interval at ``level``, ``(fraction, low, high)``."""
        return {k: (float(np.mean(v)), *wilson(int(np.sum(v)), self.draws, level))
                for k, v in self.meets.items()}

    def quantile(self, name: str, q: float = 0.95, level: float = 0.95) -> QuantileEstimate:
        """The ``q``-quantile of metric ``name`` (inverted CDF, as :meth:`percentile`) with its
        distribution-free order-statistic interval at ``level``."""
        return quantile_interval(self.metrics[name], q, level)

    def failures(self) -> FailureReport:
        """Which draws fail all constraints at once, by factor (the weakest corner of the
        uncertainty box in words; "no draw fails" when none does)."""
        if "all" not in self.meets:
            raise ValueError("no constraints were checked, so no draw fails or passes")
        return failure_drivers(self.factors, ~self.meets["all"])

    def percentile(self, name: str, q: float) -> float:
        """``q``-th percentile of metric ``name`` (infinite settling times count as such)."""
        return float(np.percentile(self.metrics[name], q, method="inverted_cdf"))

    def summary(self) -> dict[str, dict[str, float]]:
        """Median, 95th percentile and worst of every metric (SI)."""
        return {k: {"median": float(np.percentile(v, 50, method="inverted_cdf")),
                    "p95": float(np.percentile(v, 95, method="inverted_cdf")),
                    "worst": float(np.max(v))} for k, v in self.metrics.items()}


@dataclass(frozen=True)
class DrawnPlants:
    """The plants of a validation's draws, built once and flown with any design.

    Attributes
    ----------
    factors : ndarray, shape (draws, 4)
        Stiffness, tip-mass, hub-inertia and friction factors of each draw.
    plants : tuple of FrictionPlant
        The perturbed plant of each draw.
    x0 : ndarray, shape (draws, n_states)
        Each plant's initial rest state.
    nominal : ModalModel
        The nominal (design) model of the same modes and elements: the Eq 20 reference's model
        and the output rows of the metrics.
    """

    factors: np.ndarray
    plants: tuple[FrictionPlant, ...]
    x0: np.ndarray
    nominal: ModalModel

    @property
    def draws(self) -> int:
        """Number of draws."""
        return len(self.plants)


def draw_plants(problem: Problem, draws: int, seed: int, *, n_flexible: int = 6,
                n_elements: int = 12) -> DrawnPlants:
    """The plants of :func:`validate_design`'s draws (the root stream of ``seed``), to fly
    several designs on the very same draws (:func:`fly_validation`)."""
    factors = validation_factors(problem, draws, seed)
    nominal = truncate(build_model(problem, n_elements), n_flexible)
    plants = tuple(perturbed_plant(problem, row, n_elements, n_flexible) for row in factors)
    x0 = np.array([plant.modal.rest_state(problem.maneuver.start) for plant in plants])
    return DrawnPlants(factors, plants, x0, nominal)


def fly_validation(problem: Problem, drawn: DrawnPlants, reference, gains: np.ndarray,
                   config: LoopConfig, constraints: Constraints | None = None) -> Validation:
    """Fly ``reference`` with ``gains`` on every plant of ``drawn`` in one batch (the noise of
    member ``k`` from ``config``'s seed: the same for every design flown on ``drawn``) and
    check ``constraints``."""
    draws = drawn.draws
    hist = simulate_loop(list(drawn.plants), reference, np.asarray(gains, float), drawn.x0,
                         config, store_outputs=False)
    m = problem.maneuver
    met = slew_metrics(hist, drawn.nominal, m.start, m.final, u_max=config.u_max)
    energy = np.array([pl.modal.vibration_energy(x)
                       for pl, x in zip(drawn.plants, hist.x_final, strict=True)])
    metrics = {
        "overshoot": met.overshoot, "settling_time": met.settling_time,
        "residual_angle": np.abs(met.residual_angle), "peak_torque": met.peak_torque,
        "saturation_time": met.saturation_time, "residual_energy": energy,
        "peak_root_moment": met.peak_root_moment,
    }
    factors = drawn.factors
    constraints = constraints or Constraints()
    viol = constraints.violations({**metrics, "stability_margin": np.ones(draws)})
    if not viol:  # nothing to check is not a pass
        return Validation(draws, metrics, factors, {}, NO_CONSTRAINTS)
    meets = {k: v <= 0 for k, v in viol.items()}
    meets["all"] = np.all(np.column_stack(list(meets.values())), axis=1)
    fraction = {k: float(np.mean(v)) for k, v in meets.items()}
    if fraction["all"] == 1.0:
        verdict = "pass"
    else:
        worst = min((k for k in viol), key=lambda k: fraction[k])
        verdict = (f"fails in {100 * (1 - fraction['all']):.1f} % of draws; the weakest "
                   f"constraint is {worst} (met in {100 * fraction[worst]:.1f} %)")
    return Validation(draws, metrics, factors, fraction, verdict, meets)


def validate_design(problem: Problem, law: str, gains: np.ndarray, *, draws: int = 200,
                    seed: int = 0, n_flexible: int = 6, n_elements: int = 12,
                    constraints: Constraints | None = None, alpha: float | None = None,
                    u_ref: float | None = None, duration: float | None = None,
                    profile: Profile | None = None, flexible: Profile | None = None,
                    family: str = "torque-shaped") -> Validation:
    """Fly ``gains`` (SI ``[g1, g2, g3]``) with ``law`` on ``draws`` perturbed plants.

    ``alpha`` and ``u_ref`` set law II's torque-shaped reference (default: the problem's alpha
    and torque limit), or with ``family="versine"`` the versine one; ``profile`` /
    ``flexible`` fly another reference instead (see
    :func:`~slewopt.loop.experiment.make_reference`). The actuator always saturates at the
    problem's torque limit.
    """
    drawn = draw_plants(problem, draws, seed, n_flexible=n_flexible, n_elements=n_elements)
    config = loop_config(problem, seed=seed, duration=duration)
    if family == "versine" and profile is None:
        m = problem.maneuver
        a = m.alpha if alpha is None else alpha
        u = m.torque_limit if u_ref is None else u_ref
        profile = VersineProfile(m.angle, u, problem.design_inertia, a, m.start)
        flexible = VersineProfile(m.angle, u, drawn.nominal.model.rigid_inertia, a, m.start)
        alpha = u_ref = None
    elif family not in ("torque-shaped", "versine"):
        raise ValueError(f"family = {family!r}: must be 'torque-shaped' or 'versine'")
    ref = make_reference(problem, drawn.nominal, law, config, alpha=alpha, u_max=u_ref,
                         profile=profile, flexible=flexible)
    return fly_validation(problem, drawn, ref, gains, config, constraints)
