"""The computations behind the paper's figures and claims (SI inside).

Each function computes one figure's data from a problem and a :class:`PaperConfig`; the claims
(:mod:`slewopt.paper.reproduce`) and the figures (:mod:`slewopt.paper.figures`) read them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.integrate
import scipy.optimize
import scipy.stats

from slewopt.design.sweeps import MuSurface, mu_surface
from slewopt.loop.experiment import ClosedLoopRun, plant_problem, run_problem
from slewopt.model import DEFAULT_ELEMENTS, build_model, truncate
from slewopt.model.modal import ModalModel
from slewopt.problem.spec import Problem
from slewopt.problem.units import to_display, unit_factor
from slewopt.references.response import final_states
from slewopt.references.surfaces import Surfaces, profile_surfaces
from slewopt.references.torque_shaped import TorqueShapedProfile

__all__ = ["PAPER_GAINS", "Beyond", "Experiments", "Fig4", "PaperConfig", "SurfaceStudy",
           "beyond", "eq16_by_quadrature", "experiments", "fig4", "paper_gains_si", "surface_study"]

#: The experiments' gains as the paper prints them, in oz-in/rad, oz-in-s/rad and 1.
PAPER_GAINS = {"I": (600.0, 800.0, 0.0), "II": (3000.0, 800.0, 0.0)}


def paper_gains_si(law: str) -> np.ndarray:
    """The paper's gains of law ``law`` in SI (its oz is ounce-force)."""
    k = unit_factor("ozf*in", "torque", "paper gains")
    g1, g2, g3 = PAPER_GAINS[law]
    return np.array([g1 * k, g2 * k, g3])


@dataclass(frozen=True)
class PaperConfig:
    """How finely the paper is reproduced, and the values it does not give.

    Attributes
    ----------
    quick : bool
        A coarse run (the tests' and ``make demo``'s).
    grid : int
        Points per axis of Figs 5-7 (the paper's surfaces; 50 in the full run).
    alpha_max : float
        Largest alpha of the surfaces (1/4 is admissible).
    umax_range : tuple of float
        u_max range of the surfaces as multiples of the problem's torque limit.
    elements : int
        Hermite elements per beam.
    surface_modes : int
        Flexible modes of Figs 5-7 (the paper: "first six modes").
    loop_modes : int
        Flexible modes of the closed-loop runs (Figs 8-10).
    duration : float
        Length of the closed-loop runs [s] (the experiments' 16 s).
    seed : int
        Noise seed of every run.
    impulses : tuple of (float, float)
        Fig 8's impulsive disturbances (the paper gives none): ``(time [s], J / (u_max * 1 s))``,
        so 0.025 is 10 ozf*in*s on the default problem's 400 ozf*in.
    g3 : float
        The gauge-feedback gain of the "effect of g3" claim (the paper gives none).
    saturation_grid : int
        Law I gain sets per axis searched without initial saturation (the last claim).
    three_d : bool
        Also draw Figs 5-7 as 3-D surfaces, as the paper does.
    formats : tuple of str
        File formats of every figure.
    beyond : bool
        Also compute the "beyond the paper" table: every reference of ``slewopt compare
        --closed-loop`` flown in the realistic loop at the paper's gains and with its own
        fleet-tuned gains (rigid + 6 modes of 12 elements, ``experiment.duration``, as that
        command).
    beyond_draws : int
        Fresh plant draws of that table (``compare --closed-loop --draws``).
    beyond_fleet, beyond_popsize, beyond_generations : int
        Its fleet search (``--fleet``, ``--popsize``, ``--generations``).
    workers : int
        Processes the table's references are flown on (the numbers do not depend on it).
    """

    quick: bool = False
    grid: int = 50
    alpha_max: float = 0.25
    umax_range: tuple[float, float] = (0.25, 2.5)
    elements: int = DEFAULT_ELEMENTS
    surface_modes: int = 6
    loop_modes: int = 10
    duration: float = 16.0
    seed: int = 0
    impulses: tuple[tuple[float, float], ...] = ((1.5, 0.025), (3.5, 0.025))
    g3: float = 0.5
    saturation_grid: int = 6
    three_d: bool = True
    formats: tuple[str, ...] = field(default=("png", "pdf"))
    beyond: bool = True
    beyond_draws: int = 200
    beyond_fleet: int = 16
    beyond_popsize: int = 4
    beyond_generations: int = 8
    workers: int = 1

    def __post_init__(self) -> None:
        if not (isinstance(self.grid, int) and self.grid >= 3):
            raise ValueError(f"grid = {self.grid!r}: must be an integer >= 3")
        if not 0 < self.alpha_max <= 0.25:
            raise ValueError(f"alpha_max = {self.alpha_max!r}: must be in (0, 0.25]")
        if not 0 < self.umax_range[0] < 1 < self.umax_range[1]:
            raise ValueError(f"umax_range = {self.umax_range!r}: need LO < 1 < HI (the "
                             "problem's torque limit inside)")
        if not self.duration > 0:
            raise ValueError(f"duration = {self.duration!r}: must be > 0 [s]")
        if not (isinstance(self.saturation_grid, int) and self.saturation_grid >= 2):
            raise ValueError(f"saturation_grid = {self.saturation_grid!r}: must be >= 2")
        for name in ("beyond_draws", "beyond_fleet", "beyond_popsize", "beyond_generations",
                     "workers"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= (2 if name == "beyond_popsize" else 1)):
                raise ValueError(f"{name} = {v!r}: must be an integer >= "
                                 f"{2 if name == 'beyond_popsize' else 1}")
        bad = [f for f in self.formats if f not in ("png", "pdf", "svg")]
        if bad or not self.formats:
            raise ValueError(f"formats = {self.formats!r}: each must be 'png', 'pdf' or 'svg'")

    @classmethod
    def quick_run(cls) -> PaperConfig:
        """Coarser surfaces, fewer modes and elements."""
        return cls(quick=True, grid=16, elements=12, loop_modes=6, beyond_draws=8,
                   beyond_fleet=2, beyond_popsize=2, beyond_generations=1)


# ----------------------------------------------------------------------------- Fig 4, Eq 16
@dataclass(frozen=True)
class Fig4:
    """The rigid torque-shaped maneuver of Fig 4 (design inertia, alpha = 1/4)."""

    profile: TorqueShapedProfile
    t: np.ndarray
    torque: np.ndarray
    rate: np.ndarray
    angle: np.ndarray


def fig4(problem: Problem, alpha: float = 0.25) -> Fig4:
    """Fig 4: torque, rate and angle of the rigid reference of the problem's slew."""
    m = problem.maneuver
    prof = TorqueShapedProfile(m.angle, m.torque_limit, problem.design_inertia, alpha, m.start)
    t = np.linspace(0.0, prof.tf * 1.1, 1101)
    th, w, _ = prof.states(t)
    return Fig4(prof, t, np.asarray(prof.torque(t)), np.asarray(w), np.asarray(th))


def _eq13(t: float, alpha: float, tf: float) -> float:
    """Eq 13 as printed (written out again, independent of the library's closed forms)."""
    dt = alpha * tf
    t1, t2, t3 = tf / 2 - dt, tf / 2 + dt, tf - dt
    if t < 0 or t > tf:
        return 0.0
    if dt == 0:
        return 1.0 if t < tf / 2 else -1.0
    if t <= dt:
        s = t / dt
        return s * s * (3 - 2 * s)
    if t <= t1:
        return 1.0
    if t <= t2:
        s = (t - t1) / (2 * dt)
        return 1 - 2 * s * s * (3 - 2 * s)
    if t <= t3:
        return -1.0
    s = (t - t3) / dt
    return -1 + s * s * (3 - 2 * s)


def eq16_by_quadrature(angle: float, u_max: float, inertia: float, alpha: float) -> float:
    """The maneuver time at which ``I theta'' = u_max f(t)`` (Eq 12 with Eq 13's f, integrated
    twice by adaptive quadrature) reaches ``|angle|``: an independent check of Eqs 15-16."""
    def reached(tf: float) -> float:
        dt = alpha * tf
        pts = [p for p in (dt, tf / 2 - dt, tf / 2, tf / 2 + dt, tf - dt) if 0 < p < tf]
        val = scipy.integrate.quad(lambda s: (tf - s) * _eq13(s, alpha, tf), 0.0, tf,
                                   points=pts or None, epsabs=0.0, epsrel=1e-13, limit=200)[0]
        return u_max / inertia * val - abs(angle)

    bb = 2 * math.sqrt(inertia * abs(angle) / u_max)
    return scipy.optimize.brentq(reached, bb * (1 - 1e-9), 2 * bb, xtol=1e-14, rtol=1e-14)


# -------------------------------------------------------------------------------- Figs 5-7
@dataclass(frozen=True)
class SurfaceStudy:
    """Figs 5-7 and the numbers the claims read from them."""

    surfaces: Surfaces
    mu: MuSurface
    ratio_at_limit: float
    ratio_along_umax: np.ndarray
    mu_falls_with_alpha: float
    rank_correlation: float
    design_mu: float


def surface_study(problem: Problem, cfg: PaperConfig) -> SurfaceStudy:
    """Figs 5 and 6 (maneuver time, open-loop residual energy) and Fig 7 (max mu with the law
    II experiment's gains) on the paper's undamped model."""
    m = problem.maneuver
    modal = truncate(build_model(problem, cfg.elements), cfg.surface_modes)
    inertia = problem.design_inertia

    def make(a: float, u: float) -> TorqueShapedProfile:
        return TorqueShapedProfile(m.angle, u, inertia, a, m.start)

    alpha = np.linspace(0.0, cfg.alpha_max, cfg.grid)
    u_max = np.linspace(*cfg.umax_range, cfg.grid) * m.torque_limit
    surf = profile_surfaces(modal, make, alpha, u_max)
    e0, e1 = modal.energy(final_states(modal, [make(0.0, m.torque_limit),
                                               make(0.1, m.torque_limit)]))
    line = [make(a, u) for a in (0.0, 0.1) for u in u_max]
    e_line = modal.energy(final_states(modal, line)).reshape(2, -1)
    g = paper_gains_si("II")
    mu = mu_surface(modal, make, alpha, u_max, g, problem.beam_inertia)
    falls = float(np.mean(mu.mu_max[-1] < mu.mu_max[0]))
    rho = float(scipy.stats.spearmanr(np.log(mu.mu_max.ravel()),
                                      np.log(surf.residual_energy.ravel())).statistic)
    design = mu_surface(modal, make, np.array([m.alpha]), np.array([m.torque_limit]), g,
                        problem.beam_inertia).mu_max[0, 0]
    return SurfaceStudy(surf, mu, float(e0 / e1), e_line[0] / e_line[1], falls, rho,
                        float(design))


# ------------------------------------------------------------------------------ Figs 8-10
@dataclass(frozen=True)
class Experiments:
    """The closed-loop runs: Fig 8 (open and closed loop under disturbances), Figs 9 and 10
    (the two experiments), law II with gauge feedback, and law I without initial saturation."""

    law1: ClosedLoopRun
    law2: ClosedLoopRun
    law2_g3: ClosedLoopRun
    open_loop: ClosedLoopRun
    closed_loop: ClosedLoopRun
    impulses: tuple[tuple[float, float], ...]
    saturation_gains: np.ndarray
    saturation_settling: np.ndarray
    modal: ModalModel


def experiments(problem: Problem, cfg: PaperConfig) -> Experiments:
    """Fly the paper's closed-loop cases in the problem's realistic setting."""
    plant = plant_problem(problem)
    modal = truncate(build_model(plant, cfg.elements), cfg.loop_modes)
    m = plant.maneuver

    def fly(law: str, gains, **kw) -> ClosedLoopRun:
        return run_problem(plant, modal, law, gains, seed=cfg.seed, duration=cfg.duration, **kw)

    g1, g2 = paper_gains_si("I"), paper_gains_si("II")
    law1, law2 = fly("I", g1), fly("II", g2)
    law2_g3 = fly("II", np.array([g2[0], g2[1], cfg.g3]))
    imp = tuple((t, j * m.torque_limit) for t, j in cfg.impulses)
    # Fig 8: white noise and impulses, no bearing friction (the paper's disturbance model)
    open_loop = fly("II", g2, impulses=imp, friction=False, open_loop=True)
    closed = fly("II", g2, impulses=imp, friction=False)
    # law I without initial saturation: g1 |theta_f - theta_o| <= u_max
    g1_max = m.torque_limit / abs(m.angle)
    n = cfg.saturation_grid
    G1, G2 = np.meshgrid(np.linspace(0.3, 1.0, n) * g1_max,
                         np.linspace(0.25, 2.5, n) * g1[1], indexing="ij")
    gains = np.column_stack([G1.ravel(), G2.ravel(), np.zeros(G1.size)])
    sat = fly("I", gains, store_outputs=False)
    return Experiments(law1, law2, law2_g3, open_loop, closed, imp, gains,
                       sat.metrics.settling_time, modal)


# ---------------------------------------------------------------------- beyond the paper
BEYOND_MODES = 6
BEYOND_ELEMENTS = 12


@dataclass(frozen=True)
class Beyond:
    """Every reference in the realistic loop at the paper's law II gains and with its own
    fleet-tuned gains: ``data`` is ``slewopt compare --closed-loop --tuned --json``'s
    (display units), ``arrays`` its per-draw values and nominal histories (SI)."""

    data: dict
    arrays: dict


def beyond(problem: Problem, cfg: PaperConfig) -> Beyond:
    """The "beyond the paper" comparison (what ``slewopt compare PROBLEM --closed-loop --tuned
    --draws D --fleet K`` computes, law II, seed ``cfg.seed``)."""
    import dataclasses as dc

    from slewopt.design.closed_loop import (
        constraint_dict,
        fly_references,
        report_units,
        row_arrays,
        row_dict,
        standard_cases,
        tune_references,
        winner_dict,
    )
    from slewopt.design.fleet import make_fleet
    from slewopt.design.search import GainBox
    from slewopt.design.space import Constraints
    from slewopt.design.validate import draw_plants
    from slewopt.loop.experiment import loop_config
    from slewopt.model import modal_model

    plant = plant_problem(problem)
    n, ne = BEYOND_MODES, BEYOND_ELEMENTS
    design = modal_model(problem, n, "fe", ne)
    nominal = modal_model(plant, n, "fe", ne)
    cases, notes = standard_cases(problem, design, elements=ne)
    t = problem.tuning
    vcons = Constraints(max_overshoot=t.max_overshoot, max_settling=t.max_settling,
                        max_saturation=t.max_saturation)
    drawn = draw_plants(plant, cfg.beyond_draws, cfg.seed, n_flexible=n, n_elements=ne)
    g = paper_gains_si("II")
    rows = fly_references(plant, nominal, drawn, cases, [g] * len(cases), seed=cfg.seed,
                          constraints=vcons, mu_model=design, workers=cfg.workers)
    fleet = make_fleet(plant, cfg.beyond_fleet, cfg.seed, loop_config(plant, seed=cfg.seed),
                       n_flexible=n, n_elements=ne)
    limit = problem.maneuver.torque_limit
    fcons = dc.replace(vcons, min_stability_margin=t.min_stability_margin, fleet=True)
    searches = tune_references(plant, nominal, fleet, cases,
                               GainBox(g1=(0.0, 10 * limit), g2=(0.0, 5 * limit)), fcons,
                               seed=cfg.seed, popsize=cfg.beyond_popsize,
                               generations=cfg.beyond_generations, workers=cfg.workers)
    tuned = fly_references(plant, nominal, drawn, cases, [r.gains for r in searches],
                           seed=cfg.seed, constraints=vcons, mu_model=design,
                           searches=searches, workers=cfg.workers)
    same = [row_dict(r, problem, vcons) for r in rows]
    own = [row_dict(r, problem, vcons) for r in tuned]
    data = {"problem": problem.name, "law": "II", "draws": cfg.beyond_draws,
            "fleet": cfg.beyond_fleet, "seed": cfg.seed, "n_flexible": n, "n_elements": ne,
            "constraints": constraint_dict(vcons, problem), "rows": same,
            "winner": winner_dict(same), "tuned_rows": own, "tuned_winner": winner_dict(own),
            "notes": notes, "units": report_units(problem),
            "coordinate": "rotation",
            "gains": [to_display(g[0], problem.units.torque),
                      to_display(g[1], problem.units.torque), float(g[2])]}
    return Beyond(data, row_arrays(rows) | row_arrays(tuned, "tuned_"))
