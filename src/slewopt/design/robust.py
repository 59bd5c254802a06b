"""Perturbed plants: one plant error applied to a problem, and the corners a search flies on.

A plant error multiplies the structure's stiffness (EI, or the lumped stiffness matrix), tip
masses, hub inertia and the bearing friction (both coefficients of Eq 23) by factors. The Monte
Carlo validation draws the factors at random inside the problem's ``[uncertainty]`` ranges; a
robust search flies every candidate on a few fixed corners of the same box.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from slewopt.loop.plant import FrictionPlant
from slewopt.model import build_model, truncate
from slewopt.problem.spec import HubBeamStructure, LumpedStructure, Problem

__all__ = ["FACTOR_NAMES", "corner_factors", "perturbed_plant", "perturbed_problem"]

#: The order of the factors everywhere (validation draws, corners).
FACTOR_NAMES = ("stiffness", "tip_mass", "hub_inertia", "friction")


def perturbed_problem(problem: Problem, factors: np.ndarray) -> Problem:
    """``problem`` with its plant scaled by ``factors`` (stiffness, tip mass, hub inertia,
    friction; each > 0). The design model (reference inertia, gains) is left as designed, so
    the perturbed plant also carries its own design-inertia mismatch."""
    f = np.asarray(factors, float)
    if f.shape != (4,) or not np.all(np.isfinite(f) & (f > 0)):
        raise ValueError(f"factors = {factors!r}: need four finite numbers > 0 "
                         f"({', '.join(FACTOR_NAMES)})")
    fs, fm, fh, ff = (float(v) for v in f)
    s = problem.structure
    if isinstance(s, HubBeamStructure):
        beams = dataclasses.replace(s.beams, EI=s.beams.EI * fs, tip_mass=s.beams.tip_mass * fm)
        s2 = dataclasses.replace(s, hub_inertia=s.hub_inertia * fh, beams=beams)
    elif isinstance(s, LumpedStructure):
        s2 = dataclasses.replace(s, stiffness=s.stiffness * fs)
    else:  # pragma: no cover - the loader makes only these two
        raise TypeError(type(s).__name__)
    e = problem.experiment
    exp = dataclasses.replace(e, friction_coulomb=e.friction_coulomb * ff,
                              friction_viscous=e.friction_viscous * ff)
    return dataclasses.replace(problem, structure=s2, experiment=exp)


def perturbed_plant(problem: Problem, factors: np.ndarray, n_elements: int, n_flexible: int,
                    *, ideal: bool = False) -> FrictionPlant:
    """The realistic plant of :func:`perturbed_problem`: its finite-element model truncated to
    ``n_flexible`` modes, with its own bearing friction (none when ``ideal``).

    Parameters
    ----------
    problem : Problem
        The nominal problem.
    factors : ndarray, shape (4,)
        Stiffness, tip-mass, hub-inertia and friction factors.
    n_elements, n_flexible : int
        Finite elements per beam and flexible modes kept.
    ideal : bool
        Drop the bearing friction (the ideal setting).

    Returns
    -------
    FrictionPlant
        The perturbed plant; its rest state is ``plant.modal.rest_state(angle)``.
    """
    p = perturbed_problem(problem, factors)
    modal = truncate(build_model(p, n_elements), n_flexible)
    e = p.experiment
    return FrictionPlant(modal, 0.0 if ideal else e.friction_coulomb,
                         0.0 if ideal else e.friction_viscous)


def corner_factors(problem: Problem) -> np.ndarray:
    """Four corners of the ``[uncertainty]`` box that bracket the plant's dynamics.

    Rows (stiffness, tip mass, hub inertia, friction): the lowest frequencies (soft beams,
    heavy tips) and the highest (stiff, light), each with the heaviest and the lightest hub;
    friction at its highest, where stiction most often stops the hub outside the settling band.
    Raises ValueError if the problem has no uncertainty to bracket.
    """
    u = problem.uncertainty
    r = np.array([u.stiffness, u.tip_mass, u.hub_inertia, u.friction])
    if not np.any(r > 0):
        raise ValueError("uncertainty: every half-range is 0, so there is no corner to fly a "
                         "robust search on (give [uncertainty] ranges in the problem file)")
    signs = np.array([[-1, +1, +1, +1], [-1, +1, -1, +1], [+1, -1, +1, +1], [+1, -1, -1, +1]])
    corners = 1.0 + signs * r
    _, first = np.unique(corners, axis=0, return_index=True)  # a zero range makes twins
    return corners[np.sort(first)]
