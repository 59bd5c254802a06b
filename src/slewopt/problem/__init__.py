"""Problem definition: TOML problem files, units, validation and the frozen spec dataclasses."""

from slewopt.problem.errors import ProblemError
from slewopt.problem.load import load_problem, parse_problem
from slewopt.problem.spec import (
    BeamSpec,
    DesignModel,
    DisplayUnits,
    Experiment,
    HubBeamStructure,
    LumpedStructure,
    Maneuver,
    Problem,
    RigidBodyProblem,
)
from slewopt.problem.units import parse_quantity, to_display

__all__ = [
    "BeamSpec",
    "DesignModel",
    "DisplayUnits",
    "Experiment",
    "HubBeamStructure",
    "LumpedStructure",
    "Maneuver",
    "Problem",
    "ProblemError",
    "RigidBodyProblem",
    "load_problem",
    "parse_problem",
    "parse_quantity",
    "to_display",
]
