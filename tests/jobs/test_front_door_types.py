"""The front door's arguments of the wrong kind and Problem objects that break the loader's
rules (issue 24): a clean one-line error naming the argument and the value as given, never an
internal message (each case gave "Unknown format code", "'<=' not supported", "unhashable
type", an internal keyword, a math domain error or a ZeroDivisionError before its fix)."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import slewopt
from slewopt.jobs.checks import ArgumentError
from slewopt.problem.errors import ProblemError
from slewopt.problem.load import check_problem, load_problem, parse_problem, problem_data

ROOT = Path(__file__).resolve().parents[2]
TAMU = ROOT / "problems" / "tamu1991.toml"
TWO_MASS = ROOT / "problems" / "two_mass.toml"


@pytest.mark.parametrize(("call", "words"), [
    (lambda: slewopt.min_time(TWO_MASS, rate_limit="1e9"), "min_time(rate_limit='1e9')"),
    (lambda: slewopt.compare(TWO_MASS, alpha="0.1"), "compare(alpha='0.1')"),
    (lambda: slewopt.simulate(TWO_MASS, "I", damping="0.1"), "simulate(damping='0.1')"),
    (lambda: slewopt.validate(TWO_MASS, "600,800,0", law="I", duration="5"),
     "validate(duration='5')"),
    (lambda: slewopt.tune(TWO_MASS, "I", g1_max="5"), "tune(g1_max='5')"),
    (lambda: slewopt.min_time(TWO_MASS, transcription=["x"]), "min_time(transcription=['x'])"),
    (lambda: slewopt.min_time(TWO_MASS, modes="1"), "min_time(modes='1')"),
    (lambda: slewopt.min_time(TWO_MASS, modes=True), "min_time(modes=True)"),
    (lambda: slewopt.simulate(TWO_MASS, "I", ideal=1), "simulate(ideal=1)"),
    (lambda: slewopt.frontier(TWO_MASS, elements=None), "frontier(elements=None)"),
])
def test_a_value_of_the_wrong_type_names_the_argument_and_its_repr(call, words):
    with pytest.raises(ArgumentError) as exc:
        call()
    assert str(exc.value).startswith(words) and "not " in str(exc.value)


def test_shown_values_tell_text_bool_and_number_apart():
    from slewopt.jobs.checks import check_int

    shown = []
    for v in ("1", True, -1):
        with pytest.raises(ValueError) as exc:
            check_int(v, "--modes", 0)
        shown.append(str(exc.value).split(":")[0])
    assert shown == ["--modes = '1'", "--modes = True", "--modes = -1"]


def test_frontier_refuses_a_bool_rate():
    with pytest.raises(ValueError, match=r"--rates = \[True\]: every rate must be a number"):
        slewopt.frontier(TWO_MASS, rates=[True])


def test_nonlinear_plant_of_a_lumped_problem_names_the_flag():
    with pytest.raises(ValueError) as exc:
        slewopt.simulate(TWO_MASS, "I", plant="nonlinear", duration=1.0)
    assert str(exc.value).startswith("--plant = 'nonlinear'") and "hot" not in str(exc.value)


def test_problem_data_round_trips_the_shipped_problems():
    for path in (TAMU, TWO_MASS):
        p = load_problem(path)
        q = parse_problem(problem_data(p))
        assert q.maneuver == p.maneuver and q.experiment == p.experiment
        assert q.tuning == p.tuning and q.uncertainty == p.uncertainty
        if path == TAMU:
            assert q.structure == p.structure
        else:
            np.testing.assert_array_equal(q.structure.mass, p.structure.mass)
            np.testing.assert_array_equal(q.structure.stiffness, p.structure.stiffness)


def _bad_problems():
    tamu, tm = load_problem(TAMU), load_problem(TWO_MASS)
    mass = np.array(tm.structure.mass)
    mass[0, 0] = np.nan
    return [
        (dataclasses.replace(tamu, maneuver=dataclasses.replace(tamu.maneuver,
                                                                torque_limit=-1.0)),
         "maneuver.torque_limit = '-1.0 N*m': must be positive"),
        (dataclasses.replace(tamu, maneuver=dataclasses.replace(tamu.maneuver, angle=0.0)),
         "maneuver.angle = '0.0 rad': must be nonzero"),
        (dataclasses.replace(tm, structure=dataclasses.replace(tm.structure, mass=mass)),
         "lumped.mass = [[nan, 0.0], [0.0, 1.0]]: must be a square matrix of finite numbers"),
        (dataclasses.replace(tamu, experiment=dataclasses.replace(tamu.experiment,
                                                                  sample_rate=0.0)),
         "experiment.sample_rate = '0.0 Hz': must be positive"),
    ]


@pytest.mark.parametrize("job", ["min_time", "compare", "simulate", "tune", "validate",
                                 "frontier", "surfaces"])
def test_every_job_validates_a_problem_object_at_its_entry(job):
    for bad, words in _bad_problems():
        args = (bad, "600,800,0") if job == "validate" else (bad,)
        kw = {"law": "I"} if job in ("validate", "simulate", "tune") else {}
        with pytest.raises(ProblemError) as exc:
            getattr(slewopt, job)(*args, **kw)
        msg = str(exc.value)
        assert msg.startswith("problem: ") and words in msg and "\n" not in msg
    good = load_problem(TWO_MASS)
    assert check_problem(good) is good


def test_an_ideal_run_says_no_friction():
    d = slewopt.simulate(TWO_MASS, "I", ideal=True, duration=2.0).to_dict()
    assert d["friction"] is False


def test_one_draw_gives_an_open_interval_not_inf_inf(tmp_path):
    text = TWO_MASS.read_text() + '\n[uncertainty]\nstiffness = 0.2\n'
    path = tmp_path / "tm.toml"
    path.write_text(text)
    res = slewopt.validate(path, "600,800,0", law="I", draws=1, modes=1, elements=4,
                           duration=5.0)
    line = next(ln for ln in res.summary().splitlines() if "out of sample" in ln)
    assert "[inf, inf]" not in line and "[-inf, inf]" in line
    assert "1 draw is too few to bound the p95 on both sides" in line
