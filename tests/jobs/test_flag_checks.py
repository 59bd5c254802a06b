"""Bad numbers given to the jobs are refused in one line naming the flag, the value as typed
(the problem's units) and what is allowed; defaults fit the problem (issue 15).

Each case was accepted, replaced silently, or reported with internal names or SI values
before its fix.
"""

from pathlib import Path

import pytest

import slewopt.jobs.comparison as comparison
import slewopt.jobs.mintime as mintime
import slewopt.jobs.simulation as simulation
import slewopt.jobs.surface_maps as surface_maps
import slewopt.jobs.tuning as tuning
from slewopt.cli.main import main
from slewopt.problem.load import load_problem

REPO = Path(__file__).resolve().parents[2]
TAMU = REPO / "problems" / "tamu1991.toml"
TWO_MASS = REPO / "problems" / "two_mass.toml"


@pytest.fixture(scope="module")
def tamu():
    return load_problem(TAMU)


@pytest.fixture(scope="module")
def two_mass():
    return load_problem(TWO_MASS)


@pytest.mark.parametrize(("kwargs", "words"), [
    ({"band": 5}, "--band = 5: must be a fraction in (0, 1)"),
    ({"band": 0}, "--band = 0: must be a fraction in (0, 1)"),
    ({"law": "I", "alpha": 0.1}, "--alpha = 0.1: only for --law II or exact"),
    ({"alpha": 0.3}, "--alpha = 0.3: must be in [0, 0.25]"),
    ({"alpha": -0.1}, "--alpha = -0.1: must be in [0, 0.25]"),
    ({"duration": float("inf")}, "--duration = inf: must be a finite number > 0 [s]"),
    ({"duration": 0.0}, "--duration = 0: must be a finite number > 0 [s]"),
    ({"duration": 1e6}, "--duration = 1e+06 s"),
    ({"umax": -5.0}, "--umax = -5: must be a finite number > 0 [ozf*in]"),
    ({"umax": 1e308}, "--umax = 1e+308 ozf*in: must be at most 1000 x the problem's torque "
     "limit (400000 ozf*in)"),
    ({"modes": -1}, "--modes = -1: must be an integer >= 0"),
    ({"elements": 0}, "--elements = 0: must be an integer in [1, 400]"),
    ({"seed": -3}, "--seed = -3: must be an integer >= 0"),
    ({"gains": "1e308,1e308,0"}, "--gains = 1e+308,1e+308,0: must be three finite numbers"),
    ({"gains": "inf,1,0"}, "--gains = inf,1,0: must be three finite numbers"),
    ({"impulse": ["inf,1"]}, "--impulse = inf,1: T must be a finite time >= 0 [s]"),
    ({"impulse": ["1,1e308"]}, "--impulse = 1,1e+308: T must be"),
    ({"plant": "nonlinear", "model": "exact"},
     "--model exact with --plant nonlinear: the nonlinear (large-slew) plant is built from the "
     "finite elements"),
])
def test_simulate_refuses_bad_numbers_naming_the_flag(tamu, kwargs, words):
    kw = {"law": "II", **kwargs}
    with pytest.raises(ValueError) as exc:
        simulation.simulate(tamu, **kw)
    assert words in str(exc.value)
    assert "\n" not in str(exc.value)


def test_unstable_gains_are_shown_as_typed_and_name_the_flag(tamu):
    with pytest.raises(ValueError) as exc:
        simulation.simulate(tamu, "II", gains="-600,800,0")
    msg = str(exc.value)
    # the value typed in oz-in/rad, not its SI value 4.2 N m/rad; the flag, not the keyword
    assert msg.startswith("--gains = -600,800,0 (ozf*in/rad")
    assert "g1 = -600 must be >= 0" in msg
    assert "--allow-unstable" in msg and "allow_unstable=True in Python" in msg
    with pytest.raises(ValueError) as exc:
        tuning.validate(tamu, "-600,800,0", law="I", draws=1)
    assert "g1 = -600" in str(exc.value) and "--allow-unstable" not in str(exc.value)


@pytest.mark.parametrize(("kwargs", "words"), [
    ({"max_settling": 0.0}, "--max-settling = 0: must be a finite number > 0 [s]"),
    ({"max_overshoot": -1.0}, "--max-overshoot = -1: must be a finite number >= 0 [deg]"),
    ({"max_saturation": float("nan")}, "--max-saturation = nan"),
    ({"popsize": 0}, "--popsize = 0: must be an integer in [2, 200]"),
    ({"popsize": 10**20}, "--popsize = 100000000000000000000: must be an integer in [2, 200]"),
    ({"generations": 0}, "--generations = 0: must be an integer in [1, 1000]"),
    ({"draws": 0}, "--draws = 0: must be an integer in [1, 10000] (more draws: slewopt sweep"),
    ({"draws": 10**20}, "--draws = 100000000000000000000: must be an integer in [1, 10000]"),
    ({"modes": -1}, "--modes = -1"),
    ({"elements": 0}, "--elements = 0"),
    ({"ref_umax": -5.0}, "--ref-umax = -5: must be in (0, torque_limit = 400]"),
    ({"tune_umax": True, "ref_umax_range": "500,600"},
     "--ref-umax-range = 500,600: need 0 < LO < HI <= torque_limit = 400"),
    ({"umax": 300.0}, "the reference's u_max is now ref_umax (--ref-umax)"),
    ({"fleet": 0}, "--fleet = 0: must be an integer in [1, 1024]"),
    ({"fleet": 10**20}, "--fleet = 100000000000000000000: must be an integer in [1, 1024]"),
    ({"fleet": 4, "quantile": 1.5}, "--quantile = 1.5: must be in (0, 1)"),
    ({"fleet": 4, "chance": 0.0}, "--chance = 0.0: must be in (0, 1]"),
    ({"quantile": 0.9}, "--quantile: only with --fleet K"),
    ({"fleet": 4, "robust": True}, "--robust: not with --fleet"),
    # a run that never settles is counted at the run's length: a bound there could not fail
    ({"max_settling": 20.0}, "max_settling) = 20 s: must be below the run's length, 20 s"),
    ({"max_settling": 5.0, "duration": 4.0}, "= 5 s: must be below the run's length, 4 s"),
])
def test_tune_refuses_bad_numbers_naming_the_flag(tamu, kwargs, words):
    with pytest.raises(ValueError) as exc:
        tuning.tune(tamu, "II", **kwargs)
    assert words in str(exc.value)


@pytest.mark.parametrize(("job", "kwargs", "words"), [
    (mintime.min_time, {"mesh": 0}, "--mesh = 0: must be an integer in [2, 20000]"),
    (mintime.min_time, {"modes": -1}, "--modes = -1: must be an integer >= 0"),
    (comparison.compare, {"level": -1.0}, "--level = -1: must be a finite number > 0"),
    (comparison.compare, {"modes": 0}, "--modes = 0: must be an integer >= 1"),
    (comparison.compare, {"mintime_modes": -2}, "--mintime-modes = -2"),
    (comparison.compare, {"alpha": 0.3}, "--alpha = 0.3: must be in [0, 0.25]"),
    (surface_maps.surfaces, {"grid": 0}, "--grid = 0: must be an integer in [2, 1000]"),
    (surface_maps.surfaces, {"mu_rate": 0.0}, "--mu-rate = 0"),
    (surface_maps.surfaces, {"umax_range": "2,1"}, "--umax-range = 2,1: need 0 < LO < HI"),
    (surface_maps.surfaces, {"elements": 0}, "--elements = 0"),
])
def test_other_jobs_refuse_bad_numbers_naming_the_flag(tamu, job, kwargs, words):
    with pytest.raises(ValueError) as exc:
        job(tamu, **kwargs)
    assert words in str(exc.value)
    assert "give a level explicitly" not in str(exc.value)


def test_lumped_model_too_many_modes_names_the_flag_and_maximum(two_mass):
    for job in (simulation.simulate, comparison.compare, mintime.min_time,
                surface_maps.surfaces, tuning.tune):
        with pytest.raises(ValueError) as exc:
            job(two_mass, modes=3)
        msg = str(exc.value)
        assert msg.startswith("--modes = 3: must be an integer in [")
        assert "1]" in msg and "1 flexible mode" in msg  # two masses: one flexible mode
        assert "mesh" not in msg and "n_flexible" not in msg


def test_defaults_fit_a_lumped_problem(two_mass):
    """two_mass has one flexible mode: every default (10, 6 or 2) is cut to it."""
    sim = simulation.simulate(two_mass, "II", duration=2.0)
    assert sim.data["n_flexible"] == 1
    mt = mintime.min_time(two_mass)
    assert mt.data["modes"] == 1 and mt.certified
    srf = surface_maps.surfaces(two_mass, grid=2)
    assert srf.data["n_flexible"] == 1


@pytest.mark.parametrize("argv", [
    ["modes", str(TWO_MASS)],
    ["mintime", str(TWO_MASS)],
    ["simulate", str(TWO_MASS), "--law", "II", "--duration", "2"],
    ["surfaces", str(TWO_MASS), "--grid", "2"],
    ["surfaces", str(TWO_MASS), "--grid", "2", "--umax-range", "0.5,1"],
    ["surfaces", str(TWO_MASS), "--grid", "2", "--umax-range", "0.5", "1"],
])
def test_two_mass_commands_run_at_their_defaults(capsys, argv):
    assert main([*argv, "--json"]) == 0, capsys.readouterr().err


def test_surfaces_umax_range_both_forms_agree(two_mass):
    a = surface_maps.surfaces(two_mass, grid=2, umax_range="0.5,1")
    b = surface_maps.surfaces(two_mass, grid=2, umax_range="0.5 1")
    c = surface_maps.surfaces(two_mass, grid=2, umax_range=(0.5, 1.0))
    torque = two_mass.maneuver.torque_limit  # 1 N: multiples of the limit
    assert a.data["u_max"] == b.data["u_max"] == c.data["u_max"]
    assert min(a.data["u_max"]) == pytest.approx(0.5 * torque)
    assert max(a.data["u_max"]) == pytest.approx(1.0 * torque)


@pytest.mark.parametrize("command", ["frontier", "modes", "mintime", "surfaces"])
def test_commands_name_modes_for_a_lumped_model(capsys, command):
    assert main([command, str(TWO_MASS), "--modes", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--modes = 2: must be an integer in [" in err[0]
    assert "mesh" not in err[0] and "n_flexible" not in err[0]
