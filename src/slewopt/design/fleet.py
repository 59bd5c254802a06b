"""A fleet of plant draws every candidate is flown on: sample statistics instead of one plant.

A :class:`Fleet` is ``K`` plants drawn from the problem's ``[uncertainty]`` box (stiffness, tip
mass, hub inertia and friction factors, uniform), each with its own noise seed. Every candidate
of a search is flown on all of them with the same seeds (common random numbers): candidate ``i``
on draw ``k`` sees exactly the disturbance and gauge noise of draw ``k``, whatever its row in
the population or the batch it is flown in (``LoopConfig.member_seeds``). Its score is then a
statistic over the draws: the sample ``q``-quantile (:func:`sample_quantile`, the inverted-CDF
convention of :meth:`~slewopt.design.validate.Validation.percentile`) of the objective, and
chance constraints on the constrained metrics: "``x <= b`` in at least ``p`` of the draws" holds
exactly when the sample ``p``-quantile of ``x`` is ``<= b`` (:func:`chance_met`), which gives
the search a continuous violation.

The fleet's draws and noise seeds come from their own stream of the seed
(:func:`stream`; ``SeedSequence(seed, spawn_key=(FLEET_STREAM,))``), the validation's from the
seed itself, so the validation draws are never the search's.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from slewopt.design.robust import perturbed_plant
from slewopt.design.sampled import sampled_loop_matrices, spectral_margins
from slewopt.loop.laws import ReferenceBatch
from slewopt.loop.metrics import slew_metrics
from slewopt.loop.plant import FrictionPlant
from slewopt.loop.simulate import LoopConfig, simulate_loop
from slewopt.problem.spec import Problem

__all__ = ["CHUNK", "FLEET_METRICS", "FLEET_STREAM", "Fleet", "chance_met", "draw_factors",
           "fly_fleet", "make_fleet", "sample_quantile", "stream"]

FLEET_STREAM = 1
"""Spawn key of the search fleet's stream (the validation draws use the seed's root stream)."""

CHUNK = 512
"""Members flown per batch (the per-member seeds make the result independent of it)."""

FLEET_METRICS = ("settling_time", "overshoot", "residual_energy", "peak_root_moment",
                 "peak_torque", "saturation_time", "itae", "ise", "residual_angle")
"""The metrics that have a distribution over the fleet (the rest depend on the design only)."""


def stream(seed: int, key: int | None = None) -> np.random.Generator:
    """The generator of ``seed``'s stream ``key`` (``None``: the root stream,
    ``default_rng(seed)``, the validation's)."""
    if key is None:
        return np.random.default_rng(seed)
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(key,)))


def draw_factors(problem: Problem, draws: int, rng: np.random.Generator) -> np.ndarray:
    """``draws`` rows of uniform factors (stiffness, tip mass, hub inertia, friction) in the
    problem's ``[uncertainty]`` box."""
    if not (isinstance(draws, int | np.integer) and draws >= 1):
        raise ValueError(f"draws = {draws!r}: must be an integer >= 1")
    u = problem.uncertainty
    half = np.array([u.stiffness, u.tip_mass, u.hub_inertia, u.friction])
    return 1.0 + rng.uniform(-1.0, 1.0, size=(int(draws), 4)) * half


def sample_quantile(x: np.ndarray, q: float, axis: int = -1) -> np.ndarray:
    """The sample ``q``-quantile along ``axis``: the smallest sample whose empirical CDF is
    ``>= q`` (numpy's ``inverted_cdf``; ``+inf`` values, runs that never settle, count)."""
    if not 0 < q <= 1:
        raise ValueError(f"q = {q!r}: must be in (0, 1]")
    return np.quantile(np.asarray(x, float), q, axis=axis, method="inverted_cdf")


def chance_met(x: np.ndarray, bound: float, p: float, axis: int = -1) -> np.ndarray:
    """Whether ``x <= bound`` in at least a fraction ``p`` of the samples along ``axis``.

    Equivalent to ``sample_quantile(x, p) <= bound``, which is what the search constrains.
    """
    x = np.asarray(x, float)
    need = math.ceil(p * x.shape[axis] - 1e-9)
    return np.sum(x <= bound, axis=axis) >= need


@dataclass(frozen=True)
class Fleet:
    """``K`` plant draws a candidate is flown on, and the statistics taken over them.

    Attributes
    ----------
    plants : tuple of FrictionPlant
        The drawn plants.
    x0 : ndarray, shape (K, n_states)
        Each plant's initial rest state.
    factors : ndarray, shape (K, 4)
        Stiffness, tip-mass, hub-inertia and friction factors of each draw.
    noise_seeds : tuple of int
        The noise seed of each draw (the same for every candidate).
    quantile : float
        ``q`` of the objective's statistic, in (0, 1].
    chance : float or None
        ``p`` of the chance constraints, in (0, 1] (``None``: ``quantile``).
    stability : ndarray, shape (K, 4, N, N)
        Each plant's sampled-loop map (:func:`~slewopt.design.sampled.sampled_loop_matrices`).
    """

    plants: tuple[FrictionPlant, ...]
    x0: np.ndarray
    factors: np.ndarray
    noise_seeds: tuple[int, ...]
    quantile: float = 0.95
    chance: float | None = None
    stability: np.ndarray | None = None

    def __post_init__(self) -> None:
        k = len(self.plants)
        if k < 1:
            raise ValueError("plants = (): a fleet needs at least one draw")
        if len(self.noise_seeds) != k or self.factors.shape != (k, 4) or len(self.x0) != k:
            raise ValueError(f"{k} plants: need as many noise seeds, factor rows and states")
        for name in ("quantile", "chance"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, float | int) and 0 < v <= 1):
                raise ValueError(f"{name} = {v!r}: must be in (0, 1]")

    @property
    def size(self) -> int:
        """``K``, the number of draws."""
        return len(self.plants)

    @property
    def level(self) -> float:
        """``p`` of the chance constraints (the quantile when not given)."""
        return float(self.quantile if self.chance is None else self.chance)

    def margins(self, gains: np.ndarray) -> np.ndarray:
        """``1 -`` spectral radius of the sampled loop of every gain row on every draw,
        shape (n, K)."""
        if self.stability is None:
            raise ValueError("the fleet was made without its sampled-loop maps")
        return np.column_stack([spectral_margins(m, gains) for m in self.stability])


def make_fleet(problem: Problem, draws: int, seed: int, config: LoopConfig, *,
               n_flexible: int = 6, n_elements: int = 12, ideal: bool = False,
               quantile: float = 0.95, chance: float | None = None) -> Fleet:
    """``draws`` plants of ``problem``'s ``[uncertainty]`` box from the fleet stream of
    ``seed`` (never the validation's draws), with their noise seeds and sampled-loop maps.

    ``ideal`` drops the bearing friction (as the ideal search does on the nominal plant).
    """
    rng = stream(seed, FLEET_STREAM)
    factors = draw_factors(problem, draws, rng)
    seeds = tuple(int(s) for s in rng.integers(0, 2**62, size=factors.shape[0]))
    plants, x0, mats = [], [], []
    for row in factors:
        plant = perturbed_plant(problem, row, n_elements, n_flexible, ideal=ideal)
        plants.append(plant)
        x0.append(plant.modal.rest_state(problem.maneuver.start))
        mats.append(sampled_loop_matrices(plant.modal, config.sample_rate,
                                          config.sensors.rate))
    return Fleet(tuple(plants), np.array(x0), factors, seeds, quantile, chance,
                 np.array(mats))


def fly_fleet(fleet: Fleet, reference, gains: np.ndarray, config: LoopConfig, start: float,
              target: float) -> dict[str, np.ndarray]:
    """Every candidate (gain row; one reference per row for a ``ReferenceBatch``) on every
    draw: each metric of :data:`FLEET_METRICS` with shape (n, K), SI.

    Candidate ``i`` on draw ``k`` flies with noise seed ``fleet.noise_seeds[k]``, in chunks of
    :data:`CHUNK` members; a run that never settles has settling time ``inf``.
    """
    gains = np.atleast_2d(np.asarray(gains, float))
    n, k = gains.shape[0], fleet.size
    total = n * k
    plants = [fleet.plants[j % k] for j in range(total)]
    x0 = np.tile(fleet.x0, (n, 1))
    seeds = fleet.noise_seeds * n
    g_rep = np.repeat(gains, k, axis=0)
    batch = isinstance(reference, ReferenceBatch)
    if batch and len(reference) != n:
        raise ValueError(f"{len(reference)} references for {n} candidates")
    parts: dict[str, list[np.ndarray]] = {name: [] for name in FLEET_METRICS}
    for lo in range(0, total, CHUNK):
        hi = min(total, lo + CHUNK)
        ref = (ReferenceBatch(tuple(reference.profiles[j // k] for j in range(lo, hi)),
                              reference.beam_inertia) if batch else reference)
        cfg = dataclasses.replace(config, common_noise=False, member_seeds=seeds[lo:hi])
        h = simulate_loop(plants[lo:hi], ref, g_rep[lo:hi], x0[lo:hi], cfg,
                          store_outputs=False)
        m = slew_metrics(h, fleet.plants[0].modal, start, target, u_max=config.u_max)
        err = np.abs(h.theta - target)
        energy = np.array([pl.modal.vibration_energy(x)
                           for pl, x in zip(plants[lo:hi], h.x_final, strict=True)])
        vals = {"settling_time": m.settling_time, "overshoot": m.overshoot,
                "residual_energy": energy, "peak_root_moment": m.peak_root_moment,
                "peak_torque": m.peak_torque, "saturation_time": m.saturation_time,
                "itae": np.trapezoid(h.t * err, h.t, axis=1),
                "ise": np.trapezoid(err ** 2, h.t, axis=1),
                "residual_angle": np.abs(m.residual_angle)}
        for name in FLEET_METRICS:
            parts[name].append(np.asarray(vals[name], float))
    return {name: np.concatenate(v).reshape(n, k) for name, v in parts.items()}
