"""The rigid-body problem kind: the shipped benchmarks load, every field is validated with a
one-line error naming it, its value and what is allowed."""

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from slewopt.problem import ProblemError, RigidBodyProblem, load_problem, parse_problem

ROOT = Path(__file__).resolve().parents[2]
BETTS = ROOT / "problems" / "betts_reorientation.toml"


def _data():
    return tomllib.loads(BETTS.read_text())


def test_the_benchmarks_load_in_si():
    p = load_problem(BETTS)
    assert isinstance(p, RigidBodyProblem) and p.principal
    assert np.array_equal(p.inertia, np.diag([5621.0, 4547.0, 2364.0]))
    assert np.array_equal(p.torque_limit, [50.0, 50.0, 50.0])
    h = math.radians(75.0)
    assert p.start == pytest.approx([1, 0, 0, 0], abs=0)
    assert p.target == pytest.approx([math.cos(h), math.sin(h), 0, 0], abs=1e-15)
    assert (p.units.inertia, p.units.torque, p.units.angle) == ("kg*m^2", "N*m", "deg")
    bw = load_problem(ROOT / "problems" / "bilimoria_wie.toml")
    assert bw.target == pytest.approx([0, 1, 0, 0], abs=1e-15)


def test_units_axis_length_quaternions_and_full_tensors():
    d = _data()
    d["body"]["inertia"] = [[5621.0, 10.0, 0.0], [10.0, 4547.0, 0.0], [0.0, 0.0, 2364.0]]
    d["body"]["inertia_unit"] = "g*m^2"
    d["body"]["torque_limit"] = ["50 N*m", "40 N*m", "30000 mN*m"]
    d["maneuver"]["start"] = {"quaternion": [0.0, 0.0, 0.0, 1.0]}
    d["maneuver"]["target"] = {"axis": [0.0, 2.0, 0.0], "angle": "1 rad"}
    p = parse_problem(d)
    assert p.inertia[0, 1] == pytest.approx(0.01) and not p.principal
    assert p.torque_limit == pytest.approx([50.0, 40.0, 30.0])
    assert p.target == pytest.approx([math.cos(0.5), 0.0, math.sin(0.5), 0.0])
    assert p.start == pytest.approx([0, 0, 0, 1])


def _set(d, path, value):
    *head, last = path.split(".")
    t = d
    for k in head:
        t = t.setdefault(k, {})
    if value is None:
        del t[last]
    else:
        t[last] = value


@pytest.mark.parametrize("path, value, field, allowed", [
    ("body.inertia", [5621.0, 4547.0], "body.inertia", "must be 3 principal moments"),
    ("body.inertia", [5621.0, -1.0, 2364.0], "body.inertia", "must be positive definite"),
    ("body.inertia", [10.0, 1.0, 1.0], "body.inertia", "break the triangle inequality"),
    ("body.inertia", [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "body.inertia",
     "must be symmetric"),
    ("body.inertia", None, "body.inertia", "missing required field"),
    ("body.inertia_unit", "N*m", "body.inertia_unit", "inertia"),
    ("body.torque_limit", "50 kg", "body.torque_limit", "torque"),
    ("body.torque_limit", "0 N*m", "body.torque_limit", "must be positive"),
    ("body.torque_limit", 50, "body.torque_limit", "a bare number has no unit"),
    ("body.torque_limit", ["50 N*m", "50 N*m"], "body.torque_limit", "a list of three"),
    ("body.torque_limit", ["50 N*m", "-5 N*m", "50 N*m"], "body.torque_limit[1]",
     "must be positive"),
    ("body.mass", "3 kg", "body.mass", "unknown field"),
    ("maneuver.target.angle", "150", "maneuver.target.angle", "missing unit"),
    ("maneuver.target.angle", "400 deg", "maneuver.target.angle", "within +-360 deg"),
    ("maneuver.target.axis", [0.0, 0.0, 0.0], "maneuver.target.axis", "nonzero"),
    ("maneuver.target.axis", [1.0, 0.0], "maneuver.target.axis", "a list of 3 finite"),
    ("maneuver.target.quaternion", [1.0, 0.0, 0.0, 0.0], "maneuver.target.axis",
     "either quaternion or axis and angle, not both"),
    ("maneuver.target", {"quaternion": [1.0, 0.1, 0.0, 0.0]}, "maneuver.target.quaternion",
     "unit norm within 1e-06; its norm is 1.00498756"),
    ("maneuver.target", {"angle": "0 deg", "axis": [1, 0, 0]}, "maneuver.target",
     "is the start attitude: nothing to slew"),
    ("maneuver.target", None, "maneuver.target", "missing required field"),
    ("maneuver.angle", "150 deg", "maneuver.angle", "unknown field"),
    ("hub", {"inertia": "1 kg*m^2"}, "hub", "not allowed for kind = 'rigid-body'"),
    ("experiment", {"duration": "5 s"}, "experiment", "not allowed for kind = 'rigid-body'"),
])
def test_bad_fields_are_refused_in_one_line(path, value, field, allowed):
    d = copy.deepcopy(_data())
    _set(d, path, value)
    with pytest.raises(ProblemError) as exc:
        parse_problem(d, "x.toml")
    msg = str(exc.value)
    assert exc.value.field == field, msg
    assert allowed in msg and "\n" not in msg and msg.startswith("x.toml: ")


def test_a_body_table_is_refused_for_the_other_kinds():
    d = tomllib.loads((ROOT / "problems" / "two_mass.toml").read_text())
    d["body"] = {"inertia": [1.0, 1.0, 1.0]}
    with pytest.raises(ProblemError, match=r"body = .*belongs to kind = 'rigid-body'"):
        parse_problem(d)
