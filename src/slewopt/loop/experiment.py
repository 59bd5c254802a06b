"""Set up a closed-loop run of a problem: the law, its reference, the loop and the plant.

This is where a problem file's ``[experiment]`` settings become a :class:`LoopConfig`, and the
paper's laws become references and gains; the command line and the gain search both start here.

Two settings: *realistic* (the problem's digital loop, sensors, friction and disturbances,
:func:`~slewopt.loop.simulate.simulate_loop`) and *ideal*: the exact continuous law, no
sampling, sensors, friction, noise or disturbances, only the torque limit
(:func:`~slewopt.loop.continuous.simulate_continuous`, outputs on a uniform grid of
``IDEAL_OUTPUT_STEP``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from slewopt.loop.continuous import simulate_continuous
from slewopt.loop.laws import (
    Gains,
    Reference,
    exact_reference,
    fixed_point_reference,
    rigid_reference,
)
from slewopt.loop.metrics import SlewMetrics, slew_metrics
from slewopt.loop.plant import FrictionPlant
from slewopt.loop.sensors import Sensors, lowpass, rate_filter
from slewopt.loop.simulate import LoopConfig, SimulationHistory, simulate_loop
from slewopt.model.modal import ModalModel
from slewopt.problem.spec import (
    IDEAL_OUTPUT_STEP,
    MAX_RUN_POINTS,
    HubBeamStructure,
    Problem,
)
from slewopt.references.profile import Profile
from slewopt.references.torque_shaped import TorqueShapedProfile

__all__ = ["IDEAL_OUTPUT_STEP", "IDEAL_RATE", "LAWS", "ClosedLoopRun", "IdealLoopConfig",
           "check_impulses", "loop_config", "make_reference", "plant_problem", "run_problem"]

LAWS = ("I", "II", "exact")
IDEAL_RATE = 2000.0
"""Hz: the rate of the *sampled stand-in* for the ideal loop, where a sampled loop is still
needed: the batched gain search (``slewopt tune --ideal`` flies its candidates through
:func:`~slewopt.loop.simulate.simulate_loop` with the ideal config), the sampled-loop stability
report, and the grid the Eq 20 reference is sampled on. The ideal *run* itself
(:func:`run_problem` with ``ideal=True``) is the exact continuous loop and has no rate."""


@dataclass(frozen=True)
class IdealLoopConfig(LoopConfig):
    """The ideal setting: exact sensors, no friction, noise or disturbances; torque limit kept.

    :func:`run_problem` flies it as the exact continuous loop
    (:func:`~slewopt.loop.continuous.simulate_continuous`) with outputs every ``output_step``.
    As a :class:`LoopConfig` (``sample_rate = IDEAL_RATE``, one substep) it is also the sampled
    stand-in that batched tools (the gain search) run through
    :func:`~slewopt.loop.simulate.simulate_loop`.

    Attributes
    ----------
    output_step : float
        Spacing of the continuous run's output grid [s], ``> 0``.
    """

    output_step: float = IDEAL_OUTPUT_STEP

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (math.isfinite(self.output_step) and self.output_step > 0):
            raise ValueError(f"output_step = {self.output_step!r}: must be a finite number > 0 "
                             "[s]")
        points = self.duration / self.output_step
        if points > MAX_RUN_POINTS:
            raise ValueError(
                f"duration = {self.duration:g} s: {points:.3g} output points every "
                f"{self.output_step:g} s; at most {MAX_RUN_POINTS:g} are allowed (duration <= "
                f"{MAX_RUN_POINTS * self.output_step:g} s)")


def plant_problem(problem: Problem, *, ideal: bool = False) -> Problem:
    """The problem whose structure is the closed-loop plant of the realistic or ideal setting.

    Realistic: the structure with the hardware's modal damping ``experiment.damping_ratio``
    (when the problem file gives one). Ideal: the structure as modelled (the paper's Eqs 5 are
    undamped), so every reality of the experiment is off.
    """
    zeta = problem.experiment.damping_ratio
    if ideal or zeta is None:
        return problem
    return dataclasses.replace(problem, structure=dataclasses.replace(
        problem.structure, damping_ratio=zeta))


def check_impulses(impulses: Sequence[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    """Impulsive disturbances as sorted ``(time [s], angular impulse [N m s])`` pairs, or
    ValueError naming the bad one (times finite and >= 0, impulses finite)."""
    out = []
    for item in impulses:
        try:
            t, j = (float(v) for v in item)
        except (TypeError, ValueError):
            raise ValueError(f"impulse {item!r}: must be a pair (time, angular impulse)") from None
        if not (math.isfinite(t) and t >= 0 and math.isfinite(j)):
            raise ValueError(f"impulse {item!r}: time must be finite and >= 0 [s], the impulse "
                             "finite [N m s]")
        out.append((t, j))
    return tuple(sorted(out))


def loop_config(problem: Problem, *, ideal: bool = False, u_max: float | None = None,
                seed: int = 0, duration: float | None = None,
                output_step: float | None = None,
                impulses: Sequence[tuple[float, float]] = ()) -> LoopConfig:
    """The digital loop of the problem's experiment, or the ideal one.

    Ideal: an :class:`IdealLoopConfig`, the exact continuous law (exact sensors, no friction,
    noise or disturbance; torque saturation stays) with outputs every ``output_step``
    (default ``IDEAL_OUTPUT_STEP``); its ``sample_rate`` is ``IDEAL_RATE``, for the tools that
    need a sampled stand-in. ``output_step`` is ignored by the realistic loop. ``impulses``
    (``(time [s], angular impulse [N m s])`` on the hub, on top of the white disturbance) need
    the realistic loop.
    """
    e = problem.experiment
    u_max = problem.maneuver.torque_limit if u_max is None else u_max
    duration = e.duration if duration is None else duration
    impulses = check_impulses(impulses)
    if ideal:
        if impulses:
            raise ValueError("impulses: the ideal (continuous) loop has no disturbances; "
                             "impulsive disturbances need the realistic loop")
        return IdealLoopConfig(sample_rate=IDEAL_RATE, substeps=1, duration=duration,
                               u_max=u_max, seed=seed,
                               output_step=IDEAL_OUTPUT_STEP if output_step is None
                               else output_step)
    ratio = e.gauge_sample_rate / e.sample_rate
    substeps = round(ratio)
    if abs(ratio - substeps) > 1e-9 or substeps < 1:
        raise ValueError(f"experiment.gauge_sample_rate = {e.gauge_sample_rate:g} Hz must be an "
                         f"integer multiple of sample_rate = {e.sample_rate:g} Hz")
    s = problem.structure
    lo = s.beams.root_radius if isinstance(s, HubBeamStructure) else 0.0
    noise = math.hypot(lo * e.gauge_noise_shear, e.gauge_noise_moment)
    sensors = Sensors(
        encoder_resolution=e.encoder_resolution,
        rate=rate_filter(e.sample_rate, e.rate_filter_cutoff),
        gauge=lowpass(e.gauge_sample_rate, e.gauge_filter_cutoff),
        gauge_substeps=substeps,
        gauge_noise=noise,
    )
    return LoopConfig(sample_rate=e.sample_rate, substeps=substeps, duration=duration,
                      u_max=u_max, sensors=sensors, disturbance_sigma=e.disturbance_sigma,
                      impulses=impulses, seed=seed)


def make_reference(problem: Problem, modal: ModalModel, law: str, config: LoopConfig, *,
                   alpha: float | None = None, u_max: float | None = None,
                   profile: Profile | None = None, flexible: Profile | None = None
                   ) -> Reference:
    """Reference of law I (fixed point), II (rigid) or exact (Eq 20).

    By default the problem's torque-shaped profile (Eqs 12-16) with ``alpha`` and ``u_max``
    (default the problem's). ``profile`` flies any other rigid :class:`Profile` instead
    (law II's rigid reference; ``alpha`` and ``u_max`` must then be ``None``), and ``flexible``
    is the profile whose open-loop response on ``modal`` is Eq 20's reference: it must be
    designed with ``modal``'s own rigid inertia to end at the target. Without ``flexible``,
    law exact uses ``profile`` when its inertia is the model's and refuses it otherwise.
    """
    m = problem.maneuver
    if law not in LAWS:
        raise ValueError(f"law = {law!r}: must be one of {', '.join(LAWS)}")
    if law == "I":
        return fixed_point_reference(m.final)
    jb = problem.beam_inertia
    if profile is not None or flexible is not None:
        if alpha is not None or u_max is not None:
            raise ValueError("alpha / u_max shape the torque-shaped reference; with a given "
                             "profile they must be None")
        if law == "II":
            if profile is None:
                raise ValueError("law II needs the rigid profile (profile=), not only the "
                                 "flexible one")
            return rigid_reference(profile, jb)
        flex = flexible if flexible is not None else profile
        j_model = modal.model.rigid_inertia
        if flexible is None and not math.isclose(flex.inertia, j_model, rel_tol=1e-9):
            raise ValueError(
                f"law exact: profile {flex.name!r} is designed for inertia {flex.inertia:.6g} "
                f"kg m^2, the design model's is {j_model:.6g}: its open-loop response would not "
                "end at the target; give flexible= designed for the model's inertia")
        t = np.arange(config.n_samples + 1) * config.dt
        return exact_reference(flex, modal, t)
    alpha = m.alpha if alpha is None else alpha
    u_ref = m.torque_limit if u_max is None else u_max
    prof = TorqueShapedProfile(m.angle, u_ref, problem.design_inertia, alpha, m.start)
    if law == "II":
        return rigid_reference(prof, jb)
    # Eq 20 tracks the open-loop *flexible* response of a model; for it to end at the target
    # its profile is designed with that model's own rigid inertia (not the design inertia).
    flexible = TorqueShapedProfile(m.angle, u_ref, modal.model.rigid_inertia, alpha, m.start)
    t = np.arange(config.n_samples + 1) * config.dt
    return exact_reference(flexible, modal, t)


@dataclass(frozen=True)
class ClosedLoopRun:
    """A closed-loop run with what produced it."""

    history: SimulationHistory
    metrics: SlewMetrics
    reference: Reference
    config: LoopConfig
    gains: np.ndarray
    modal: ModalModel
    law: str

    def plot(self, path=None, *, member: int = 0, units=None, readout=None,
             reference_name: str | None = None, setting: str | None = None):
        """Angle (with the settling band), rate, torque, root moment and tip deflection
        (matplotlib figure, titled with the law, ``reference_name``, gains and damping, and
        ``setting``), torques and lengths in ``units`` (e.g. the problem's
        :class:`DisplayUnits`; default SI)."""
        from slewopt.loop.plots import plot_run

        return plot_run(self, path, member=member, units=units, readout=readout,
                        reference_name=reference_name, setting=setting)


def run_problem(problem: Problem, modal: ModalModel, law: str, gains: Gains | np.ndarray, *,
                ideal: bool = False, alpha: float | None = None, u_max: float | None = None,
                seed: int = 0, duration: float | None = None, band_fraction: float = 0.02,
                store_outputs: bool = True, output_step: float | None = None,
                impulses: Sequence[tuple[float, float]] = (), friction: bool = True,
                open_loop: bool = False, profile: Profile | None = None,
                flexible: Profile | None = None) -> ClosedLoopRun:
    """Fly the problem's slew with ``law`` and ``gains`` (one :class:`Gains` or an (n, 3) batch
    already checked against the stable region).

    Realistic: the sampled loop of the experiment. Ideal: the exact continuous loop
    (:func:`~slewopt.loop.continuous.simulate_continuous`; the Eq 20 reference rebuilt exactly
    from ``modal``, its design model), outputs every ``output_step`` (default
    ``IDEAL_OUTPUT_STEP``).

    ``impulses``: impulsive hub disturbances ``(time [s], angular impulse [N m s])``
    (realistic loop). ``friction=False`` takes the bearing friction of Eq 23 out (the paper's
    Fig 8 simulations model the disturbance as white noise plus impulses only). ``open_loop``:
    no feedback at all, the reference torque of law II (or exact) applied through the hold
    (``gains`` ignored; the paper's "all g_i = 0" of Fig 8a-b); law I has no reference torque.
    ``profile`` / ``flexible``: fly another reference than the torque-shaped one (see
    :func:`make_reference`).
    """
    if open_loop:
        if law == "I":
            raise ValueError("open loop: law I has no reference torque (its open loop applies "
                             "nothing); use law II or exact")
        gains = np.zeros((1, 3))
    config = loop_config(problem, ideal=ideal, u_max=u_max, seed=seed, duration=duration,
                         output_step=output_step, impulses=impulses)
    ref = make_reference(problem, modal, law, config, alpha=alpha,
                         u_max=u_max if profile is None and flexible is None else None,
                         profile=profile, flexible=flexible)
    g = gains.as_array() if isinstance(gains, Gains) else np.atleast_2d(gains)
    m = problem.maneuver
    if ideal:
        hist = simulate_continuous(modal, ref, g, modal.rest_state(m.start), u_max=config.u_max,
                                   duration=config.duration, t_eval=config.output_step,
                                   design=modal, store_outputs=store_outputs)
    else:
        e = problem.experiment
        plant = (FrictionPlant(modal, e.friction_coulomb, e.friction_viscous) if friction
                 else FrictionPlant(modal, 0.0, 0.0))
        hist = simulate_loop(plant, ref, g, modal.rest_state(m.start), config,
                             store_outputs=store_outputs)
    metrics = slew_metrics(hist, modal, m.start, m.final, u_max=config.u_max,
                           band_fraction=band_fraction)
    return ClosedLoopRun(hist, metrics, ref, config, np.atleast_2d(g), modal, law)
