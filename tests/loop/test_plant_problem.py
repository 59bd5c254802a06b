"""The realistic plant carries the hardware's damping (experiment.damping_ratio); ideal does not."""

import tomllib

import pytest

from slewopt.loop.experiment import plant_problem
from slewopt.problem import load_problem
from slewopt.problem.errors import ProblemError
from slewopt.problem.load import parse_problem


def test_realistic_plant_takes_the_experiment_damping_and_ideal_keeps_the_model():
    p = load_problem("problems/tamu1991.toml")
    assert p.structure.damping_ratio == 0.0 and p.experiment.damping_ratio == 0.05
    assert plant_problem(p).structure.damping_ratio == 0.05
    assert plant_problem(p, ideal=True) is p
    assert plant_problem(p).structure.beams == p.structure.beams


def loads_problem(extra: str):
    text = open("problems/two_mass.toml").read() + "\n[experiment]\n" + extra
    return parse_problem(tomllib.loads(text))


def test_experiment_damping_is_optional_and_validated():
    p = loads_problem('duration = "5 s"\n')
    assert p.experiment.damping_ratio is None and plant_problem(p) is p
    q = loads_problem("damping_ratio = 0.02\n")
    assert plant_problem(q).structure.damping_ratio == 0.02
    with pytest.raises(ProblemError, match=r"experiment\.damping_ratio.*\[0, 1\)"):
        loads_problem("damping_ratio = 1.5\n")
