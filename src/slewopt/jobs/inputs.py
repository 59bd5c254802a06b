"""What every job does with its inputs: a problem or its path, gains in the problem's units,
the hardware damping of ``[experiment]``, and a torque-rate limit no job but minimum time honours.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence

from slewopt.loop.experiment import plant_problem
from slewopt.problem.load import check_problem, load_problem
from slewopt.problem.spec import Problem, RigidBodyProblem
from slewopt.problem.units import to_display

__all__ = ["MAX_GAIN", "PAPER_GAINS", "as_problem", "gains_display", "gains_si",
           "refuse_rate_limit", "torque_scale", "with_damping"]

PAPER_GAINS = {"I": (600.0, 800.0, 0.0), "II": (3000.0, 800.0, 0.0),
               "exact": (3000.0, 800.0, 0.0)}
"""The paper's gains, in the problem's torque unit per rad, per rad/s, and dimensionless."""

MAX_GAIN = 1e12
"""Largest gain magnitude (in the problem's units) a job flies: beyond it the loop overflows."""


def as_problem(problem: Problem | str | os.PathLike) -> Problem:
    """``problem`` itself, validated as the loader validates a file (a problem built or changed
    in Python may break any of its rules), or the problem file it names, loaded (a rigid-body
    problem is refused: only ``min_time`` takes one)."""
    if isinstance(problem, str | os.PathLike):
        problem = load_problem(problem)
        if isinstance(problem, Problem):
            return problem
    if isinstance(problem, RigidBodyProblem):
        raise ValueError(f"{problem.source or problem.name}: a rigid-body problem (kind = "
                         "'rigid-body'); only mintime takes one")
    if isinstance(problem, Problem):
        return check_problem(problem)
    raise TypeError(f"problem = {problem!r}: must be a Problem or the path of a problem file")


def torque_scale(problem: Problem) -> float:
    """SI value of one of the problem's torque units (N m per display unit)."""
    return 1.0 / to_display(1.0, problem.units.torque)


def gains_si(gains: str | Sequence[float] | None, law: str, torque_unit: str,
             flag: str = "--gains") -> tuple[float, float, float]:
    """Gains ``G1,G2,G3`` in the problem's torque unit per rad, per rad/s and dimensionless
    (a text ``"G1,G2,G3"`` or three numbers; ``None``: the paper's for ``law``) -> SI."""
    vals = gains_display(gains, law, flag)
    k = 1.0 / to_display(1.0, torque_unit)
    return vals[0] * k, vals[1] * k, vals[2]


def gains_display(gains: str | Sequence[float] | None, law: str,
                  flag: str = "--gains") -> tuple[float, float, float]:
    """The three numbers of ``gains`` as given (``None``: the paper's for ``law``), checked."""
    if gains is None:
        vals = PAPER_GAINS[law]
    else:
        try:
            vals = tuple(float(v) for v in (gains.split(",") if isinstance(gains, str)
                                            else gains))
        except (TypeError, ValueError):
            raise ValueError(f"{flag} = {gains!r}: must be three numbers G1,G2,G3") from None
        if len(vals) != 3:
            raise ValueError(f"{flag} = {gains!r}: must be three numbers G1,G2,G3")
        if not all(math.isfinite(v) and abs(v) <= MAX_GAIN for v in vals):
            shown = ",".join(f"{v:g}" for v in vals)
            raise ValueError(f"{flag} = {shown}: must be three finite numbers of magnitude "
                             f"at most {MAX_GAIN:g}")
    return vals


def with_damping(problem: Problem, damping: float | None, *, ideal: bool = False) -> Problem:
    """The closed-loop plant: the hardware damping of ``[experiment]`` (none when ``ideal``),
    or ``damping`` (``--damping``) when given."""
    plant = plant_problem(problem, ideal=ideal)
    if damping is None:
        return plant
    if not (math.isfinite(damping) and 0 <= damping < 1):
        raise ValueError(f"--damping = {damping}: must be in [0, 1)")
    return dataclasses.replace(plant, structure=dataclasses.replace(
        plant.structure, damping_ratio=damping))


def refuse_rate_limit(problem: Problem, job: str) -> None:
    """Refuse a problem whose ``maneuver.torque_rate_limit`` ``job`` cannot honour.

    Only the minimum-time job enforces a torque-rate limit; the references the other jobs fly
    (bang-bang, torque-shaped, input-shaped) ignore it, so they refuse it rather than print
    numbers for a constraint they did not meet.
    """
    rate = problem.maneuver.torque_rate_limit
    if rate is None:
        return
    u = problem.units.torque
    translation = getattr(problem.structure, "coordinate", "rotation") == "translation"
    name, what = (("force_rate_limit", "force-rate") if translation
                  else ("torque_rate_limit", "torque-rate"))
    raise ValueError(f"maneuver.{name} = {to_display(rate, u):g} {u}/s: {job} does "
                     f"not honour a {what} limit (only mintime does); remove it from the "
                     "problem file to run " + job)
