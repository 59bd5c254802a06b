"""Problem definition: TOML problem files, units, validation and the frozen spec dataclasses."""

from slewopt._lazy import lazy_exports

#: public name -> the module that defines it (imported on first use: the error type alone
#: needs neither NumPy nor pint)
_HOME = {
    "ProblemError": "slewopt.problem.errors",
    "load_problem": "slewopt.problem.load",
    "parse_problem": "slewopt.problem.load",
    "parse_quantity": "slewopt.problem.units",
    "to_display": "slewopt.problem.units",
    **{name: "slewopt.problem.spec" for name in (
        "BeamSpec", "DesignModel", "DisplayUnits", "Experiment", "HubBeamStructure",
        "LumpedStructure", "Maneuver", "Problem", "RigidBodyProblem")},
}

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

__getattr__, __dir__ = lazy_exports(__name__, _HOME, globals())
